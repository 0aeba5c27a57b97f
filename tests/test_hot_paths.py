"""The per-frame shortcuts of both integrations (issue 29: small-swarm speed) give what the hosts' own steps give.

Each shortcut replaces a host step on the common path (NumPy rows, no ReID, axis-aligned boxes) and must produce the
same objects and values; the host step still runs elsewhere (ReID, oriented boxes, subclasses), which is tested here
too.
"""

from __future__ import annotations

import sys
from types import MethodType

import numpy as np
import pytest
from conftest import boxmot_tracker

from akkf_plugin.association import pool_cost
from akkf_plugin.kalman import AKKFKalmanFilter
from akkf_plugin.runner import to_boxes

# rows x1, y1, x2, y2, conf, cls: high, low, the thresholds themselves (0.25 is high, 0.1 is dropped), a zero-width
# and a zero-height box, a NaN box and an inf score, a second class, and boxes under a pixel
ROWS = np.array([
    [10, 10, 20, 22, 0.9, 0], [40, 40, 51, 49, 0.2, 0], [70, 70, 80, 80, 0.25, 1], [90, 90, 99, 99, 0.1, 0],
    [100, 100, 100, 110, 0.9, 0], [120, 120, 130, 120, 0.9, 0], [np.nan, 5, 9, 9, 0.9, 0],
    [140, 140, 150, 152, np.inf, 0], [160, 160, 171.5, 169.25, 0.15, 0], [180, 180, 190, 190, 0.6, 0],
    [200, 200, 200.5, 210, 0.9, 0], [220, 220, 230, 220.5, 0.9, 0],  # under a pixel wide or high: still boxes
])
HIGH, LOW = [0, 2, 9, 10, 11], [1, 8]


def _objects(tracks: list) -> list[dict]:
    return [{k: (v.dtype, v.tolist()) if isinstance(v, np.ndarray) else (type(v), v) for k, v in vars(t).items()
             if k != "next_id"} for t in tracks]


def _host_detections(tracker, results):
    """Ultralytics' steps: its split (with this package's NaN filter), init_track of each part, idx per row."""
    high, low, mask_high, mask_low = tracker._split_detections(results)
    parts = [tracker.init_track(high), tracker.init_track(low)]
    for tracks, mask in zip(parts, (mask_high, mask_low), strict=True):
        for track, i in zip(tracks, np.flatnonzero(mask).tolist(), strict=True):
            track.idx = i
    return high, parts


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("track_column", [False, True])
def test_frame_detections_are_ultralytics_split_and_init_track(make_tracker, dtype, track_column):
    rows = ROWS if not track_column else np.insert(ROWS, 4, 7.0, axis=1)  # Boxes of tracked results: an id column
    from ultralytics.engine.results import Boxes

    results = Boxes(rows.astype(dtype), (512, 640))
    tracker = make_tracker("akkf.yaml")
    high, fast_high, fast_low = tracker._frame_detections(results, None, None)
    assert high is None  # no GMC reads the high-score results
    assert tracker.warning_tally.as_dict() == {"counts": {"nonfinite": 1}, "rows": {"nonfinite": 2}}
    _, (host_high, host_low) = _host_detections(make_tracker("akkf.yaml"), results)
    assert [t.idx for t in fast_high] == HIGH and [t.idx for t in fast_low] == LOW
    assert _objects(fast_high) == _objects(host_high) and _objects(fast_low) == _objects(host_low)
    assert {t.next_id for t in fast_high + fast_low} == {tracker._ids.__next__}
    assert fast_high[1].next_id() == 1 and fast_low[0].next_id() == 2  # the tracker's own ids, from 1
    scores = fast_high.scores
    assert scores.dtype == dtype and scores.tolist() == rows[HIGH, -2].astype(dtype).tolist()
    assert np.array_equal(fast_high.boxes, tracker._detection_boxes(list(fast_high)))  # a plain list: the objects'
    assert fast_high.boxes.dtype == np.float64


def test_frame_detections_of_empty_and_one_row_frames(make_tracker):
    tracker = make_tracker("akkf.yaml")
    assert tracker._frame_detections(to_boxes(np.zeros((0, 6))), None, None) == (None, [], [])
    _, high, low = tracker._frame_detections(to_boxes(ROWS[:1]), None, None)
    assert len(high) == 1 and low == [] and high[0].idx == 0 and high.boxes.shape == (1, 4)
    _, high, low = tracker._frame_detections(to_boxes(ROWS[1:2]), None, None)
    assert high == [] and len(low) == 1 and low[0].score == np.float32(0.2)


def test_frame_detections_build_the_high_results_for_ultralytics_gmc(make_tracker):
    tracker = make_tracker("akkf.yaml", gmc_method="sparseOptFlow")
    results = to_boxes(ROWS)
    high, _, _ = tracker._frame_detections(results, None, None)
    assert np.array_equal(high.data, results.data[HIGH])


def test_frame_detections_take_the_host_steps_for_a_subclass_obb_and_reid(make_tracker, monkeypatch):
    from akkf_plugin.integrations.ultralytics_trackers import AKKF

    calls = []

    class Mine(AKKF):
        def init_track(self, results, img=None):
            calls.append(len(results))
            return super().init_track(results, img)

    tracker = make_tracker("akkf.yaml")
    tracker.__class__ = Mine
    _, high, low = tracker._frame_detections(to_boxes(ROWS), None, None)
    assert calls == [5, 2] and [t.idx for t in high] == HIGH and high[0].next_id == tracker._ids.__next__
    reid = make_tracker("akkf.yaml")
    reid.args.with_reid = True
    monkeypatch.setattr(reid, "_split_detections", lambda r: calls.append("split") or AKKF._split_detections(reid, r))
    reid._frame_detections(to_boxes(ROWS), None, None)
    assert calls[-1] == "split"


def test_detection_template_is_botrack_s_constructor_built_once(make_tracker):
    from akkf_plugin.integrations.ultralytics_trackers import AKKFTrack

    tracker = make_tracker("akkf.yaml")
    a, b = tracker._bulk_tracks(np.array([[5.0, 6, 2, 4, 0], [7, 8, 2, 2, 1]]), np.float32([0.5, 0.6]), [0.0, 1.0])
    built = vars(AKKFTrack(np.array([50.0, 40.0, 10.0, 9.0, 3.0]), np.float32(0.5), np.float32(2.0)))
    template = tracker._template
    assert template.keys() == built.keys()
    assert {k: v for k, v in template.items() if k not in ("_tlwh", "score", "cls", "idx")} == \
        {k: v for k, v in built.items() if k not in ("_tlwh", "score", "cls", "idx")}
    assert a.__dict__ is not b.__dict__ and a._tlwh.tolist() == [4, 4, 2, 4] and b.idx == 1.0
    tracker.update(to_boxes(ROWS))
    tracker.update(to_boxes(ROWS))
    assert tracker._template is template and "next_id" not in template  # built once, never written


def test_init_track_with_reid_but_no_encoder_builds_in_bulk(make_tracker):
    from akkf_plugin.integrations.ultralytics_trackers import AKKFTrack, BuiltDetections

    tracker = make_tracker("akkf.yaml")
    tracker.args.with_reid, tracker.encoder = True, None
    tracks = tracker.init_track(to_boxes(ROWS[[0, 2]]), np.zeros((8, 8, 3), np.uint8))
    assert [type(t) for t in tracks] == [AKKFTrack, AKKFTrack] and type(tracks) is BuiltDetections


def test_built_detections_are_read_from_their_arrays(make_tracker):
    import torch
    from ultralytics.engine.results import Boxes

    tracker = make_tracker("akkf.yaml")
    _, high, _ = tracker._frame_detections(to_boxes(ROWS), None, None)
    boxes, scores = high.boxes.copy(), high.scores.copy()
    for det in high:  # the objects changed after the build: the arrays are what the stages read
        det._tlwh, det.score = det._tlwh + 50, np.float32(0.01)
    assert np.array_equal(tracker._detection_boxes(high), boxes) and tracker._detection_scores(high) is high.scores
    assert np.array_equal(tracker._detection_boxes(high, np.array([2, 0])), boxes[[2, 0]])
    assert np.array_equal(high.scores, scores)
    assert tracker._detection_scores(list(high)).tolist() == [np.float32(0.01)] * 5  # a plain list: its objects
    tensor_built = tracker.init_track(Boxes(torch.tensor(ROWS[[0, 2]], dtype=torch.float32), (512, 640)))
    assert tensor_built.scores is None
    got = tracker._detection_scores(tensor_built)
    assert isinstance(got, np.ndarray) and got.tolist() == [np.float32(0.9), np.float32(0.25)]


def test_built_detections_become_objects_only_when_read(make_tracker):
    tracker = make_tracker("akkf.yaml")
    _, high, low = tracker._frame_detections(to_boxes(ROWS), None, None)
    assert high._objects == [None] * 5 and len(high) == 5  # nothing built yet
    first = high[1]
    assert high[1] is first and high[-4] is first and high[0:2][1] is first  # built once, one object per row
    assert high._objects[0] is high[0] and high._objects[2:] == [None] * 3
    with pytest.raises(IndexError):
        high[5]
    assert [t.idx for t in high + low] == HIGH + LOW and [t.idx for t in [] + low] == LOW  # + as of lists
    assert high + [] == list(high) and isinstance(low + low, list)


def test_matches_read_unbuilt_detections_from_the_arrays_and_built_ones_from_the_objects(make_tracker):
    captured = []
    tracker = make_tracker("akkf.yaml")
    frame_detections = tracker._frame_detections
    tracker._frame_detections = lambda *a: captured.append(frame_detections(*a)) or captured[-1]
    rows = ROWS[[0, 2, 9]]
    for k in range(3):
        tracker.update(to_boxes(rows + [k, k, k, k, 0, 0]))
    high = captured[-1][1]
    assert high._objects == [None] * 3  # every detection matched: none became an object
    track_of = {t.idx: t for t in tracker.tracked_stracks}
    assert [track_of[i].score for i in range(3)] == rows[:, 4].astype(np.float32).tolist()
    assert [type(track_of[i].score) for i in range(3)] == [np.float32] * 3 and track_of[1].cls == np.float32(1)
    values = high.values(np.array([2, 0]))
    assert [type(v) for v in values] == [np.ndarray, np.ndarray, list]  # an array is taken at once
    assert [v.tolist() if isinstance(v, np.ndarray) else v for v in values] == [
        [np.float32(0.6), np.float32(0.9)], [0.0, 0.0], [2, 0]]
    high[2].score = np.float32(0.3)  # a reader changed a built detection: its attributes count
    assert high.values(np.array([2, 0])) is None and high.values(np.array([0, 1])) is not None

    def changed_before_its_match(*args):
        results_high, high, low = frame_detections(*args)
        high[0].score = np.float32(0.5)
        return results_high, high, low

    tracker._frame_detections = changed_before_its_match
    tracker.update(to_boxes(rows + [3, 3, 3, 3, 0, 0]))
    assert {t.idx: t.score for t in tracker.tracked_stracks}[0] == np.float32(0.5)


def _a_pool(tracker, frames: int = 6):
    """A tracker after a few frames of three targets, one of them missed in the last frame (a lost track)."""
    rows = ROWS[[0, 2, 9]].copy()
    for k in range(frames):
        step = rows + [k, k, k, k, 0, 0]
        tracker.update(to_boxes(step[:2] if k == frames - 1 else step))
    return tracker


@pytest.mark.parametrize("fuse", [True, False])
def test_first_stage_cost_is_the_pool_cost_fused_as_ultralytics(make_tracker, fuse):
    from ultralytics.trackers.utils import matching
    from ultralytics.trackers.utils.stracks import joint_stracks

    from akkf_plugin.integrations.ultralytics_trackers import TrackState

    tracker = _a_pool(make_tracker("akkf.yaml", fuse_score=fuse))
    assert tracker.lost_stracks
    _, dets, _ = tracker._frame_detections(to_boxes(ROWS[[0, 2, 9]] + [6, 6, 6, 6, 0, 0]), None, None)
    pool = joint_stracks(tracker._split_tracked()[1], tracker.lost_stracks)
    tracker.multi_predict(pool)
    assert tracker._pool_lost[0] is pool and tracker._pool_lost[1].tolist() == [t.state != TrackState.Tracked
                                                                               for t in pool]
    c = tracker.config
    cost = pool_cost(pool, *tracker._boxes(pool, dets), c.match_metric, c.iou_buffer, c.iou_buffer_lost,
                     c.gate_thresh, TrackState.Tracked, c.lost_buffer_reach)
    got = tracker.get_dists(pool, dets)
    assert np.array_equal(got, matching.fuse_score(cost, dets) if fuse else cost)
    lost = next(t for t in pool if t.state != TrackState.Tracked)
    lost.state = TrackState.Tracked  # after the prediction: its first-stage cost keeps the predicted pool's mask
    assert np.array_equal(tracker._cost(pool, dets), cost)
    tracker._apply_matches(np.array([[0, 0], [1, 1]]), pool, dets, [], [])
    assert tracker._pool_lost is None and tracker._predicted is None
    assert not np.array_equal(tracker._cost(pool, dets), cost)  # now read from the states


def test_pool_cost_reads_a_given_lost_mask():
    class T:
        def __init__(self, state):
            self.state, self.covariance = state, np.eye(8)

    tracks = [T(1), T(1)]
    boxes, dets = np.array([[0.0, 0, 10, 10], [100, 0, 10, 10]]), np.array([[16.0, 0, 10, 10]])
    own = pool_cost(tracks, boxes, dets, "iou", 0.0, 1.0, 1.0, 1)
    told = pool_cost(tracks, boxes, dets, "iou", 0.0, 1.0, 1.0, 1, lost=np.array([True, False]))
    assert own[0, 0] == 1.0 and told[0, 0] < 1.0 and told[1, 0] == own[1, 0] == 1.0


def test_without_gmc_the_prediction_batch_survives_the_camera_motion_step(make_tracker):
    tracker = _a_pool(make_tracker("akkf.yaml"))
    pool = list(tracker.tracked_stracks)
    tracker.multi_predict(pool)
    batch, means = tracker._predicted, [t.mean.copy() for t in pool]
    tracker._pre_first_associate(pool, [], np.zeros((64, 64, 3), np.uint8), None)
    assert tracker._predicted is batch and all(np.array_equal(m, t.mean) for m, t in zip(means, pool, strict=True))


def test_coasted_tracks_with_a_collapsed_size_are_not_output(make_tracker):
    tracker = _a_pool(make_tracker("akkf.yaml", coast_min_hit_rate=0.0))
    coasted = [t for t in tracker.lost_stracks if tracker.frame_id - t.end_frame <= 1]
    assert coasted
    rows = tracker._format_output()
    assert (rows[:, 7] == -1).sum() == len(coasted)
    for w, h, shown in ((-1.0, 5.0, False), (5.0, 0.0, False), (5.0, 0.5, True), (0.5, 5.0, True)):
        coasted[0].mean[2:4] = w, h  # a predicted size at or below zero: not a box; under a pixel: a box
        rows = tracker._format_output()
        assert (rows[:, 7] == -1).sum() == len(coasted) - 1 + shown and (coasted[0].track_id in rows[:, 4]) == shown
        assert rows.dtype == np.float32 and rows.shape[1] == 8


@pytest.mark.parametrize(("aspect", "h", "shown"), [(-1.0, 5.0, False), (0.0, 5.0, False), (1.0, 0.0, False),
                                                    (1.0, 0.5, True), (0.1, 5.0, True)])
def test_bytetrack_coasted_tracks_with_a_collapsed_size_are_not_output(make_tracker, aspect, h, shown):
    tracker = _a_pool(make_tracker("bytetrack_tfps_coast.yaml", coast_min_hit_rate=0.0))
    coasted = [t for t in tracker.lost_stracks if tracker.frame_id - t.end_frame <= 1]
    assert coasted and (tracker._format_output()[:, 7] == -1).sum() == len(coasted)
    coasted[0].mean[2:4] = aspect, h  # ByteTrack's state: centre, aspect w / h, height
    rows = tracker._format_output()
    assert (rows[:, 7] == -1).sum() == len(coasted) - 1 + shown and (coasted[0].track_id in rows[:, 4]) == shown


# ----------------------------------------------------------------------------------------------------------------
# The AKKF filter's terms in fewer NumPy calls: the formulas of kalman.py's docstrings, bit for bit.
# ----------------------------------------------------------------------------------------------------------------
def test_noise_terms_are_the_bot_sort_formulas_bit_for_bit():
    kf = AKKFKalmanFilter(size_noise=0.3)
    mean = np.c_[np.random.default_rng(0).uniform(1, 40, (7, 4)), np.zeros((7, 4))]
    w, h = mean[:, 2:3], mean[:, 3:4]
    pos, vel = 1.0 / 20, 1.0 / 160
    q = np.square(np.concatenate([pos * w, pos * h, pos * w, pos * h, vel * w, vel * h, vel * w, vel * h], axis=1))
    r = np.square(np.concatenate([pos * w, pos * h, 0.3 * w, 0.3 * h], axis=1))
    assert np.array_equal(kf._process_noise(mean), q) and np.array_equal(kf._measurement_noise(mean), r)


def test_retention_in_unobserved_mode_damps_only_marked_tracks_and_floors_pavb():
    kf = AKKFKalmanFilter(aamd=True, aamd_mode="unobserved", pavb=True, alpha=0.5, beta=10.0, gamma=2.0, eps=0.5)
    mean = np.zeros((3, 8))
    mean[:, 2:4] = [[10.0, 4.0], [1.0, 1.0], [0.1, 20.0]]
    for unobserved in (None, np.zeros(3, bool)):
        r = kf.retention(mean, unobserved)
        assert np.array_equal(r[:, :2], np.ones((3, 2)))
    r = kf.retention(mean, np.array([True, False, True]))
    area = np.array([40.0, 1.0, 2.0])
    assert np.array_equal(r[:, 0], [1 - 0.5 * 40 / 50, 1.0, 1 - 0.5 * 2 / 12]) and np.array_equal(r[:, 0], r[:, 1])
    assert np.array_equal(r[:, 2:], [[1 - 2 / 10, 1 - 2 / 4], [0.0, 0.0], [0.0, 1 - 2 / 20]])
    always = AKKFKalmanFilter(aamd=True, aamd_mode="always", pavb=False, alpha=0.5, beta=10.0)
    assert np.array_equal(always.retention(mean)[:, 0], 1 - 0.5 * area / (area + 10.0))


def test_update_of_float32_states_is_the_float64_update():
    kf = AKKFKalmanFilter(size_noise=0.3)
    mean = np.array([[50.3, 40.7, 10.3, 8.9, 1, 0, 0, 0]], np.float32)
    cov = np.diag([4.0, 4, 2, 2, 1, 1, 1, 1])[None]
    z = np.array([[52.1, 41.3, 11.7, 8.2]])
    got, want = kf.multi_update(mean, cov, z), kf.multi_update(mean.astype(np.float64), cov, z)
    assert got[0].dtype == np.float64 and all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))


@pytest.mark.parametrize("dmne", [False, True])
def test_update_applies_rho_and_the_nsa_factor(dmne):
    kf = AKKFKalmanFilter(dmne=dmne, kappa=3.0)
    mean = np.array([[50.0, 40, 10, 8, 1, 0, 0, 0]])
    cov = np.diag([4.0, 4, 2, 2, 1, 1, 1, 1])[None]
    z = np.array([[52.0, 41, 14, 8]])
    rho = 1 + 3.0 * ((14 / 8 - 10 / 8) / (10 / 8)) ** 2 if dmne else 1.0
    r = np.array([10 / 20, 8 / 20, kf.params.size_noise * 10, kf.params.size_noise * 8]) ** 2
    for conf, scale in ((None, 1.0), (np.array([0.9]), 0.1)):
        s = cov[0, :4, :4] + np.diag(rho * scale * r)
        gain = cov[0, :, :4] @ np.linalg.inv(s)
        m, _ = kf.multi_update(mean, cov, z, conf)
        np.testing.assert_allclose(m[0], mean[0] + gain @ (z[0] - mean[0, :4]), rtol=1e-12)


def test_linear_assignment_returns_int_matches_and_both_unmatched_sides():
    from akkf_plugin.association import linear_assignment

    cost = np.array([[0.1, 0.9, 0.9], [0.9, 0.9, 0.2], [0.9, 0.9, 0.9], [0.9, 0.3, 0.9]])
    matches, rows, cols = linear_assignment(cost, 0.5)
    assert matches.dtype == np.dtype(int) and matches.tolist() == [[0, 0], [1, 2], [3, 1]]
    assert rows.tolist() == [2] and cols.tolist() == []
    matches, rows, cols = linear_assignment(cost.T, 0.25)
    assert matches.tolist() == [[0, 0], [2, 1]] and rows.tolist() == [1] and cols.tolist() == [2, 3]


# ----------------------------------------------------------------------------------------------------------------
# BoxMOT: the kernel's split and pool, the cached detection template, the class codes.
# ----------------------------------------------------------------------------------------------------------------
def _frames(n: int = 30, frames: int = 25, seed: int = 1) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    pos, vel, size = rng.uniform(20, 400, (n, 2)), rng.normal(0, 1, (n, 2)), rng.uniform(6, 16, (n, 2))
    out = []
    for _ in range(frames):
        pos = pos + vel
        seen = rng.random(n) > 0.15
        c, wh = pos[seen], size[seen]
        out.append(np.c_[c - wh / 2, c + wh / 2, rng.uniform(0.12, 0.95, len(c)), rng.integers(0, 2, len(c))])
    return out


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_boxmot_split_rows_are_botsort_s_split(dtype):
    from boxmot.trackers.box.botsort.tracker import BotSort

    tracker = boxmot_tracker()
    dets = np.c_[_frames(12, 1)[0][:, :5], np.arange(10, 10 + len(_frames(12, 1)[0])) % 3 - 1].astype(dtype)
    dets[0, 4], dets[1, 4] = tracker.track_low_thresh, tracker.track_high_thresh  # neither stage's (both > and <)
    dets[2, 4] = np.nextafter(dets.dtype.type(tracker.track_high_thresh), dets.dtype.type(1))
    mine = tracker._split_rows(dets)
    full, first, _, second = BotSort._split_detections(tracker, dets, None)
    for a, b in zip(mine, (full, first, second), strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    staged = set(mine[1][:, 6]) | set(mine[2][:, 6])
    assert len(mine[1]) and len(mine[2]) and 2 in mine[1][:, 6] and not {0, 1} & staged
    for other in (dets[:, :5], np.c_[dets, np.zeros(len(dets))], dets.astype(np.int64), dets[0]):
        assert tracker._split_rows(other) is None
    half = dets.copy()
    half[0, 5] = 0.5
    assert tracker._split_rows(half) is None  # BoxMOT's batch refuses it, with its own error
    with pytest.raises(ValueError, match="integers"):
        tracker._track_detections(half, None)
    tracker.use_embeddings = True
    assert tracker._split_rows(dets) is None


@pytest.mark.parametrize("settings", [{}, {"tfps": False, "coast_frames": 2}, {"lost_cascade": True}])
def test_boxmot_kernel_equals_botsort_s_kernel(settings):
    from boxmot.trackers.box.botsort.tracker import BotSort
    from test_swarm_scale import boxmot_pool_state

    fast, stock = boxmot_tracker(**settings), boxmot_tracker(**settings)
    stock._track_detections = MethodType(BotSort._track_detections, stock)
    for k, frame in enumerate(_frames()):
        a, b = fast.update(frame), stock.update(frame)
        assert a.shape == b.shape and np.array_equal(a, b), f"frame {k + 1}"
        assert boxmot_pool_state(fast) == boxmot_pool_state(stock), f"frame {k + 1}"
    assert len(fast.active_tracks) > 10


def test_boxmot_detection_template_is_built_once_and_follows_the_allocator(monkeypatch):
    from boxmot.trackers.common.tracking.track import TrackIdAllocator

    import akkf_plugin.integrations.boxmot_tracker as module

    built, real = [], module._strack_template
    monkeypatch.setattr(module, "_strack_template", lambda *a: built.append(a[:2]) or real(*a))
    tracker = boxmot_tracker()
    frames = _frames(8, 6)
    for frame in frames[:3]:
        tracker.update(frame)
    assert len(built) == 1
    tracker.id_allocator = TrackIdAllocator(start=500)
    tracker.update(frames[3] + [300, 300, 300, 300, 0, 0])  # new targets elsewhere: births
    assert len(built) == 2 and built[-1][0] is tracker.id_allocator
    assert min(t.id for t in tracker.active_tracks if t.start_frame == 4) >= 500
    tracker.max_obs = 7
    tracker.update(frames[4])
    assert len(built) == 3 and built[-1][1] == 7
    assert all(t.history_observations.maxlen == 7 for t in tracker.active_tracks if t.start_frame == 5)


def test_boxmot_detections_use_the_given_template():
    from akkf_plugin.integrations.boxmot_tracker import _Detections, _strack_template

    tracker = boxmot_tracker()
    rows = np.c_[_frames(4, 1)[0][:, :6], np.arange(len(_frames(4, 1)[0]))].astype(np.float32)
    template = _strack_template(tracker.id_allocator, 9, rows[0])
    given = _Detections(rows, template)
    assert given._template is template and given[1].history_observations.maxlen == 9
    assert given[0].id_allocator is tracker.id_allocator and given[1].xywh.tolist() == given.xywh[1].tolist()
    assert given.xywh.dtype == np.float32 and np.array_equal(given.xywh[:, 2], rows[:, 2] - rows[:, 0])


def test_boxmot_kernel_takes_botsort_s_split_only_with_embeddings(monkeypatch):
    from boxmot.trackers.box.botsort.tracker import BotSort

    calls, split = [], BotSort._split_detections
    monkeypatch.setattr(BotSort, "_split_detections", lambda self, *a: calls.append(1) or split(self, *a))
    tracker = boxmot_tracker()
    frame = _frames(6, 1)[0]
    tracker.update(frame)
    dets = np.c_[frame, np.zeros(len(frame))][:, :6]
    tracker._track_detections(dets, None, masks=np.ones((len(dets), 4, 4), bool))
    assert calls == []  # rows split directly, masks or not (BotSort's kernel does not read them)
    tracker._track_detections(dets, None, embs=np.ones((len(dets), 4), np.float32))
    assert calls == [1]


@pytest.mark.parametrize("classes", [[3], [0, 2], [5, 2**40]])
def test_boxmot_class_codes_of_one_and_many_classes_are_boxmot_s(classes):
    from boxmot.trackers.base import BaseTracker

    fast, stock = boxmot_tracker(), boxmot_tracker()
    stock._update_arrays = MethodType(BaseTracker._update_arrays, stock)
    rng = np.random.default_rng(0)
    for k, frame in enumerate(_frames(10, 8)):
        frame[:, 5] = rng.choice(classes, len(frame))
        a, b = fast.update(frame), stock.update(frame)
        assert np.array_equal(a, b), f"frame {k + 1}"
    assert set(a[:, 6].tolist()) <= set(map(float, classes)) and len(a)


def test_boxmot_boxes_of_tracks_outside_the_batch_are_their_current_boxes(monkeypatch):
    from boxmot.trackers.box.botsort.track import STrack

    import akkf_plugin.integrations.boxmot_tracker as module

    tracker = boxmot_tracker()
    for frame in _frames(12, 8):
        tracker.update(frame)
    pool = [*tracker.active_tracks, *tracker.lost_stracks]
    tracker._multi_predict(pool)
    with monkeypatch.context() as mp:  # the predicted pool's boxes are the batch's, not stacked again
        mp.setattr(module, "_states", lambda tracks: pytest.fail("stacked the states"))
        got, _ = tracker._boxes(pool, tracker._create_detections(_frames(12, 9)[-1][:4], None))
    assert np.array_equal(got, tracker._predicted[1][:, :4]) and got.base is not tracker._predicted[1]
    tracker._predicted = None
    tracks = [t for t in tracker.active_tracks if t.is_activated][::2]
    assert len(tracks) > 3 and tracker._predicted_batch(tracks) is None
    dets = tracker._create_detections(_frames(12, 9)[-1][:4], None)
    got, _ = tracker._boxes(tracks, dets)
    want = np.array([t._current_aabb_xywh() for t in tracks])
    assert got.dtype == np.float64 and got.shape == want.shape and np.array_equal(got, want)
    got[0, 0] += 5  # the boxes are a new array, not the states
    assert tracks[0].mean[0] == want[0, 0]

    class Shifted(STrack):  # a track whose box is not its state's: its own method
        def _current_aabb_xywh(self):
            return (self.mean[:4] + 1.0).astype(np.float32)

    tracks[1].__class__ = Shifted
    got, _ = tracker._boxes(tracks, dets)
    assert got.dtype == np.float64 and np.array_equal(got[0], want[0])
    assert np.array_equal(got[1], (want[1] + 1.0).astype(np.float32))
    assert tracker._boxes([], dets)[0].shape == (0, 4)


def test_oriented_boxes_take_ultralytics_update_so_the_angle_follows_the_detections(make_tracker):
    from ultralytics.engine.results import OBB

    tracker = make_tracker("akkf.yaml", gmc_method="none")
    for k in range(4):  # three rotated targets, their angles turning each frame
        angles = np.array([0.1, 0.5, 1.0]) + 0.05 * k
        rows = np.c_[[100.0, 200, 300] + np.full(3, 2.0 * k), [100.0, 150, 200], [30.0] * 3, [12.0] * 3, angles,
                     [0.9] * 3, [0] * 3]
        out = tracker.update(OBB(rows.astype(np.float32), (512, 640)), None)
    assert len(out) == 3 and len(tracker.tracked_stracks) == 3
    got = {t.idx: t.angle for t in tracker.tracked_stracks}
    assert [got[i] for i in range(3)] == angles.astype(np.float32).tolist()
    np.testing.assert_allclose(out[np.argsort(out[:, -1]), 4], angles, rtol=1e-6)


def test_reid_without_an_encoder_tracks_as_without_reid(make_tracker):
    """ReID on but no encoder: the detections carry no feature, and Ultralytics' per-track update of their matches
    (the ReID path) gives the tracks the stacked update gives without ReID."""
    from test_swarm_scale import pool_state

    plain, reid = make_tracker("akkf.yaml", gmc_method="none"), make_tracker("akkf.yaml", gmc_method="none")
    reid.args.with_reid, reid.encoder = True, None
    for k, frame in enumerate(_frames(30, 12)):
        a, b = plain.update(to_boxes(frame)), reid.update(to_boxes(frame))
        assert np.array_equal(a, b) and pool_state(plain) == pool_state(reid), f"frame {k + 1}"
    assert len(plain.tracked_stracks) > 10


def _row_cases() -> list[tuple[object, bool]]:
    """Rows for BoxMOT's parse (``(rows, is_obb)``): valid float rows first (the array path), then every kind of bad."""
    good = np.array([[10, 10, 20, 22, 0.9, 0], [40, 40, 51, 49, 0.0, 3], [7.5, 1, 8, 2.25, 1.0, -0.0]])
    obb = np.array([[15, 16, 10, 12, 0.3, 0.9, 0], [45, 45, 0.5, 0.25, -1.0, 0.2, 2]])  # boxes under a pixel
    valid = [(good, False), (good.astype(np.float32), False), (np.zeros((0, 6), np.float32), False),
             (np.zeros((0, 6)), False), (obb, True), (obb.astype(np.float32), True),
             (np.c_[good[:, :5], [2.0**53, 1, 0]], False), (good.astype(np.int64), False)]  # ints: BoxMOT's path

    def bad(row: int, col: int, value: float, rows: np.ndarray = good) -> np.ndarray:
        out = rows.copy()
        out[row, col] = value
        return out

    invalid = [(bad(1, 0, np.nan), False), (bad(2, 3, np.inf), False), (bad(0, 4, np.nan), False),
               (bad(0, 4, 1.0000001), False), (bad(1, 4, -0.01), False), (bad(0, 5, 1.5), False),
               (bad(1, 5, -1.0), False), (bad(2, 5, 2.0**53 + 2), False), (bad(0, 5, np.inf), False),
               (bad(0, 5, np.nan), False), (bad(0, 2, 10.0), False), (bad(1, 3, 40.0), False),
               (bad(1, 3, 39.0), False), (bad(0, 2, 9.0), False),
               (bad(2, 2, 1e39), False), (bad(0, 2, 0.0, obb), True), (bad(1, 3, -1.0, obb), True),
               (bad(0, 6, 0.5, obb), True), (good.astype(bool), False),
               (good[:, :5], False), (good, True), (obb, False), (good.tolist(), False), (good[:, None], False),
               (good.view(type("Rows", (np.ndarray,), {})), False)]
    return [(rows, obb_, True) for rows, obb_ in valid] + [(rows, obb_, False) for rows, obb_ in invalid]


@pytest.mark.filterwarnings("error")  # neither parse warns (a float32 overflow is an error, not a warning)
@pytest.mark.parametrize(("rows", "is_obb", "valid"), _row_cases())
def test_boxmot_parse_of_akkf_rows_is_boxmot_s_parse(rows, is_obb, valid):
    import boxmot.trackers.base as base

    import akkf_plugin.integrations.boxmot_tracker as module

    host = base.parse_numpy_detection_rows.__wrapped__
    assert (module._parsed_rows(rows, is_obb) is not None) == (valid and isinstance(rows, np.ndarray)
                                                               and rows.dtype.kind == "f")
    token = module._OWN_ROWS.set(rows)
    try:
        try:
            want = host(rows, is_obb=is_obb)
        except (TypeError, ValueError) as e:
            assert not valid
            with pytest.raises(type(e)) as got:
                base.parse_numpy_detection_rows(rows, is_obb=is_obb)
            assert str(got.value) == str(e)
            return
        assert valid
        got = base.parse_numpy_detection_rows(rows, is_obb=is_obb)
    finally:
        module._OWN_ROWS.reset(token)
    assert type(got) is type(want)
    for name in ("geometry", "scores", "class_ids"):
        a, b = getattr(got, name), getattr(want, name)
        assert a.dtype == b.dtype and a.shape == b.shape and a.flags.c_contiguous and np.array_equal(a, b)
        assert np.array_equal(np.signbit(a), np.signbit(b))


def test_akkf_update_parses_its_own_rows_at_once_and_other_trackers_rows_at_boxmot(monkeypatch):
    import akkf_plugin.integrations.boxmot_tracker as module

    seen = []

    def spy(rows, is_obb):
        out = parsed(rows, is_obb)
        seen.append((rows, out is not None))
        return out

    parsed = module._parsed_rows
    monkeypatch.setattr(module, "_parsed_rows", spy)
    frames = _frames(12, 6)
    fast, stock = boxmot_tracker(), boxmot_tracker()
    fast_out = [fast.update(frame) for frame in frames]
    assert [r for r, _ in seen] == frames and all(ok for _, ok in seen)
    assert module._OWN_ROWS.get() is None
    monkeypatch.setattr(module, "_parsed_rows", lambda rows, is_obb: None)  # every row to BoxMOT's own parse
    stock_out = [stock.update(frame) for frame in frames]
    assert all(a.dtype == b.dtype and np.array_equal(a, b) for a, b in zip(fast_out, stock_out, strict=True))
    assert len(fast_out[-1]) > 5
    monkeypatch.setattr(module, "_parsed_rows", spy)
    seen.clear()
    boxmot_tracker("botsort", use_embeddings=False).update(frames[0])  # another tracker's rows: BoxMOT's parse
    assert seen == []
    before = [(t.id, t.mean.tolist()) for t in fast.active_tracks]
    bad = frames[0].copy()
    bad[1, 4] = 1.5
    with pytest.raises(ValueError, match=r"Detection scores must be in the inclusive range \[0, 1\]"):
        fast.update(bad)
    assert seen[-1][1] is False and module._OWN_ROWS.get() is None
    assert [(t.id, t.mean.tolist()) for t in fast.active_tracks] == before  # rejected before any state changed


def test_row_parser_wrap_is_idempotent_and_skips_a_boxmot_without_the_parser():
    import boxmot.trackers.base as base
    from boxmot.trackers.common import input as host_input

    import akkf_plugin.integrations.boxmot_tracker as module

    wrapped = base.parse_numpy_detection_rows
    assert wrapped.__wrapped__ is host_input.parse_numpy_detection_rows
    assert getattr(wrapped, module._PARSER_MARK) is host_input.parse_numpy_detection_rows
    module._wrap_row_parser(base)
    assert base.parse_numpy_detection_rows is wrapped
    bare = type(sys)("bare")
    module._wrap_row_parser(bare)
    assert not hasattr(bare, "parse_numpy_detection_rows")


def test_row_parser_wrap_parses_marked_valid_rows_and_passes_every_other_call_through():
    import akkf_plugin.integrations.boxmot_tracker as module

    calls = []

    def host(detections, *, is_obb):
        calls.append((detections, is_obb))
        return "host"

    fake = type(sys)("fake")
    fake.parse_numpy_detection_rows = host
    module._wrap_row_parser(fake)
    wrapped = fake.parse_numpy_detection_rows
    assert wrapped is not host and wrapped.__wrapped__ is host and getattr(wrapped, module._PARSER_MARK) is host
    module._wrap_row_parser(fake)  # idempotent
    assert fake.parse_numpy_detection_rows is wrapped
    rows = np.array([[10, 10, 20, 22, 0.9, 0]])
    assert wrapped(rows, is_obb=False) == "host" and calls == [(rows, False)]  # not marked: BoxMOT's
    token = module._OWN_ROWS.set(rows)
    try:
        got = wrapped(rows, is_obb=False)
        assert np.array_equal(got.geometry, rows[:, :4]) and got.class_ids.tolist() == [0] and len(calls) == 1
        assert wrapped(rows.copy(), is_obb=False) == "host" and len(calls) == 2  # another array than the marked
        assert wrapped(rows, is_obb=True) == "host" and calls[-1] == (rows, True)  # fails a check: BoxMOT's
    finally:
        module._OWN_ROWS.reset(token)


def test_bulk_updates_take_plain_tracks_with_plain_featureless_detections_only():
    """The stacked bookkeeping (``_apply_plain_matches``) is for plain ``STrack`` detections without a feature;
    a detection with an appearance feature or of another track class takes BoxMOT's per-track steps."""
    from boxmot.trackers.box.botsort.track import STrack

    tracker = boxmot_tracker()
    rows = np.array([[10, 10, 20, 22, 0.9, 0], [40, 40, 51, 49, 0.8, 1], [70, 12, 80, 21, 0.85, 0]], np.float32)
    for _ in range(3):
        tracker.update(rows, np.zeros((128, 128, 3), np.uint8))
    tracks = list(tracker.active_tracks)
    assert len(tracks) == 3 and all(type(t) is STrack for t in tracks)
    dets = [STrack(np.r_[r, k], id_allocator=tracker.id_allocator, max_obs=tracker.max_obs) for k, r in enumerate(rows)]
    assert all(d.curr_feat is None for d in dets) and tracker._bulk_updates(tracks, dets) is True
    featured = STrack(np.r_[rows[0], 0], id_allocator=tracker.id_allocator, max_obs=tracker.max_obs,
                      feat=np.ones(8, np.float32))
    assert featured.curr_feat is not None and tracker._bulk_updates(tracks, [featured, *dets[1:]]) is False

    class Other(STrack):
        pass

    other = Other(np.r_[rows[2], 2], id_allocator=tracker.id_allocator, max_obs=tracker.max_obs)
    assert tracker._bulk_updates(tracks, [*dets[:2], other]) is False
