"""Buffered IoU and scale-aware gates: hand-computed values and the 10-pixel target that plain IoU loses."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, frames_from

from akkf_plugin import AKKFConfig, ConfigError
from akkf_plugin.association import buffered_iou, centre_gate_cost, mahalanobis_gate_cost, match_cost
from akkf_plugin.runner import run_tracker


def test_buffered_iou_hand_computed():
    a = np.array([[5.0, 5.0, 10.0, 10.0]])  # [0, 0, 10, 10]
    b = np.array([[20.0, 5.0, 10.0, 10.0]])  # [15, 0, 25, 10]: 5 px gap, no overlap
    assert buffered_iou(a, b, 0.0)[0, 0] == 0.0
    # b = 0.3: [-3, -3, 13, 13] and [12, -3, 28, 13]: intersection 1 x 16 = 16, union 256 + 256 - 16 = 496
    assert buffered_iou(a, b, 0.3)[0, 0] == pytest.approx(16 / 496)
    # buffer 0.2 makes them just touch (0 overlap); identical boxes stay at IoU 1 with any buffer
    assert buffered_iou(a, b, 0.2)[0, 0] == pytest.approx(0.0)
    assert buffered_iou(a, a, 0.7)[0, 0] == pytest.approx(1.0)


def test_buffered_iou_per_track_buffer_and_plain_equivalence():
    from ultralytics.utils.metrics import bbox_ioa

    rng = np.random.default_rng(0)
    t = np.c_[rng.uniform(0, 100, (6, 2)), rng.uniform(5, 20, (6, 2))]
    d = np.c_[rng.uniform(0, 100, (9, 2)), rng.uniform(5, 20, (9, 2))]
    xyxy = lambda x: np.c_[x[:, :2] - x[:, 2:] / 2, x[:, :2] + x[:, 2:] / 2]  # noqa: E731
    np.testing.assert_allclose(buffered_iou(t, d, 0.0), bbox_ioa(xyxy(t), xyxy(d), iou=True), atol=1e-6)
    per = buffered_iou(t, d, np.array([0.0, 0.5, 0.0, 0.5, 0.0, 0.5]))
    np.testing.assert_allclose(per[1::2], buffered_iou(t[1::2], d, 0.5))
    np.testing.assert_allclose(per[::2], buffered_iou(t[::2], d, 0.0))


@pytest.mark.parametrize("n, m", [(7, 5), (20, 15)])  # below and above SMALL_PAIRS
@pytest.mark.parametrize("buffer", ["per track", 0.0, 0.4])
def test_buffered_iou_matrix_is_the_pairwise_arithmetic_bit_for_bit(n, m, buffer):
    """The (N, M) matrix equals the pair-by-pair buffered IoU (the sparse stage's arithmetic) to the last bit."""
    from akkf_plugin.association import SMALL_PAIRS, _biou

    assert 7 * 5 <= SMALL_PAIRS < 20 * 15
    rng = np.random.default_rng(3)
    t = np.c_[rng.uniform(0, 60, (n, 2)), rng.uniform(2, 30, (n, 1)), rng.uniform(2, 8, (n, 1))]  # wide, flat
    d = np.c_[rng.uniform(0, 60, (m, 2)), rng.uniform(2, 8, (m, 1)), rng.uniform(2, 30, (m, 1))]  # narrow, tall
    b = rng.choice([0.0, 0.3, 1.5], n) if buffer == "per track" else buffer
    got = buffered_iou(t, d, b)
    rows, cols = np.divmod(np.arange(n * m), m)
    pairs = _biou(t[rows], d[cols], (0.5 + np.broadcast_to(b, (n,)))[rows, None])
    assert got.shape == (n, m) and 0 < (got > 0).sum() < n * m
    np.testing.assert_array_equal(got.ravel(), pairs)
    assert buffered_iou(t[:0], d, 0.3).shape == (0, m) and buffered_iou(t, d[:0], b).shape == (n, 0)
    t[0], d[0] = [5.0, 5.0, 0.3, 0.4], [5.0, 5.0, 0.3, 0.4]  # a sub-pixel box and itself: IoU 1, at any size
    assert buffered_iou(t, d, b)[0, 0] == pytest.approx(1.0)


def test_centre_gate_hand_computed():
    t = np.array([[100.0, 100.0, 10.0, 9.0]])
    d = np.array([[112.0, 105.0, 10.0, 9.0]])  # 13 px away, 12 px apart in x: no overlap; sqrt(w h) = sqrt(90)
    assert centre_gate_cost(t, d, 2.0)[0, 0] == pytest.approx(13 / (2 * np.sqrt(90)))
    cost = match_cost("centre", t, d, 0.0, 2.0)
    assert cost[0, 0] == pytest.approx(13 / (2 * np.sqrt(90)))  # no overlap at all, yet a finite cost < 1
    assert match_cost("iou", t, d)[0, 0] == 1.0


def test_mahalanobis_gate_hand_computed():
    t = np.array([[0.0, 0.0, 20.0, 10.0]])
    cov = np.zeros((1, 8, 8))
    cov[0, :2, :2] = [[3.0, 1.0], [1.0, 2.0]]
    d = np.array([[2.0, -1.0, 20.0, 10.0]])
    # S = [[3 + 1, 1], [1, 2 + 0.25]] (R = (20/20)^2, (10/20)^2); d^T S^-1 d with S^-1 = [[2.25, -1], [-1, 4]] / 8
    expected = (2.25 * 4 + 2 * 1 * 2 + 4 * 1) / 8.0
    assert mahalanobis_gate_cost(t, cov, d, 1.0)[0, 0] == pytest.approx(expected)
    assert mahalanobis_gate_cost(t, cov, d, 5.99)[0, 0] == pytest.approx(expected / 5.99)
    with pytest.raises(ValueError, match="covariances"):
        match_cost("maha", t, d)


def tiny_target(pattern="11111101111111"):
    """A 10x9 px target moving 8 px per frame; '0' = missed detection."""
    return frames_from([[box(50 + 8 * k, 100, 10, 9)] if c == "1" else [] for k, c in enumerate(pattern)])


def track_ids(make_tracker, **overrides):
    tracker = make_tracker("akkf.yaml", coast_frames=1, **overrides)
    return [o[:, 4].astype(int).tolist() for o in run_tracker(tracker, tiny_target())]


@pytest.mark.parametrize(
    "metric", [dict(match_metric="iou", iou_buffer=0.6, iou_buffer_lost=1.0),
               dict(match_metric="centre", gate_thresh=2.0), dict(match_metric="maha", gate_thresh=100.0)]
)
def test_tiny_fast_target_keeps_its_id_with_the_new_metric(make_tracker, metric):
    ids = track_ids(make_tracker, **metric)
    seen = [i for frame in ids for i in frame]
    assert set(seen) == {1}, ids  # one identity from start to end, through the missed frame
    assert all(frame == [1] for frame in ids)  # output every frame: coasted over the miss


def test_tiny_fast_target_loses_its_id_with_plain_iou(make_tracker):
    ids = track_ids(make_tracker, match_metric="iou", iou_buffer=0.0, iou_buffer_lost=0.0)
    seen = {i for frame in ids for i in frame}
    assert 1 in seen and seen != {1} or sum(map(len, ids)) < len(ids) // 2, ids  # broken or mostly missing


@pytest.mark.parametrize(
    ("key", "value"), [("match_metric", "giou"), ("iou_buffer", -0.1), ("iou_buffer_lost", 3.0), ("gate_thresh", 0.0)]
)
def test_association_keys_validated(key, value):
    with pytest.raises(ConfigError, match=key):
        AKKFConfig.from_mapping({key: value})


def test_costs_are_float64_whatever_the_input_precision():
    t32 = np.array([[100.3, 50.7, 10.1, 9.3]], np.float32)
    d32 = np.array([[103.9, 52.2, 9.7, 9.9], [90.0, 40.0, 12.0, 12.0]], np.float32)
    exact = buffered_iou(t32.astype(np.float64), d32.astype(np.float64), 0.3)
    got = buffered_iou(t32, d32, 0.3)
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, exact)  # computed in float64, not in float32


def test_sub_pixel_boxes_keep_exact_iou():
    a = np.array([[5.0, 5.0, 0.1, 0.1]])
    assert buffered_iou(a, a)[0, 0] == pytest.approx(1.0)
    b = np.array([[5.05, 5.0, 0.1, 0.1]])  # half overlap: 0.005 / (0.01 + 0.01 - 0.005)
    assert buffered_iou(a, b)[0, 0] == pytest.approx(1 / 3)


def test_centre_gate_per_pair_and_tiny_boxes():
    t = np.array([[0.0, 0.0, 10.0, 10.0], [100.0, 0.0, 0.5, 0.5]])
    d = np.array([[3.0, 4.0, 10.0, 10.0], [100.0, 6.0, 1.0, 1.0]])
    cost = centre_gate_cost(t, d, 2.0)
    expected = [[5 / 20, np.hypot(100, 6) / 20], [np.hypot(97, 4) / 1.0, 6 / 1.0]]  # sqrt(0.5 * 0.5) = 0.5
    np.testing.assert_allclose(cost, expected)
    # default gate 1: distance in box sizes
    np.testing.assert_allclose(match_cost("centre", t[:1], d[:1]), [[min(1 - buffered_iou(t[:1], d[:1])[0, 0],
                                                                         0.5)]])


def test_mahalanobis_gate_off_the_origin_and_with_a_tiny_covariance():
    t = np.array([[10.0, 20.0, 2.0, 2.0]])
    cov = np.zeros((1, 8, 8))
    cov[0, 0, 0], cov[0, 1, 1] = 0.01, 0.04
    d = np.array([[10.3, 19.6, 2.0, 2.0]])
    # S = diag(0.01 + 0.01, 0.04 + 0.01) (R = (2/20)^2): det 0.001 < 1, used as is
    expected = 0.3**2 / 0.02 + 0.4**2 / 0.05
    assert mahalanobis_gate_cost(t, cov, d, 1.0)[0, 0] == pytest.approx(expected)


def test_empty_pools_give_empty_costs_for_every_metric():
    boxes = np.array([[0.0, 0.0, 5.0, 5.0], [9.0, 9.0, 5.0, 5.0]])
    for metric in ("iou", "centre", "maha"):
        assert match_cost(metric, np.zeros((0, 4)), boxes).shape == (0, 2)
        assert match_cost(metric, boxes, np.zeros((0, 4))).shape == (2, 0)


def test_bad_metric_and_missing_covariance_messages():
    t = np.array([[0.0, 0.0, 5.0, 5.0]])
    with pytest.raises(ValueError, match=r"^match_metric 'maha' needs the tracks' state covariances$"):
        match_cost("maha", t, t)
    with pytest.raises(ValueError, match=r"^unknown match_metric 'giou'; expected one of \('iou', 'centre', 'maha'\)$"):
        match_cost("giou", t, t)


def test_pool_cost_reads_covariances_only_for_the_mahalanobis_gate():
    from types import SimpleNamespace

    from akkf_plugin.association import pool_cost

    tracks = [SimpleNamespace(state=1)]  # no covariance attribute: not needed by iou / centre
    t = np.array([[0.0, 0.0, 10.0, 10.0]])
    d = np.array([[4.0, 0.0, 10.0, 10.0]])
    assert pool_cost(tracks, t, d, "iou", 0.0, 0.0, 1.0, 1)[0, 0] == pytest.approx(1 - 60 / 140)
    assert pool_cost(tracks, t, d, "centre", 0.0, 0.0, 1.0, 1)[0, 0] == pytest.approx(0.4)


def test_lost_buffer_bound_hand_computed_for_non_square_and_sub_pixel_boxes():
    """The bound ``(reach * d / sqrt(w h) - 1) / 2`` per lost track: d the centre distance to the nearest other
    track (widths ignored), the side of a box under 1 px^2 taken as it is (not floored at 1)."""
    from akkf_plugin.association import lost_buffers

    xywh = np.array([[0.0, 0.0, 4.0, 16.0], [40.0, 0.0, 30.0, 2.0], [0.0, 3.0, 0.5, 0.5]])
    lost = np.array([True, False, True])
    out = lost_buffers(xywh, lost, iou_buffer=0.1, iou_buffer_lost=100.0, reach=1.0)
    # track 0: nearest is track 2 at d = 3, side sqrt(4 * 16) = 8 -> (3 / 8 - 1) / 2 < 0.1, so the tracked buffer
    # track 2: nearest is track 0 at d = 3, side 0.5 -> (3 / 0.5 - 1) / 2 = 2.5
    np.testing.assert_allclose(out, [0.1, 0.1, 2.5])
    far = lost_buffers(xywh * [1, 1, 1, 1] + [[0, 0, 0, 0], [0, 0, 0, 0], [0, 997, 0, 0]], lost, 0.1, 100.0, 1.0)
    # track 0 now nearest to track 1 at d = 40: (40 / 8 - 1) / 2 = 2.0; track 2 at d = 1000 from track 0
    np.testing.assert_allclose(far, [2.0, 0.1, 100.0])
