"""BoxMOT's tracker contract over the ``akkf`` tracker, through BoxMOT's own factory (``create_tracker``)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
torch = pytest.importorskip("torch")

from boxmot.structures import Boxes, Detections, Tracks  # noqa: E402
from boxmot.trackers import TrackerSpec, create_tracker  # noqa: E402

from akkf_plugin.config import ConfigError  # noqa: E402
from akkf_plugin.integrations.boxmot_tracker import AKKFBotSort, BoxMOTAKKFFilter  # noqa: E402
from akkf_plugin.kalman import AKKFKalmanFilter  # noqa: E402

NO_CMC = {"use_cmc": False}


def make(name: str = "akkf", per_class: bool = False, geometry: str = "aabb", **options):
    """``create_tracker`` with options given as keywords (BoxMOT wants sorted (key, value) tuples)."""
    options = {**NO_CMC, **options}
    spec = TrackerSpec(name, per_class=per_class, geometry=geometry, options=tuple(sorted(options.items())))
    return create_tracker(spec)


def boxes(centres, size=(20.0, 30.0), conf=0.9, cls=0) -> np.ndarray:
    """(N, 6) rows x1, y1, x2, y2, conf, cls for boxes of ``size`` (w, h) at ``centres`` (N, 2)."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    half = np.asarray(size, dtype=np.float64) / 2
    n = len(c)
    return np.column_stack([c - half, c + half, np.full(n, conf), np.full(n, cls)])


def walk(frames: int = 20) -> list[np.ndarray]:
    """Three well-separated targets moving at constant velocity."""
    start = np.array([[100.0, 100.0], [300.0, 120.0], [200.0, 300.0]])
    vel = np.array([[2.0, 0.5], [-1.5, 1.0], [0.5, -2.0]])
    return [boxes(start + vel * f) for f in range(frames)]


def test_output_rows_are_float64_xyxy_id_conf_cls_det_ind():
    tracker = make()
    frames = walk(5)
    for dets in frames:
        out = tracker.update(dets)
    assert out.dtype == np.float64 and out.shape == (3, 8)
    order = np.argsort(out[:, 7])
    np.testing.assert_array_equal(out[order, 7], [0, 1, 2])  # det_ind: row of the matched detection
    np.testing.assert_allclose(out[order, :4], frames[-1][:, :4], atol=1.0)  # filtered boxes near the detections
    np.testing.assert_allclose(out[:, 5], 0.9, atol=1e-6)
    np.testing.assert_array_equal(out[:, 6], 0)


def test_empty_input_gives_0_by_8_before_and_after_tracks():
    tracker = make(coast_frames=0)
    first = tracker.update(np.empty((0, 6)))
    assert first.shape == (0, 8) and first.dtype == np.float64
    tracker.update(walk(1)[0])
    assert tracker.update(np.empty((0, 6))).shape == (0, 8)


def test_ids_are_stable_across_frames_and_distinct():
    tracker = make()
    ids_per_target = {0: set(), 1: set(), 2: set()}
    for dets in walk(30):
        out = tracker.update(dets)
        for row in out:
            ids_per_target[int(row[7])].add(int(row[4]))
    assert all(len(ids) == 1 for ids in ids_per_target.values()), ids_per_target
    assert len(set.union(*ids_per_target.values())) == 3


def test_reset_restarts_ids_and_forgets_tracks():
    tracker, fresh = make(), make()
    for dets in walk(10):
        tracker.update(dets)
    tracker.reset()
    assert tracker.frame_count == 0 and not tracker.active_tracks and not tracker.lost_stracks
    for dets in walk(4)[::-1]:
        np.testing.assert_array_equal(tracker.update(dets), fresh.update(dets))
    assert sorted(tracker.update(walk(1)[0])[:, 4]) == [0, 1, 2]


def test_per_class_keeps_classes_apart():
    """per_class=True: a class-3 detection where a class-0 track is does not continue it; without, it does."""
    per_class, shared = make(per_class=True, coast_frames=0), make(coast_frames=0)
    for f in range(5):
        dets = np.vstack([boxes([[100.0 + f, 100.0]], cls=0), boxes([[300.0, 100.0]], cls=3)])
        out_pc, out_shared = per_class.update(dets), shared.update(dets)
    assert sorted(out_pc[:, 6]) == [0, 3] and {int(r[6]): int(r[7]) for r in out_pc} == {0: 0, 3: 1}
    swapped = np.vstack([boxes([[300.0, 100.0]], cls=3), boxes([[105.0, 100.0]], cls=3)])
    out_pc, out_shared = per_class.update(swapped), shared.update(swapped)
    ids_pc = {int(r[7]): int(r[4]) for r in out_pc}
    ids_shared = {int(r[7]): int(r[4]) for r in out_shared}
    assert ids_shared == {0: 1, 1: 0}  # class ignored: the class-0 track (ID 0) takes the class-3 box
    assert ids_pc == {0: 1}  # class kept apart: the new class-3 box is a tentative track, hidden by TFPS
    assert per_class.get_class_tracks(0, "lost")[0].id == 0


@pytest.mark.parametrize(
    "bad",
    [
        np.array([[10.0, 10.0, 30.0, np.nan, 0.9, 0.0]]),
        np.array([[10.0, 10.0, 10.0, 40.0, 0.9, 0.0]]),  # zero width
        np.array([[30.0, 10.0, 10.0, 40.0, 0.9, 0.0]]),  # negative width
        np.array([[10.0, 10.0, 30.0, 40.0, 1.5, 0.0]]),  # score outside [0, 1]
        np.array([[10.0, 10.0, 30.0, 40.0, 0.9]]),  # wrong shape
        np.array([[10.0, 10.0, 30.0, 40.0, 0.9, 0.5]]),  # non-integer class
    ],
)
def test_invalid_rows_are_rejected_and_never_corrupt_state(bad):
    """BoxMOT rejects the whole frame (ValueError) at its input boundary; the state is as if it never came."""
    tracker, twin = make(), make()
    frames = walk(8)
    for dets in frames[:4]:
        tracker.update(dets)
        twin.update(dets)
    with pytest.raises(ValueError):
        tracker.update(np.vstack([frames[4], bad]) if bad.shape[1] == 6 else bad)
    assert tracker.frame_count == twin.frame_count
    for dets in frames[4:]:
        np.testing.assert_array_equal(tracker.update(dets), twin.update(dets))


def test_detections_input_gives_tracks_output():
    tracker = make()
    for k, dets in enumerate(walk(3)):
        canonical = Detections(
            geometry=Boxes(torch.as_tensor(dets[:, :4], dtype=torch.float32)),
            scores=torch.as_tensor(dets[:, 4], dtype=torch.float32),
            class_ids=torch.as_tensor(dets[:, 5], dtype=torch.int64),
            sample_id=f"frame-{k}",
        )
        out = tracker.update(canonical)
    assert isinstance(out, Tracks) and len(out) == 3
    assert sorted(out.track_ids.tolist()) == [0, 1, 2]


def test_coasting_outputs_the_akkf_prediction_with_det_ind_minus_1():
    """After a miss the track is output once (coast_frames=1) with the AKKF filter's batched prediction."""
    tracker = make(coast_frames=1, alpha=0.5, beta=10.0)
    for dets in walk(8):
        tracker.update(dets)
    calls = []
    original = tracker.kalman_filter.multi_predict
    tracker.kalman_filter.multi_predict = lambda m, c, **kw: calls.append(len(m)) or original(m, c, **kw)
    tracks = sorted(tracker.active_tracks, key=lambda t: t.id)
    mean = np.array([t.mean for t in tracks])
    cov = np.array([t.covariance for t in tracks])
    expected, _ = AKKFKalmanFilter(alpha=0.5, beta=10.0).multi_predict(mean, cov)
    coasted = tracker.update(np.empty((0, 6)))
    assert calls == [3]  # one batched call for all tracks, on this tracker's AKKF filter
    coasted = coasted[np.argsort(coasted[:, 4])]
    np.testing.assert_array_equal(coasted[:, 7], -1)
    xyxy = np.column_stack([expected[:, :2] - expected[:, 2:4] / 2, expected[:, :2] + expected[:, 2:4] / 2])
    np.testing.assert_allclose(coasted[:, :4], xyxy, rtol=1e-6)
    assert tracker.update(np.empty((0, 6))).shape == (0, 8)  # the second missed frame is beyond tau_coast


def test_coast_frames_0_and_tfps_off():
    frames = walk(6)
    no_coast = make(coast_frames=0)
    for dets in frames:
        no_coast.update(dets)
    assert len(no_coast.update(np.empty((0, 6)))) == 0
    # TFPS (Sec. 3.2.1): a detection born after frame 1 is hidden until confirmed, unless tfps is off.
    spurious = boxes([[500.0, 500.0]])
    on, off = make(tfps=True), make(tfps=False)
    for dets in frames[:3]:
        on.update(dets)
        off.update(dets)
    with_fp = np.vstack([frames[3], spurious])
    assert len(on.update(with_fp)) == 3
    out_off = off.update(with_fp)
    assert len(out_off) == 4 and 3 in out_off[:, 7]


def test_rows_of_every_kind_are_boxmot_s_float32_values():
    """Confirmed, born (TFPS off) and coasted rows hold float32 values, as BoxMOT's own trackers' rows do."""
    tracker = make(tfps=False, coast_frames=1)
    centres = ([[100.1, 100.3], [300.7, 120.9]], [[102.2, 100.8], [299.1, 121.7]])
    pair = [boxes(c, size=(10.3, 7.7), conf=0.7) for c in centres]
    frames = [*pair, *pair, np.vstack([pair[0][:1], boxes([[500.3, 400.6]], size=(9.1, 6.3), conf=0.7)])]
    for dets in frames:
        out = tracker.update(dets)
        np.testing.assert_array_equal(out, np.float32(out))  # float64 rows of float32 values
        np.testing.assert_array_equal(out[out[:, 7] >= 0, 5], np.float32(0.7))
    # the last frame: target 0 matched, target 1 coasted, a birth shown unconfirmed
    np.testing.assert_array_equal(np.sort(out[:, 7]), [-1, 0, 1])
    born = [t for t in tracker.active_tracks if not t.is_activated]
    assert [t.id for t in born] == [int(out[out[:, 7] == 1, 4][0])]


@pytest.mark.parametrize("tfps", [True, False])
def test_plot_results_draws_what_update_output(tfps):
    """BoxMOT draws confirmed tracks only; the coasted ones (and births with TFPS off) are output, so drawn too."""
    tracker = make(coast_frames=1, tfps=tfps)
    frames = walk(6)
    for dets in frames:
        tracker.update(dets)
    out = tracker.update(np.vstack([frames[5][:2], boxes([[500.0, 400.0]])]))  # target 3 missed, a new one born
    drawn = sorted(t.id for t, _, _ in tracker.iter_tracks_for_display())
    assert drawn == sorted(out[:, 4].astype(int).tolist()) and len(drawn) == (3 if tfps else 4)
    coasted_id = int(out[out[:, 7] == -1, 4][0])
    assert [(s, style) for t, s, style in tracker.iter_tracks_for_display() if t.id == coasted_id] == [
        ("predicted", "dashed")]
    img = np.zeros((512, 640, 3), np.uint8)
    x1, y1, x2, y2 = out[out[:, 7] == -1, :4][0].astype(int)
    assert tracker.plot_results(img, show_trajectories=False)[y1 - 2:y2 + 3, x1 - 2:x2 + 3].any()


def test_every_track_uses_the_tracker_s_own_akkf_filter():
    tracker = make(alpha=0.2)
    other = make(alpha=0.3)
    for dets in walk(5):
        tracker.update(dets)
        other.update(dets)
    assert isinstance(tracker.kalman_filter, BoxMOTAKKFFilter) and tracker.kalman_filter.alpha == 0.2
    assert all(t.kalman_filter is tracker.kalman_filter for t in tracker.active_tracks)
    assert tracker.kalman_filter is not other.kalman_filter


def test_unknown_option_is_a_type_error():
    with pytest.raises(TypeError, match="typo_thresh"):
        make(typo_thresh=0.3)
    with pytest.raises(TypeError, match="typo_thresh"):
        AKKFBotSort(typo_thresh=0.3)


@pytest.mark.parametrize(
    ("key", "value"),
    [("alpha", 2.0), ("beta", 0.0), ("eps", -1.0), ("aamd", 1), ("aamd_mode", "never"), ("tfps", "yes"),
     ("coast_frames", -1), ("coast_frames", 1.5), ("match_metric", "giou"), ("iou_buffer", -0.1),
     ("gate_thresh", 0.0)],
)
def test_bad_akkf_value_names_the_key(key, value):
    with pytest.raises(ConfigError, match=f"'{key}'"):
        make(**{key: value})


def test_akkf_match_costs_replace_asso_func_so_they_need_iou():
    with pytest.raises(ConfigError, match="asso_func"):
        make(match_metric="centre", asso_func="giou")
    with pytest.raises(ConfigError, match="asso_func"):  # the tuned defaults are buffered IoU
        make(asso_func="giou")
    plain = make(match_metric="iou", iou_buffer=0.0, iou_buffer_lost=0.0, asso_func="giou")
    assert plain._asso_func_base_name == "giou"  # with plain IoU, BoxMOT's option works as usual


def test_coast_frames_must_not_outlive_the_lost_track():
    with pytest.raises(ConfigError, match="coast_frames"):
        make(coast_frames=31, track_buffer=30)
    assert make(coast_frames=30, track_buffer=30).coast_frames == 30


def test_variable_dt_and_kf_noise_scales_are_refused():
    with pytest.raises(ValueError, match="variable_dt"):
        make(variable_dt=True)
    with pytest.raises(ValueError, match="noise scaling"):
        make(kf_measurement_noise_scale=2.0)


@pytest.mark.parametrize(
    "options",
    [
        {"use_embeddings": False},
        {"use_embeddings": True},
        {"use_cmc": True, "cmc_method": "sof", "use_embeddings": False},
    ],
)
def test_requirements_follow_botsort_options(options):
    """Embeddings and CMC options mean what they mean for BoxMOT's botsort: the same required inputs."""
    akkf, botsort = make(**options), make("botsort", **options)
    assert akkf.requirements == botsort.requirements
    assert type(akkf.cmc) is type(botsort.cmc)


def test_filter_with_terms_off_equals_boxmot_xywh_filter():
    """Noise model check: BoxMOT's KalmanFilterXYWH (std weights 1/20, 1/160) is AKKF with AAMD/PAVB/DMNE off."""
    from boxmot.motion.kalman_filters.xywh import KalmanFilterXYWH

    rng = np.random.default_rng(0)
    stock, akkf = KalmanFilterXYWH(ndim=4), BoxMOTAKKFFilter(aamd=False, pavb=False, dmne=False, size_noise=0.05)
    z = np.column_stack([rng.uniform(0, 600, (6, 2)), rng.uniform(4, 60, (6, 2))])
    states = [akkf.initiate(row) for row in z]
    for (m, c), row in zip(states, z, strict=True):
        ms, cs = stock.initiate(row)
        np.testing.assert_allclose(m, ms, rtol=1e-12)
        np.testing.assert_allclose(c, cs, rtol=1e-12)
    mean, cov = np.array([s[0] for s in states]), np.array([s[1] for s in states])
    mean[:, 4:] = rng.normal(0, 2, (6, 4))
    for _ in range(3):
        pm, pc = akkf.multi_predict(mean, cov)
        sm, sc = stock.multi_predict(mean.copy(), cov.copy())
        np.testing.assert_allclose(pm, sm, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(pc, sc, rtol=1e-9, atol=1e-9)
        meas = pm[:, :4] + rng.normal(0, 1, (6, 4))
        updated = [akkf.update(m, c, zz) for m, c, zz in zip(pm, pc, meas, strict=True)]
        for (um, uc), m, c, zz in zip(updated, pm, pc, meas, strict=True):
            sm1, sc1 = stock.update(m, c, zz)
            np.testing.assert_allclose(um, sm1, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(uc, sc1, rtol=1e-7, atol=1e-9)
        mean, cov = np.array([u[0] for u in updated]), np.array([u[1] for u in updated])
    with pytest.raises(ValueError, match="dt"):
        akkf.multi_predict(mean, cov, dt=0.5)


def _swarm_frames(seed: int, n_frames: int = 40, n: int = 12) -> list[np.ndarray]:
    """Seeded rows of ``n`` drifting small targets: misses, low scores (second stage), three classes, empty frames."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(50, 600, (n, 2))
    vel = rng.normal(0, 1.5, (n, 2))
    size = rng.uniform(6, 16, (n, 2))
    cls = rng.choice([0.0, 3.0, float(2**40)], n)  # 2**40: BoxMOT maps it to a private kernel code and back
    cls[:2] = 2.0**41, 2.0**40  # another private code, first seen before 2**40 (which sorts first)
    frames = []
    for f in range(n_frames):
        keep = rng.random(n) > 0.15
        conf = np.where(rng.random(n) < 0.2, rng.uniform(0.12, 0.3, n), rng.uniform(0.5, 0.95, n))
        c = pos + vel * f + rng.normal(0, 0.4, (n, 2))
        rows = np.column_stack([c - size / 2, c + size / 2, conf, cls])[keep]
        frames.append(rows if f % 13 != 7 else rows[:0])
    return frames


@pytest.mark.parametrize("options", [{}, {"tfps": False, "coast_frames": 2}, {"match_metric": "centre"},
                                     {"use_cmc": True, "cmc_method": "sof"}])
def test_numpy_path_gives_boxmot_s_own_update_arrays_rows(options):
    """The NumPy in/out path of ``AKKFBotSort._update_arrays`` (no re-validation of its kernel's rows) returns the
    rows BoxMOT's ``BaseTracker._update_arrays`` returns, row for row, dtype and class codes included; frames are left
    out now and then without CMC, and with it (on textured frames that shift) the image reaches its camera-motion
    step as there."""
    from boxmot.trackers.base import BaseTracker

    ours, theirs = make(**options), make(**options)
    theirs._update_arrays = lambda **kw: BaseTracker._update_arrays(theirs, **kw)
    texture = np.random.default_rng(5).integers(0, 255, (700, 800, 3), dtype=np.uint8)
    shown = 0
    for k, dets in enumerate(_swarm_frames(seed=len(options))):
        frame = np.ascontiguousarray(texture[k: k + 640, 2 * k: 2 * k + 700])
        frame = frame if k % 3 or ours.requirements.frame else None  # CMC needs every frame
        a, b = ours.update(dets, frame), theirs.update(dets, frame)
        assert a.dtype == b.dtype == np.float64
        np.testing.assert_array_equal(a, b)
        shown += len(a)
    assert shown > 100 and float(2**40) in a[:, 6]  # many rows, the large class decoded back
    codes = ours._canonical_to_kernel_class_id
    assert codes == theirs._canonical_to_kernel_class_id and codes[2**41] > codes[2**40]  # in order of appearance


@pytest.mark.parametrize("route", ["numpy", "detections", "per_class", "obb"])
def test_only_numpy_rows_of_plain_boxes_bypass_boxmot_s_update_arrays(route, monkeypatch):
    """Which inputs take BoxMOT's own ``_update_arrays``: ``Detections`` (``Tracks`` out), per-class tracking and
    oriented boxes do; plain NumPy rows do not, and their rows still come out."""
    from boxmot.trackers.base import BaseTracker

    calls = []
    original = BaseTracker._update_arrays

    def spy(self, **kwargs):
        calls.append(kwargs["numpy_output"])
        return original(self, **kwargs)

    monkeypatch.setattr(BaseTracker, "_update_arrays", spy)
    tracker = make(per_class=route == "per_class", geometry="obb" if route == "obb" else "aabb")
    for k, dets in enumerate(walk(4)):
        if route == "obb":  # centre, size and angle rows
            dets = np.column_stack([(dets[:, :2] + dets[:, 2:4]) / 2, dets[:, 2:4] - dets[:, :2],
                                    np.full(len(dets), 0.3), dets[:, 4:]])
        if route == "detections":
            dets = Detections(geometry=Boxes(torch.as_tensor(dets[:, :4], dtype=torch.float32)),
                              scores=torch.as_tensor(dets[:, 4], dtype=torch.float32),
                              class_ids=torch.as_tensor(dets[:, 5], dtype=torch.int64), sample_id=f"frame-{k}")
        out = tracker.update(dets)
    assert len(out) == 3
    assert calls == ([] if route == "numpy" else [route != "detections"] * 4)
