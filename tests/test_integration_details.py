"""Contracts of the two tracker classes that the scripted lifecycles do not reach: ReID cost as stock, output
dtypes and shapes (boxes and OBB), cost precision, the ByteTrack state layout, BoxMOT's filter signatures."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import box, boxmot_tracker, frames_from

from akkf_plugin.association import buffered_iou
from akkf_plugin.kalman import AKKFKalmanFilter
from akkf_plugin.runner import build_tracker, run_tracker, to_boxes

os.environ.setdefault("YOLO_OFFLINE", "1")
torch = pytest.importorskip("torch")


# ------------------------------------------------------------------------------------------------------------------
# Ultralytics side
# ------------------------------------------------------------------------------------------------------------------
def test_reid_cost_is_the_stock_botsort_cost_when_the_geometry_is_plain_iou():
    """get_dists with a vanishing buffer (our path) equals Ultralytics' BOTSORT.get_dists: fusion, ReID gating."""
    rng = np.random.default_rng(0)
    stock = build_tracker("botsort.yaml", gmc_method="none", with_reid=True, proximity_thresh=0.5,
                          appearance_thresh=0.8)
    ours = build_tracker("akkf.yaml", gmc_method="none", with_reid=True, proximity_thresh=0.5, appearance_thresh=0.8,
                         match_metric="iou", iou_buffer=1e-12, iou_buffer_lost=1e-12)
    assert not ours._plain_iou
    centres = rng.uniform(50, 250, (12, 2))
    base = np.eye(16)[:12] + 0.05 * rng.normal(size=(12, 16))
    dets0 = np.c_[centres - 10, centres + 10, np.full(12, 0.9), np.zeros(12)]
    for tracker in (stock, ours):
        tracker.update(to_boxes(dets0), None, feats=torch.tensor(base, dtype=torch.float32))
    moved = centres + rng.normal(0, 6, (12, 2))
    feats = np.roll(base, 1, axis=0) * 0.5 + base * rng.uniform(0, 1, (12, 1))  # a spread of similarities
    dets1 = np.c_[moved - 10, moved + 10, rng.uniform(0.3, 0.9, 12), np.zeros(12)]
    detections = stock.init_track(to_boxes(dets1), torch.tensor(feats, dtype=torch.float32))
    tracks = stock.tracked_stracks
    expected = stock.get_dists(tracks, detections)
    got = ours.get_dists(tracks, detections)
    np.testing.assert_allclose(got, expected, atol=1e-6)
    assert (expected < 1).sum() > 12  # the scene exercises ReID costs below 1 ...
    assert ((expected > 0) & (expected < 1)).any()  # ... and the gating


def test_output_rows_are_float32_and_empty_output_has_8_columns():
    tracker = build_tracker("akkf.yaml", gmc_method="none")
    outs = list(run_tracker(tracker, frames_from([[box(100, 100, 20, 16)]] * 3 + [[]])))
    assert all(o.dtype == np.float32 for o in outs)
    assert outs[3].shape == (1, 8) and outs[3][0, 7] == -1  # the coasted row
    empty = next(run_tracker(build_tracker("akkf.yaml", gmc_method="none"), frames_from([[]])))
    assert empty.shape == (0, 8) and empty.dtype == np.float32


def test_oriented_boxes_give_9_column_rows_with_coasting():
    from ultralytics.engine.results import OBB

    tracker = build_tracker("akkf.yaml", gmc_method="none", coast_frames=1)
    outs = []
    for k in range(4):
        rows = [[100 + 2 * k, 100, 30, 20, 0.3, 0.9, 0]] if k < 3 else []
        outs.append(tracker.update(OBB(np.asarray(rows, np.float32).reshape(-1, 7), (512, 640))))
    assert outs[2].shape == (1, 9) and outs[3].shape == (1, 9) and outs[3][0, 8] == -1


def test_oriented_boxes_are_matched_by_their_rotated_overlap():
    """A 100x10 box turned 90 degrees moving 20 px a frame along its length: unrotated (even buffered) it does not
    overlap itself from one frame to the next."""
    from ultralytics.engine.results import OBB

    for name in ("akkf.yaml", "botsort.yaml"):  # buffered IoU configured, and the stock stages
        tracker = build_tracker(name, gmc_method="none")
        ids = []
        for k in range(8):
            rows = np.asarray([[320, 60 + 20 * k, 100, 10, np.pi / 2, 0.9, 0]], np.float32)
            ids.append(tracker.update(OBB(rows, (512, 640)))[:, 5].tolist())
        assert ids == [[1.0]] * 8, name  # one identity, output in every frame


def test_detection_boxes_enter_the_cost_in_float64():
    tracker = build_tracker("akkf.yaml", gmc_method="none", match_metric="iou", iou_buffer=0.3, iou_buffer_lost=0.3)
    tracker.update(to_boxes(np.array([[100.1, 80.3, 131.7, 104.9, 0.9, 0]])))
    dets = tracker.init_track(to_boxes(np.array([[103.3, 81.1, 133.9, 106.3, 0.9, 0]])))
    t = tracker.tracked_stracks
    tlwh = np.asarray(dets[0].tlwh, np.float64)
    expected = 1 - buffered_iou(t[0].mean[None, :4], np.r_[tlwh[:2] + tlwh[2:] / 2, tlwh[2:]][None], 0.3)
    np.testing.assert_array_equal(tracker._cost(t, dets), expected)


def test_bytetrack_hooks_use_the_xywh_box_not_the_xyah_state():
    """ByteTrack's state is (x, y, aspect, h): the buffered cost must use the box, so a 25 px jump of each of two
    targets is followed."""
    tracker = build_tracker("bytetrack_tfps_coast.yaml", match_metric="iou", iou_buffer=0.3, iou_buffer_lost=0.3,
                            coast_frames=1)
    frames = frames_from([[box(200, 200, 30, 24), box(400, 300, 20, 16)]] * 4
                         + [[box(225, 200, 30, 24), box(383, 300, 20, 16)]])
    outs = list(run_tracker(tracker, frames))
    assert sorted(outs[4][:, [4, 7]].tolist()) == [[1, 0], [2, 1]]  # matched by the buffered IoU, not coasted
    gated = build_tracker("bytetrack_tfps_coast.yaml", match_metric="centre", gate_thresh=2.0, coast_frames=1)
    assert sorted(list(run_tracker(gated, frames))[4][:, [4, 7]].tolist()) == [[1, 0], [2, 1]]  # and by the gate


def test_config_errors_name_the_tracker_class():
    from akkf_plugin import ConfigError

    with pytest.raises(ConfigError, match=r"^AKKF config: unknown key 'alhpa'"):
        build_tracker("akkf.yaml", alhpa=0.1)
    with pytest.raises(ConfigError, match=r"^ByteTrackHooks config: AKKFConfig|^ByteTrackHooks config: ByteTrack"):
        build_tracker("bytetrack_tfps_coast.yaml", coast_frames=-1)


# ------------------------------------------------------------------------------------------------------------------
# BoxMOT side
# ------------------------------------------------------------------------------------------------------------------
boxmot = pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
from akkf_plugin.integrations.boxmot_tracker import AKKFBotSort, BoxMOTAKKFFilter  # noqa: E402


def test_boxmot_filter_single_prediction_equals_the_batched_one():
    kf = BoxMOTAKKFFilter(alpha=0.3, beta=50.0, gamma=1.0)
    mean = np.array([50.0, 40.0, 10.0, 9.0, 2.0, -1.0, -0.5, 0.2])
    cov = np.diag(np.linspace(1, 2, 8))
    m1, c1 = kf.predict(mean, cov)
    mb, cb = kf.multi_predict(np.stack([mean, mean * 1.1]), np.stack([cov, cov]))
    np.testing.assert_array_equal(m1, mb[0])
    np.testing.assert_array_equal(c1, cb[0])
    tiny = mean.copy()
    tiny[2:4], tiny[6:8] = 0.5, -3.0  # would shrink below zero: floored at 1e-4 as BoxMOT's filter does
    assert kf.predict(tiny, cov)[0][2:4].tolist() == [1e-4, 1e-4]
    with pytest.raises(ValueError, match="dt = 1"):
        kf.predict(mean, cov, dt=0.5)


def test_boxmot_filter_empty_batch_and_pool_mismatch():
    kf = BoxMOTAKKFFilter()
    m, c = kf.multi_predict([], [])
    assert m.dtype == c.dtype == np.float64 and m.shape == (0,) and c.shape == (0,)
    m, c = kf.multi_predict(np.zeros((0, 8), np.float32), np.zeros((0, 8, 8), np.float32))
    assert (m.shape, c.shape, m.dtype, c.dtype) == ((0, 8), (0, 8, 8), np.float64, np.float64)
    kf.next_unobserved = np.array([True, False])
    with pytest.raises(RuntimeError, match=r"^BoxMOT predicted 3 tracks in one call where AKKFBotSort expected its "
                                           r"pool of 2"):
        kf.multi_predict(np.ones((3, 8)), np.tile(np.eye(8), (3, 1, 1)))


def test_boxmot_filter_update_applies_the_confidence_like_ultralytics():
    ours, ref = BoxMOTAKKFFilter(dmne=False), AKKFKalmanFilter(dmne=False)
    mean, cov = ref.initiate(np.array([50.0, 40.0, 10.0, 9.0]))
    z = np.array([52.0, 39.0, 11.0, 9.5])
    np.testing.assert_array_equal(ours.update(mean, cov, z, 0.7)[0], ref.update(mean, cov, z, 0.7)[0])
    np.testing.assert_array_equal(ours.update(mean, cov, z)[0], ref.update(mean, cov, z)[0])  # 0.0: no scaling
    assert not np.allclose(ours.update(mean, cov, z, 0.7)[0], ours.update(mean, cov, z)[0])


def test_boxmot_association_distance_on_arrays_is_boxmots():
    from boxmot.trackers.box.botsort.tracker import BotSort

    tracker = boxmot_tracker()
    a = np.array([[0.0, 0.0, 10.0, 10.0], [5.0, 5.0, 15.0, 15.0]])
    b = np.array([[2.0, 2.0, 12.0, 12.0]])
    expected = BotSort.association_distance(tracker, a, b)
    np.testing.assert_array_equal(tracker.association_distance(a, b), expected)
    for _ in range(2):
        tracker.update(np.array([[0.0, 0.0, 10.0, 10.0, 0.9, 0]]))
    tracks = tracker.active_tracks  # track objects against an array, and an array against track objects
    np.testing.assert_array_equal(tracker.association_distance(tracks, b), BotSort.association_distance(tracker,
                                                                                                        tracks, b))
    np.testing.assert_array_equal(tracker.association_distance(b, tracks), BotSort.association_distance(tracker,
                                                                                                        b, tracks))


def test_boxmot_constructor_errors_name_the_class_and_lifetime_uses_the_frame_rate():
    from akkf_plugin import ConfigError

    with pytest.raises(ConfigError, match=r"^AKKFBotSort: FilterParams: invalid value 2 for key 'alpha'"):
        AKKFBotSort(alpha=2)
    assert AKKFBotSort(track_buffer=60, coast_frames=40).coast_frames == 40  # BoxMOT's lifetime, not 30 frames
    t = AKKFBotSort(dmne=True, kappa=3.0, use_cmc=False)
    assert (t.filter_params.dmne, t.filter_params.kappa) == (True, 3.0)
    assert (t.kalman_filter.dmne, t.kalman_filter.kappa) == (True, 3.0)


def test_boxmot_coasted_rows_have_the_precision_of_its_own_rows_and_never_degenerate():
    tracker = boxmot_tracker(coast_frames=2)
    frames = [np.array([[100.13, 80.27, 131.71, 104.93, 0.9, 0]])] * 3
    for f in frames:
        tracker.update(f)
    out = tracker.update(np.zeros((0, 6)))
    assert out.shape == (1, 8) and out[0, 7] == -1
    np.testing.assert_array_equal(out[0, :4], out[0, :4].astype(np.float32))  # float32 values, as BoxMOT rows
    far = boxmot_tracker(coast_frames=2)
    for _ in range(3):
        far.update(np.array([[6000.0, 80.0, 6010.0, 90.0, 0.9, 0]]))
    track = far.active_tracks[0]
    track.mean[2], track.mean[6] = 1e-4, 0.0  # a box 1e-4 px wide at x = 6005: x1 == x2 in float32
    assert len(far.update(np.zeros((0, 6)))) == 0  # not output (BoxMOT rejects degenerate boxes)
    tall = boxmot_tracker(coast_frames=2)
    for _ in range(3):
        tall.update(np.array([[50.0, 6000.0, 60.0, 6010.0, 0.9, 0]]))
    track = tall.active_tracks[0]
    track.mean[3], track.mean[7] = 1e-4, 0.0  # degenerate in y only
    assert len(tall.update(np.zeros((0, 6)))) == 0


def test_a_partial_yaml_is_completed_with_the_validated_defaults_before_the_stock_init():
    """Keys a YAML leaves out are set on the host's args from the config defaults: the stock BOTSORT reads them."""
    from ultralytics.utils import IterableSimpleNamespace

    from akkf_plugin import AKKFConfig
    from akkf_plugin.integrations.ultralytics_trackers import AKKF

    args = IterableSimpleNamespace(tracker_type="akkf", track_buffer=45, alpha=0.3)
    tracker = AKKF(args)
    defaults = AKKFConfig()
    assert args.track_buffer == 45 and args.alpha == 0.3  # given keys are kept
    for key in ("track_high_thresh", "match_thresh", "proximity_thresh", "with_reid", "coast_frames", "beta"):
        assert getattr(args, key) == getattr(defaults, key), key
    assert tracker.proximity_thresh == defaults.proximity_thresh  # read by the stock BOTSORT.__init__
    frames = frames_from([[box(100.0 + 2 * k, 100.0, 12.0, 10.0)] for k in range(3)])
    out = [tracker.update(to_boxes(d)) for d in frames]
    assert len(out[-1]) == 1


@pytest.mark.parametrize("w", [0.0, -1.0, 0.5])
def test_a_coasted_prediction_is_output_only_with_a_positive_width_and_height(w):
    """A coasted track whose predicted width is not positive is no box and not output; one under 1 px is."""
    tracker = build_tracker("akkf.yaml", coast_frames=1)
    for dets in frames_from([[box(100.0 + 2 * k, 100.0, 12.0, 10.0)] for k in range(4)]):
        tracker.update(to_boxes(dets))
    original = tracker.multi_predict

    def predict_then_shrink(tracks):
        original(tracks)
        for t in tracks:
            t.mean[2] = w

    tracker.multi_predict = predict_then_shrink
    out = tracker.update(to_boxes(np.empty((0, 6))))
    assert len(out) == (1 if w > 0 else 0)
    if w > 0:
        assert out[0, 7] == -1 and out[0, 2] - out[0, 0] == pytest.approx(w)
