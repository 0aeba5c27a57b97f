"""Swarm scale (issue 11): grid-gated sparse costs, per-component assignment and the stacked filter update give the
same tracks as the dense path, on the Ultralytics and the BoxMOT side."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import boxmot_tracker, with_embeddings

from akkf_plugin.association import (
    MATCH_METRICS,
    candidate_pairs,
    match_cost,
    sparse_assignment,
    sparse_match_cost,
    to_dense,
)
from akkf_plugin.kalman import AKKFKalmanFilter
from akkf_plugin.runner import run_tracker, to_boxes

DENSE = 10**12  # gating_min_pairs that no frame reaches: the dense path


def swarm(n: int, frames: int, seed: int = 0) -> tuple[list[np.ndarray], tuple[int, int]]:
    """Seeded detections of ``n`` 6-16 px targets at a fixed density (90 per 640 x 512), 10 % misses, jitter,
    scores across both association stages, crossing paths; and the (h, w) frame that holds them."""
    rng = np.random.default_rng(seed)
    area = n * 640 * 512 / 90
    width = np.sqrt(area * 16 / 9)
    height = area / width
    pos = rng.uniform([10, 10], [width - 10, height - 10], (n, 2))
    vel, size = rng.normal(0, 1.5, (n, 2)), rng.uniform(6, 16, (n, 2))
    out = []
    for _ in range(frames):
        pos = pos + vel
        seen = rng.random(n) > 0.1
        c = pos[seen] + rng.normal(0, 0.5, (seen.sum(), 2))
        wh = size[seen] * rng.normal(1, 0.03, (seen.sum(), 2))
        out.append(np.c_[c - wh / 2, c + wh / 2, rng.uniform(0.15, 0.95, seen.sum()), np.zeros(seen.sum())])
    return out, (int(height) + 1, int(width) + 1)


def random_pairs(rng, n: int, m: int, extent: float = 200.0):
    t = np.c_[rng.uniform(0, extent, (n, 2)), rng.uniform(6, 16, (n, 2))]
    d = np.c_[rng.uniform(0, extent, (m, 2)), rng.uniform(6, 16, (m, 2))]
    cov = np.zeros((n, 8, 8))
    a = rng.normal(0, 2, (n, 2, 2))
    cov[:, :2, :2] = a @ a.transpose(0, 2, 1) + np.eye(2)  # positive definite, correlated x-y
    return t, d, rng.choice([0.0, 0.3, 1.0, 2.0], n), cov


@pytest.mark.parametrize("metric", MATCH_METRICS)
def test_sparse_cost_is_the_dense_matrix_bit_for_bit(metric):
    rng = np.random.default_rng(1)
    for n, m in [(1, 1), (7, 3), (60, 50), (200, 180)]:
        t, d, buffer, cov = random_pairs(rng, n, m, extent=100.0 + 3 * n)
        dense = match_cost(metric, t, d, buffer, 1.7 if metric != "maha" else 5.99, cov)
        rows, cols, cost = sparse_match_cost(metric, t, d, buffer, 1.7 if metric != "maha" else 5.99, cov)
        assert (cost < 1).all() and len(rows) == (dense < 1).sum()  # exactly the entries below 1
        np.testing.assert_array_equal(to_dense(n, m, rows, cols, cost), dense)
        assert np.all(np.diff(rows) >= 0)  # row order, as a dense matrix is read


def test_candidate_pairs_are_the_grid_neighbours_within_reach():
    tracks = np.array([[5.0, 5.0, 4, 4], [50.0, 50.0, 4, 4]])
    dets = np.array([[9.0, 5.0, 4, 4], [5.0, 14.9, 4, 4], [30.0, 30.0, 4, 4], [51.0, 49.0, 4, 4], [5.0, 15.1, 4, 4]])
    rows, cols = candidate_pairs(tracks, np.full((2, 2), 10.0), dets)
    pairs = set(zip(rows.tolist(), cols.tolist(), strict=True))
    assert pairs == {(0, 0), (0, 1), (1, 3)}  # within reach on both axes; 10.1 px off in y is not, nor far cells


@pytest.mark.parametrize(("n", "m", "extent", "reach"), [(50, 40, 1e6, 5.0), (300, 200, 4e4, 20.0),
                                                         (900, 800, 2500.0, 48.0)])
def test_candidate_pairs_are_exactly_the_pairs_within_reach(n, m, extent, reach):
    """Against brute force; the first two cases spread few detections so widely that the grid's cells grow."""
    rng = np.random.default_rng(n)
    t = np.c_[rng.uniform(0, extent, (n, 2)), np.ones((n, 2))]
    d = np.c_[t[rng.integers(0, n, m), :2] + rng.normal(0, reach / 2, (m, 2)), np.ones((m, 2))]
    r = rng.uniform(reach / 2, reach, (n, 2))
    rows, cols = candidate_pairs(t, r, d)
    want = np.nonzero((np.abs(t[:, None, :2] - d[None, :, :2]) <= r[:, None]).all(axis=2))
    assert len(rows) == len(want[0]) > n // 4
    assert set(zip(rows.tolist(), cols.tolist(), strict=True)) == set(zip(*(w.tolist() for w in want), strict=True))


def test_candidate_pairs_with_tiny_reach_over_a_wide_line():
    """A reach of 1e-3 px over 1e7 px on one axis: the cell table stays small and each track finds its own."""
    x = np.linspace(0, 1e7, 300)
    t = np.c_[x, np.zeros(300), np.ones((300, 2))]
    rows, cols = candidate_pairs(t, np.full((300, 2), 1e-3), t.copy())
    np.testing.assert_array_equal(np.sort(rows), np.arange(300))
    np.testing.assert_array_equal(cols[np.argsort(rows)], np.arange(300))


def test_sparse_assignment_equals_ultralytics_dense_assignment():
    from ultralytics.trackers.utils.matching import linear_assignment

    rng = np.random.default_rng(2)
    for _ in range(80):  # crowded: many components with several tracks and detections
        n, m = rng.integers(1, 40, 2)
        t, d, buffer, _ = random_pairs(rng, n, m, extent=120.0)
        dense = match_cost("iou", t, d, buffer)
        matches, u_rows, u_cols = linear_assignment(dense, 0.8)
        matches = np.asarray(matches).reshape(-1, 2)
        got = sparse_assignment(n, m, *sparse_match_cost("iou", t, d, buffer), 0.8)
        np.testing.assert_array_equal(got[0], matches[np.argsort(matches[:, 0])])
        np.testing.assert_array_equal(got[1], u_rows)
        np.testing.assert_array_equal(got[2], u_cols)


def test_stacked_update_equals_one_track_at_a_time():
    kf = AKKFKalmanFilter(dmne=True, kappa=4.0)
    rng = np.random.default_rng(3)
    means, covs, boxes = [], [], []
    for _ in range(6):
        m, c = kf.initiate(np.r_[rng.uniform(0, 100, 2), rng.uniform(5, 20, 2)])
        m, c = kf.predict(m, c)
        means.append(m), covs.append(c), boxes.append(m[:4] + rng.normal(0, 1, 4))
    mean, cov = kf.multi_update(np.array(means), np.array(covs), np.array(boxes))
    for k in range(6):
        m, c = kf.update(means[k], covs[k], boxes[k])
        np.testing.assert_allclose(mean[k], m, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cov[k], c, rtol=0, atol=1e-12)


def by_id(rows: np.ndarray) -> np.ndarray:
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, 8)
    return rows[np.argsort(rows[:, 4], kind="stable")]


SIZES = [(5, 40), (50, 40), (300, 25), (1000, 8)]
SETTINGS = [{}, {"lost_cascade": True, "lost_buffer_reach": 1.0}, {"match_metric": "maha", "gate_thresh": 5.99},
            {"match_metric": "centre", "gate_thresh": 2.0, "iou_buffer_lost": 1.5}]


@pytest.mark.parametrize("settings", SETTINGS, ids=lambda s: ",".join(f"{k}={v}" for k, v in s.items()) or "akkf")
@pytest.mark.parametrize(("n", "frames"), SIZES, ids=[f"{n}targets" for n, _ in SIZES])
def test_gated_tracks_equal_dense_tracks_ultralytics(make_tracker, n, frames, settings):
    if n >= 300 and settings:
        pytest.skip("300 and 1000 targets: the shipped config only (time)")
    dets, shape = swarm(n, frames, seed=n)
    gated = make_tracker("akkf.yaml", gating_min_pairs=0, **settings)
    dense = make_tracker("akkf.yaml", gating_min_pairs=DENSE, **settings)
    rows = 0
    for k, (a, b) in enumerate(zip(run_tracker(gated, dets, shape), run_tracker(dense, dets, shape), strict=True)):
        a, b = by_id(a), by_id(b)
        assert a.shape == b.shape, f"frame {k + 1}"
        np.testing.assert_array_equal(a[:, 4:], b[:, 4:], err_msg=f"frame {k + 1}")
        np.testing.assert_allclose(a[:, :4], b[:, :4], rtol=0, atol=1e-6, err_msg=f"frame {k + 1}")
        rows += len(a)
    assert rows > n * frames // 2  # most targets were tracked and compared


@pytest.mark.parametrize("settings", SETTINGS[:2], ids=["akkf", "cascade"])
@pytest.mark.parametrize(("n", "frames"), [(5, 40), (50, 40), (300, 12), (1000, 6)],
                         ids=["5targets", "50targets", "300targets", "1000targets"])
def test_gated_tracks_equal_dense_tracks_boxmot(n, frames, settings):
    if n >= 300 and settings:
        pytest.skip("300 and 1000 targets: the shipped config only (time)")
    dets, _ = swarm(n, frames, seed=n)
    gated, dense = boxmot_tracker(gating_min_pairs=0, **settings), boxmot_tracker(gating_min_pairs=DENSE, **settings)
    rows = 0
    for k, frame in enumerate(dets):
        a, b = by_id(gated.update(frame)), by_id(dense.update(frame))
        assert a.shape == b.shape, f"frame {k + 1}"
        np.testing.assert_array_equal(a[:, 4:], b[:, 4:], err_msg=f"frame {k + 1}")
        np.testing.assert_allclose(a[:, :4], b[:, :4], rtol=0, atol=1e-6, err_msg=f"frame {k + 1}")
        rows += len(a)
    assert rows > n * frames // 2


def test_the_gated_comparison_would_see_a_wrong_gate(make_tracker, monkeypatch):
    """Guard for the parity tests: a grid that scores too few pairs changes the tracks."""
    import akkf_plugin.association as association

    dets, shape = swarm(50, 30, seed=50)
    dense = list(run_tracker(make_tracker("akkf.yaml", gating_min_pairs=DENSE), dets, shape))
    real = association.match_reach
    monkeypatch.setattr(association, "match_reach", lambda *a, **k: real(*a, **k) / 100)
    gated = list(run_tracker(make_tracker("akkf.yaml", gating_min_pairs=0), dets, shape))
    assert any(a.shape != b.shape or not np.allclose(by_id(a), by_id(b)) for a, b in zip(gated, dense, strict=True))


@pytest.mark.parametrize(("settings", "sparse", "fused"), [
    ({}, True, True), ({"fuse_first_associate": False}, True, False),
    ({"use_embeddings": True}, False, None), ({"iou_buffer": 0.0, "iou_buffer_lost": 0.0}, False, None),
], ids=["akkf", "no-score-fusion", "embeddings", "plain-iou"])
def test_boxmot_first_stage_is_sparse_only_where_it_equals_the_dense_one(monkeypatch, settings, sparse, fused):
    """With the gate always on (``gating_min_pairs=0``) BoxMOT AKKF's first stage scores sparse entries, fused with
    the detection scores as BoxMOT fuses them; appearance embeddings and plain IoU keep BoxMOT's dense stage."""
    import akkf_plugin.integrations.boxmot_tracker as module

    calls, stock = [], module.first_stage_assignment

    def spy(*args, gated, scores=None, **kwargs):
        calls.append((gated, scores))
        return stock(*args, gated=gated, scores=scores, **kwargs)

    monkeypatch.setattr(module, "first_stage_assignment", spy)
    tracker = boxmot_tracker(gating_min_pairs=0, **settings)
    dets, _ = swarm(8, 3, seed=1)
    for k, frame in enumerate(dets):  # BoxMOT takes embeddings with its Detections
        tracker.update(with_embeddings(frame, k) if settings.get("use_embeddings") else frame)
    assert bool(calls) == sparse
    for gated, scores in calls[1:]:  # from the second frame on there are tracks to match
        assert gated is True and (scores is not None) == fused
        if fused:
            high = [np.float32(d[4]) for d in dets[-1] if d[4] > tracker.track_high_thresh]
            np.testing.assert_array_equal(scores(), high)


# ----------------------------------------------------------------------------------------------------------------------
# The swarm-scale bookkeeping of Ultralytics AKKF (AKKFTrack, bulk init_track, the stacked matched-track update and
# the overlap-only duplicate test of AKKF.update) against Ultralytics' own.
# ----------------------------------------------------------------------------------------------------------------------
def doubled(n: int, frames: int, seed: int = 0) -> tuple[list[np.ndarray], tuple[int, int]]:
    """Slow targets, 30 % misses, and 30 % of the detections doubled: tracked and lost tracks on one object, which
    Ultralytics' end-of-frame duplicate test resolves."""
    rng = np.random.default_rng(seed)
    side = 640 * np.sqrt(n / 50)
    pos, vel, size = rng.uniform(20, side - 20, (n, 2)), rng.normal(0, 0.3, (n, 2)), rng.uniform(8, 20, (n, 2))
    out = []
    for _ in range(frames):
        pos = pos + vel
        seen = rng.random(n) > 0.3
        c, wh = pos[seen] + rng.normal(0, 0.3, (seen.sum(), 2)), size[seen]
        twice = rng.random(len(c)) < 0.3
        c2, wh2 = c[twice] + rng.normal(0, 0.5, (twice.sum(), 2)), wh[twice]
        out.append(np.vstack([np.c_[c - wh / 2, c + wh / 2, rng.uniform(0.3, 0.95, len(c)), np.zeros(len(c))],
                              np.c_[c2 - wh2 / 2, c2 + wh2 / 2, rng.uniform(0.3, 0.95, len(c2)), np.zeros(len(c2))]]))
    return out, (int(side) + 1, int(side) + 1)


def pool_state(tracker) -> list[tuple]:
    return [(t.track_id, t.state, t.is_activated, t.frame_id, t.start_frame, t.tracklet_len, float(t.score),
             float(t.cls), int(t.idx), *t.mean.tolist(), *t.covariance.ravel().tolist())
            for t in tracker.tracked_stracks + tracker.lost_stracks]


@pytest.mark.parametrize(("n", "frames", "settings"), [
    (5, 60, {}), (60, 40, {"match_thresh": 0.3}), (60, 40, {"match_metric": "iou", "iou_buffer": 0.0,
                                                            "iou_buffer_lost": 0.0}),
    (300, 25, {"gating_min_pairs": 0}), (300, 25, {"gating_min_pairs": 0, "match_thresh": 0.3}),
], ids=["5targets", "60targets-thresh0.3", "60targets-plain-iou", "300targets-gated", "300targets-thresh0.3"])
def test_akkf_bookkeeping_equals_ultralytics_own(make_tracker, monkeypatch, n, frames, settings):
    """AKKF.update and its fast steps give Ultralytics' tracks and pools bit for bit.

    The twin runs ``BYTETracker.update`` (``merge_track_pools``' dense duplicate test), ``BOTSORT.init_track``
    (``BOTrack`` detections) and so the per-track ``BOTrack.update`` / ``re_activate``; the scenes make it drop
    duplicates, on pools above and below the size where AKKF scores only overlapping pairs.
    """
    from types import MethodType

    import ultralytics.trackers.utils.stracks as stracks
    from ultralytics.trackers.bot_sort import BOTSORT
    from ultralytics.trackers.byte_tracker import BYTETracker

    from akkf_plugin.integrations.ultralytics_trackers import AKKFTrack

    dropped, stock_dedup = [0], stracks.remove_duplicate_stracks

    def counting(a, b, dup_thresh=0.15):
        ra, rb = stock_dedup(a, b, dup_thresh)
        dropped[0] += len(a) + len(b) - len(ra) - len(rb)
        return ra, rb

    monkeypatch.setattr(stracks, "remove_duplicate_stracks", counting)
    dets, shape = doubled(n, frames, seed=n)
    fast, stock = make_tracker("akkf.yaml", **settings), make_tracker("akkf.yaml", **settings)
    stock.update, stock.init_track = MethodType(BYTETracker.update, stock), MethodType(BOTSORT.init_track, stock)
    for k, (a, b) in enumerate(zip(run_tracker(fast, dets, shape), run_tracker(stock, dets, shape), strict=True)):
        assert a.shape == b.shape and np.array_equal(a, b), f"frame {k + 1}"
        assert pool_state(fast) == pool_state(stock), f"frame {k + 1}"
    assert dropped[0] >= n // 3  # the duplicate test had work to do
    assert all(type(t) is AKKFTrack for t in fast.tracked_stracks + fast.lost_stracks)
    assert not any(type(t) is AKKFTrack for t in stock.tracked_stracks + stock.lost_stracks)


def panning(shape: tuple[int, int], frames: int, seed: int, pan: bool = True) -> list[np.ndarray]:
    """Frames of a coarse random texture, the camera panning by (-2, -1) px a frame (or still)."""
    rng = np.random.default_rng(seed)
    texture = (rng.random(((shape[0] + frames) // 2 + 40, (shape[1] + 2 * frames) // 2 + 40)) * 255).astype(np.uint8)
    texture = np.ascontiguousarray(np.repeat(np.repeat(texture, 2, 0), 2, 1))
    return [np.dstack([texture[k * pan:k * pan + shape[0], 2 * k * pan:2 * k * pan + shape[1]]] * 3)
            for k in range(frames)]


class PixelReID:
    """An external ReID model (``model`` a file, not ``auto``): a feature per box from the frame's pixels."""

    def __call__(self, img, bboxes):
        gray = img[..., 0].astype(np.float64)
        out = []
        for xc, yc, w, h, *_ in np.asarray(bboxes, dtype=np.float64):
            x0, y0 = int(max(0, xc - w / 2)), int(max(0, yc - h / 2))
            patch = gray[y0:y0 + max(1, int(h)), x0:x0 + max(1, int(w))]
            out.append(np.array([patch.mean() + 1, patch.std() + 1, xc % 17 + 1, yc % 13 + 1]))
        return out


def full_state(tracker) -> tuple:
    """The pools, the tracks' appearance features and the removed tracks (all of them and this frame's)."""
    feats = [None if getattr(t, "smooth_feat", None) is None else t.smooth_feat.tolist()
             for t in tracker.tracked_stracks + tracker.lost_stracks]
    return (pool_state(tracker), feats, [t.track_id for t in tracker.removed_stracks],
            [t.track_id for t in tracker.removed_stracks_frame])


@pytest.mark.parametrize("case", ["reid-low-scores", "auto-reid-low-scores", "gmc-pan", "removed-buffer"])
def test_akkf_update_equals_ultralytics_update_with_reid_gmc_and_many_removals(make_tracker, case):
    """AKKF.update against ``BYTETracker.update`` where its inputs matter: an external ReID model reading the frame
    and the detector's own features (``model: auto``), for high- and low-score detections alike; camera-motion
    compensation of a panning camera (tracked, lost and unconfirmed tracks); more than 1,000 removed tracks
    (Ultralytics keeps the last 1,000) and two classes."""
    from types import MethodType

    from ultralytics.trackers.bot_sort import BOTSORT
    from ultralytics.trackers.byte_tracker import BYTETracker

    from akkf_plugin.integrations.ultralytics_trackers import AKKFTrack

    n, frames = (300, 20) if case == "removed-buffer" else (40, 16)
    dets, shape = doubled(n, frames, seed=5)
    rng = np.random.default_rng(5)
    for d in dets:  # a fifth of the detections below track_high_thresh: the low-score stage gets work
        d[rng.random(len(d)) < 0.2, 4] = 0.15
        d[:, 5] = rng.integers(0, 2, len(d)) if case == "removed-buffer" else 0
    settings = {"gating_min_pairs": 0, "track_buffer": 1, "coast_frames": 1} if case == "removed-buffer" else {}
    if case == "gmc-pan":
        settings["gmc_method"] = "sparseOptFlow"
    reid = "reid" in case
    images = panning(shape, frames, seed=5, pan=case == "gmc-pan")
    feats = [rng.random((len(d), 8)) + np.round(d[:, :1] / 40) for d in dets] if case.startswith("auto") else None
    fast, stock = (make_tracker("akkf.yaml", with_reid=reid, **settings) for _ in range(2))
    if case == "reid-low-scores":
        for t in (fast, stock):
            t.args.model, t.encoder = "pixel_reid.pt", PixelReID()
    stock.update, stock.init_track = MethodType(BYTETracker.update, stock), MethodType(BOTSORT.init_track, stock)
    stock._pre_first_associate = MethodType(BYTETracker._pre_first_associate, stock)
    for k, (d, img) in enumerate(zip(dets, images, strict=True)):
        f = None if feats is None else feats[k]
        a, b = (t.update(to_boxes(d, shape), img, feats=f) for t in (fast, stock))
        assert a.shape == b.shape and np.array_equal(a, b), f"frame {k + 1}"
        assert full_state(fast) == full_state(stock), f"frame {k + 1}"
    if reid:
        assert all(t.smooth_feat is not None for t in fast.tracked_stracks)
    else:  # without ReID the tracks are AKKF's own bulk-built ones
        assert all(type(t) is AKKFTrack for t in fast.tracked_stracks + fast.lost_stracks)
    if case == "removed-buffer":
        assert len(fast.removed_stracks) == 1000 and fast.removed_stracks_frame  # the buffer was trimmed
        assert {t.cls for t in fast.tracked_stracks} == {0.0, 1.0}


def test_predicted_batch_is_the_pool_just_predicted_and_is_dropped_when_states_change(make_tracker):
    """The pool's states are read from the prediction's arrays (not stacked again) only while they are the states:
    the same pool object, non-empty, neither warped by camera motion nor updated."""
    from akkf_plugin.integrations.ultralytics_trackers import AKKFTrack, PipelineHooks

    dets, shape = swarm(30, 3, seed=2)
    tracker = make_tracker("akkf.yaml")
    list(run_tracker(tracker, dets, shape))
    pool = list(tracker.tracked_stracks)
    assert tracker._predicted_batch(pool) is None  # updated since the last prediction
    tracker.multi_predict(pool)
    mean, cov = tracker._predicted_batch(pool)
    assert mean is tracker._predicted[1] and cov is tracker._predicted[2]
    assert np.array_equal(mean, [t.mean for t in pool]) and np.array_equal(cov, [t.covariance for t in pool])
    assert tracker._predicted_batch(list(pool)) is None  # another list of the same tracks
    tracker.multi_predict([])
    assert tracker._predicted_batch([]) is None
    for k in (0, -1):  # a replaced state at either end of the pool
        tracker.multi_predict(pool)
        for attr in ("mean", "covariance"):
            tracker.multi_predict(pool)
            keep = getattr(pool[k], attr)
            setattr(pool[k], attr, keep.copy())
            assert tracker._predicted_batch(pool) is None, (k, attr)
            setattr(pool[k], attr, keep)
    tracker.multi_predict(pool)
    with pytest.MonkeyPatch.context() as mp:  # the pool's boxes come from the batch, not from its tracks
        mp.setattr(PipelineHooks, "_track_boxes", lambda self, tracks: pytest.fail("stacked the states again"))
        np.testing.assert_array_equal(tracker._track_boxes(pool), tracker._predicted[1][:, :4])
    tracker._pre_first_associate(pool, [], np.zeros((*shape, 3), np.uint8), None)  # GMC off: the batch stands
    assert tracker._predicted_batch(pool) is not None
    tracker.gmc.method = "sparseOptFlow"
    tracker._pre_first_associate(pool, [], None, None)  # no frame, no warp: the batch stands
    assert tracker._predicted_batch(pool) is not None
    tracker._pre_first_associate(pool, [], np.zeros((*shape, 3), np.uint8), None)  # warped: dropped
    assert tracker._predicted_batch(pool) is None
    plain = [AKKFTrack(np.array([10.0, 10.0, 4.0, 4.0, 0.0]), 0.9, 0.0)]
    assert tracker._plain_detections(plain)
    plain[0].angle = 0.3
    assert not tracker._plain_detections(plain)
    assert not make_tracker("akkf.yaml", with_reid=True)._plain_detections([AKKFTrack(np.array([10.0, 10.0, 4.0, 4.0,
                                                                                               0.0]), 0.9, 0.0)])


def test_akkf_track_boxes_equal_botrack_boxes():
    from ultralytics.trackers.bot_sort import BOTrack

    from akkf_plugin.integrations.ultralytics_trackers import AKKFTrack

    rng = np.random.default_rng(4)
    for _ in range(200):
        row = np.r_[rng.uniform(-50, 700, 2), rng.uniform(0.3, 90, 2), 3.0]
        mine, theirs = AKKFTrack(row, np.float32(0.7), np.float32(2)), BOTrack(row, np.float32(0.7), np.float32(2))
        for state in (None, np.r_[rng.uniform(-50, 700, 2), rng.uniform(0.3, 90, 2), rng.normal(0, 2, 4)]):
            mine.mean = theirs.mean = state
            for prop in ("tlwh", "xyxy", "xywh"):
                a, b = getattr(mine, prop), getattr(theirs, prop)
                assert a.dtype == b.dtype and np.array_equal(a, b), prop
            assert mine.result[:4] == theirs.result[:4]


def test_bulk_init_track_equals_botsort_init_track(make_tracker):
    from ultralytics.trackers.bot_sort import BOTSORT

    from akkf_plugin.runner import to_boxes

    dets, shape = swarm(40, 1, seed=3)
    tracker = make_tracker("akkf.yaml")
    results = to_boxes(dets[0], shape)
    mine, theirs = tracker.init_track(results), BOTSORT.init_track(tracker, results)
    assert len(mine) == len(theirs) == len(dets[0])
    for a, b in zip(mine, theirs, strict=True):
        va, vb = vars(a), vars(b)
        assert va.keys() == vb.keys()
        for key in va:
            x, y = va[key], vb[key]
            if isinstance(x, np.ndarray):
                assert x.dtype == y.dtype and np.array_equal(x, y), key
            else:
                assert type(x) is type(y) and (x == y or (x is None and y is None)), key
    assert len({id(t._tlwh) for t in mine}) == len(mine) and mine[0].score != mine[1].score  # rows of their own


def test_predicted_batch_is_not_reused_after_camera_motion_compensation(make_tracker):
    """The first association reads the pool's states from the prediction's arrays; GMC replaces them, so with a
    panning camera the tracks must equal those of a twin that always re-reads the states from the tracks."""
    dets, shape = swarm(60, 20, seed=8)
    images = panning(shape, len(dets), seed=8)  # a coarse texture GMC can follow, moving by (-2, -1) px a frame
    settings = {"gmc_method": "sparseOptFlow", "gating_min_pairs": 0}
    fast, twin, still = (make_tracker("akkf.yaml", **settings), make_tracker("akkf.yaml", **settings),
                         make_tracker("akkf.yaml", gating_min_pairs=0))
    twin._predicted_batch = lambda tracks: None
    a, b, c = (list(run_tracker(t, dets, shape, images)) for t in (fast, twin, still))
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert x.shape == y.shape and np.array_equal(x, y), f"frame {k + 1}"
    assert any(x.shape != z.shape or not np.array_equal(x, z) for x, z in zip(a, c, strict=True))  # GMC acted


def boxmot_pool_state(tracker) -> list[tuple]:
    return [(t.id, t.state, t.is_activated, t.frame_id, t.start_frame, t.tracklet_len, float(t.conf), float(t.cls),
             int(t.det_ind), *t.mean.tolist(), *t.covariance.ravel().tolist())
            for t in tracker.active_tracks + tracker.lost_stracks]


@pytest.mark.parametrize(("n", "frames", "settings"), [
    (5, 40, {}), (120, 30, {"coast_frames": 0, "track_buffer": 4}), (300, 20, {"tfps": False, "coast_frames": 2}),
], ids=["5targets", "120targets", "300targets-tfps-off"])
def test_boxmot_bookkeeping_equals_boxmot_own(monkeypatch, n, frames, settings):
    """BoxMOT AKKF's end-of-frame step (overlap-only duplicate test, all-at-once output rows) gives the tracks, pools
    and rows of BoxMOT's own ``BotSort._prepare_output`` and ``format_outputs``, bit for bit, on scenes with doubled
    detections, on pools above and below the size where only overlapping pairs are scored."""
    from types import MethodType

    import boxmot.trackers.box.botsort.tracker as botsort_module
    from boxmot.trackers.box.botsort.tracker import BotSort
    from boxmot.trackers.common.tracking.formatting import TrackFormattingMixin

    dropped, stock_dedup = [0], botsort_module.remove_duplicate_stracks

    def counting(a, b, **kwargs):
        ra, rb = stock_dedup(a, b, **kwargs)
        dropped[0] += len(a) + len(b) - len(ra) - len(rb)
        return ra, rb

    monkeypatch.setattr(botsort_module, "remove_duplicate_stracks", counting)
    fast, stock = boxmot_tracker(**settings), boxmot_tracker(**settings)
    stock._prepare_output = MethodType(
        lambda self, *pools: self._with_births_and_coasted(BotSort._prepare_output(self, *pools)), stock)
    stock.format_outputs = MethodType(TrackFormattingMixin.format_outputs, stock)
    dets, _ = doubled(n, frames, seed=n)
    for k, frame in enumerate(dets):
        a, b = fast.update(frame), stock.update(frame)
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), f"frame {k + 1}"
        assert boxmot_pool_state(fast) == boxmot_pool_state(stock), f"frame {k + 1}"
    assert dropped[0] >= n // 3  # the duplicate test had work to do


def test_boxmot_output_rows_equal_boxmot_formatting():
    """The all-at-once rows equal BoxMOT's per-track ``format_outputs``, also for ids, classes and scores that its
    ``int`` / ``float`` conversions round, and they fall back to it for other track types."""
    from boxmot.trackers.common.tracking.formatting import TrackFormattingMixin

    tracker = boxmot_tracker()
    dets, _ = swarm(60, 6, seed=3)
    for frame in dets:
        tracker.update(frame)
    tracks = list(tracker.active_tracks)
    assert len(tracks) > 30
    tracks[0].cls, tracks[1].conf, tracks[2].det_ind = 2.7, np.float32(0.123456789), np.int64(7)
    tracks[3].mean = tracks[3].mean + np.array([0.1, 0.2, 0.3, 0.4, 0, 0, 0, 0]) / 3
    tracks[5].cls, tracks[6].det_ind, tracks[7].id = np.float32(-0.5), -1.7, 2**24 + 1  # int(): 0, -1; a rounded id
    want = TrackFormattingMixin.format_outputs(tracker, tracks, dtype=np.float32)
    got = tracker.format_outputs(tracks, dtype=np.float32)
    assert got.dtype == want.dtype and got.tobytes() == want.tobytes()  # bytes: 0.0 is not -0.0
    assert got[0, 6] == 2 and got[6, 7] == -1  # int() of the class and index, as BoxMOT

    class Other(type(tracks[0])):
        @property
        def xyxy(self):
            return np.array([1.0, 2.0, 3.0, 4.0])

    tracks[4].__class__ = Other  # not a plain STrack: BoxMOT's own formatting
    assert tracker.format_outputs(tracks)[4, :4].tolist() == [1.0, 2.0, 3.0, 4.0]


def test_reid_keeps_the_dense_first_stage_at_any_pool_size(make_tracker):
    """With ReID the first stage is the stock dense one (its appearance term is dense), however small
    ``gating_min_pairs`` is: the same tracks as with gating out of reach, where appearance decides matches."""
    n, frames = 40, 16
    dets, shape = doubled(n, frames, seed=5)
    rng = np.random.default_rng(5)
    feats = [rng.random((len(d), 8)) + np.round(d[:, :1] / 40) for d in dets]
    runs = {}
    for name, kw in (("reid", {}), ("reid, min 1", {"gating_min_pairs": 1}), ("no reid", {"with_reid": False})):
        tracker = make_tracker("akkf.yaml", **{"with_reid": True, **kw})
        runs[name] = [tracker.update(to_boxes(d, shape), None, feats=f) for d, f in zip(dets, feats, strict=True)]
    assert all(np.array_equal(a, b) for a, b in zip(runs["reid"], runs["reid, min 1"], strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(runs["reid"], runs["no reid"], strict=True))


@pytest.mark.parametrize("fuse_score", [False, True])
def test_sparse_first_stage_fuses_the_score_only_when_asked(make_tracker, fuse_score):
    """The grid-gated first stage (``gating_min_pairs: 1``) gives the dense stage's tracks with and without
    ``fuse_score``, on detections whose scores vary enough to change matches when fused."""
    dets, shape = doubled(40, 16, seed=6)
    rng = np.random.default_rng(6)
    for d in dets:
        d[:, 4] = rng.uniform(0.55, 1.0, len(d))
    outs = []
    for fuse, min_pairs in ((fuse_score, 1), (fuse_score, 10**9), (not fuse_score, 10**9)):
        tracker = make_tracker("akkf.yaml", fuse_score=fuse, gating_min_pairs=min_pairs)
        outs.append([tracker.update(to_boxes(d, shape)) for d in dets])
    assert all(np.array_equal(a, b) for a, b in zip(outs[0], outs[1], strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(outs[1], outs[2], strict=True))  # fusing changes matches


def _boxmot_pool(tracker) -> list:
    from boxmot.trackers.common.tracking.lifecycle import joint_stracks

    return joint_stracks([t for t in tracker.active_tracks if t.is_activated], tracker.lost_stracks)


def test_boxmot_predicted_batch_is_the_pool_just_predicted_and_is_dropped_when_states_change(monkeypatch):
    """BoxMOT AKKF predicts the pool as one batch and reads its boxes and matched states from it (issue 29) only while
    they are the tracks' states: the same pool object, neither updated, replaced nor reset; a pool with a track of
    another filter takes BoxMOT's own ``STrack.multi_predict``."""
    from boxmot.trackers.box.botsort.track import STrack

    dets, _ = swarm(40, 6, seed=4)
    tracker = boxmot_tracker()
    assert tracker._predicted_batch([]) is None  # nothing predicted yet
    for frame in dets:
        tracker.update(frame)
    pool = _boxmot_pool(tracker)
    assert len(pool) > 20 and any(t.state != 1 for t in pool)  # lost tracks too
    before = [(t.mean.copy(), t.covariance.copy(), t.state) for t in pool]
    tracker._multi_predict(pool)
    mean, cov = tracker._predicted_batch(pool)
    assert np.array_equal(mean, [t.mean for t in pool]) and np.array_equal(cov, [t.covariance for t in pool])
    stock = [m.copy() for m, _, _ in before]
    for m, (_, _, state) in zip(stock, before, strict=True):
        if state != 1:
            m[6:8] = 0  # BoxMOT's multi_predict: no scale velocity for tracks not tracked
    want, want_cov = tracker.kalman_filter.multi_predict(np.array(stock), np.array([c for _, c, _ in before]))
    assert np.array_equal(mean, want) and np.array_equal(cov, want_cov)
    assert tracker._predicted_batch(list(pool)) is None  # another list of the same tracks
    monkeypatch.setattr(STrack, "_current_aabb_xywh", lambda self: pytest.fail("stacked the states again"))
    boxes, _ = tracker._boxes(pool, [])
    assert np.array_equal(boxes, mean[:, :4]) and boxes.base is not mean  # a copy of the batch's boxes
    monkeypatch.undo()
    keep = pool[-1].mean
    pool[-1].mean = keep.copy()  # a state replaced
    assert tracker._predicted_batch(pool) is None
    pool[-1].mean = keep
    assert tracker._predicted_batch(pool) is not None
    tracker.reset()
    assert tracker._predicted is None
    calls = []
    monkeypatch.setattr(STrack, "multi_predict", staticmethod(lambda tracks, dt=None: calls.append(len(tracks))))
    tracker._multi_predict([])
    assert calls == [0] and tracker._predicted is None
    other = boxmot_tracker()
    pool[0].kalman_filter = other.kalman_filter  # not this tracker's filter: BoxMOT's grouping by filter
    tracker._multi_predict(pool)
    assert calls == [0, len(pool)] and tracker._predicted is None


def test_boxmot_matched_states_and_rows_come_from_the_batches_but_not_after_camera_motion(monkeypatch):
    """The first stage's matched updates gather the states from the predicted batch and the detections' values from
    the frame's rows; with CMC the warp replaces the states, and the tracks equal those of a twin that always reads
    them from the tracks (and differ from no CMC, so the warp acted)."""
    from akkf_plugin.integrations.boxmot_tracker import AKKFBotSort

    seen = []
    bulk = AKKFBotSort._apply_plain_matches
    monkeypatch.setattr(AKKFBotSort, "_apply_plain_matches",
                        lambda self, tracks, values, z, a, r, states=None: seen.append(states is not None)
                        or bulk(self, tracks, values, z, a, r, states))
    frames, shape = swarm(30, 20, seed=9)
    images = panning(shape, len(frames), seed=9)
    options = {"use_cmc": True, "cmc_method": "sof"}
    fast, twin, still = boxmot_tracker(**options), boxmot_tracker(**options), boxmot_tracker()
    twin._predicted_batch = lambda tracks: None
    outs = {name: [t.update(f, img) for f, img in zip(frames, images, strict=True)]
            for name, t in (("fast", fast), ("twin", twin))}
    assert not any(seen)  # CMC on: never the batch
    for k, (a, b) in enumerate(zip(outs["fast"], outs["twin"], strict=True)):
        assert a.shape == b.shape and np.array_equal(a, b), f"frame {k + 1}"
    assert boxmot_pool_state(fast) == boxmot_pool_state(twin)
    plain = [still.update(f, img) for f, img in zip(frames, images, strict=True)]
    assert any(seen)  # CMC off: the batch
    assert any(a.shape != b.shape or not np.array_equal(a, b) for a, b in zip(plain, outs["fast"], strict=True))


def test_boxmot_detections_are_built_when_read_and_kept(monkeypatch):
    """A frame's first-stage detections are ``STrack`` objects only where a stage reads them as objects: after a
    frame where most of them matched, most are unbuilt; one built is the same object on every read, as BoxMOT's
    own, for an index, a negative index and a slice; the dense cost with score fusion reads the rows' scores."""
    from boxmot.trackers.box.botsort.tracker import BotSort

    from akkf_plugin.integrations.boxmot_tracker import AKKFBotSort, _Detections, _strack_template

    dets, _ = swarm(50, 8, seed=6)
    tracker = boxmot_tracker()
    frames = []
    create = AKKFBotSort._create_detections
    monkeypatch.setattr(AKKFBotSort, "_create_detections",
                        lambda self, *a: frames.append(create(self, *a)) or frames[-1])
    for frame in dets:
        tracker.update(frame)
    monkeypatch.undo()
    built = frames[-1]
    assert isinstance(built, _Detections) and len(built) > 30
    assert sum(d is not None for d in built._objects) < len(built) / 3  # the matched ones were read from the rows
    rows = np.c_[dets[0][:, :5], np.arange(len(dets[0])) % 2, np.arange(len(dets[0]))].astype(np.float32)
    lazy, theirs = _Detections(rows, _strack_template(tracker.id_allocator, tracker.max_obs, rows[0])), \
        BotSort._create_detections(tracker, rows, None)
    assert lazy._objects[1] is None and lazy[1] is lazy[1] and lazy[-1] is lazy[len(rows) - 1]
    assert lazy[2:4] == [lazy[2], lazy[3]] and len(lazy[::2]) == (len(rows) + 1) // 2
    for a, b in zip(lazy, theirs, strict=True):
        assert repr(sorted((k, v) for k, v in vars(a).items() if k != "id_allocator")) == \
            repr(sorted((k, v) for k, v in vars(b).items() if k != "id_allocator"))
    assert np.array_equal(AKKFBotSort._scores(lazy), np.array([d.conf for d in theirs]))
    (_, lazy_boxes), (_, their_boxes) = tracker._boxes([], lazy), tracker._boxes([], theirs)
    assert lazy_boxes.dtype == their_boxes.dtype == np.float64 and np.array_equal(lazy_boxes, their_boxes)
    pool, costs = _boxmot_pool(tracker), {}
    for fuse in (True, False):
        tracker.fuse_first_associate = fuse
        fresh = _Detections(rows, _strack_template(tracker.id_allocator, tracker.max_obs, rows[0]))
        costs[fuse] = tracker._first_association_cost(pool, fresh)
        assert sum(d is not None for d in fresh._objects) == 0  # boxes and scores came from the rows: no object built
        want = BotSort._first_association_cost(tracker, pool, list(fresh))
        assert costs[fuse].dtype == want.dtype and np.array_equal(costs[fuse], want), fuse
    assert not np.array_equal(costs[True], costs[False])  # the scores fused


def test_boxmot_birth_and_coasted_rows_are_boxmot_s_format_output_row():
    """The rows of births (TFPS off) and coasted tracks, built at once, are BoxMOT's ``format_output_row`` of each
    track's float32 ``xyxy``, id, score, class and index (or -1), dtype and bytes, also for a Python-float score and an
    id that float32 rounds; the degenerate coasted boxes are left out."""
    from akkf_plugin.integrations.boxmot_tracker import _output_rows

    dets, _ = swarm(30, 5, seed=7)
    tracker = boxmot_tracker(tfps=False, coast_frames=2)
    for frame in dets:
        tracker.update(frame)
    tracks = list(tracker.active_tracks[:6])
    tracks[0].conf, tracks[1].id, tracks[2].cls = 0.1, 2**24 + 1, np.float32(2.0)
    boxes = tracker._boxes_of(tracks)
    assert boxes.dtype == np.float32 and np.array_equal(boxes, [np.float32(t.xyxy) for t in tracks])
    for det_ind in (None, -1):
        want = np.asarray([tracker.format_output_row(np.float32(t.xyxy), t.id, t.conf, t.cls,
                                                     t.det_ind if det_ind is None else det_ind) for t in tracks])
        got = _output_rows(boxes, tracks, det_ind=det_ind)
        assert got.dtype == want.dtype == np.float32 and got.tobytes() == want.tobytes(), det_ind
    lost = tracker.active_tracks[6]
    lost.mark_lost()
    lost.mean = lost.mean.copy()
    lost.mean[2] = -1.0  # a shrinking prediction: width below 0, not a box
    tracker.lost_stracks.append(lost)
    tracker.active_tracks.remove(lost)
    shown, coasted, coasted_boxes = tracker._output_tracks()
    assert lost not in coasted and len(coasted) == len(coasted_boxes)
    assert np.array_equal(coasted_boxes, [np.float32(t.xyxy) for t in coasted])
    lost.mean[2] = 4.0
    assert lost in tracker._output_tracks()[1]


def test_boxmot_low_score_detections_are_boxmot_s_strack_of_each_row():
    """The low-score stage's detections are BoxMOT's ``STrack`` of each row, with the tracker's id allocator and
    history length: oriented boxes one by one, plain rows as the first stage's lazily built sequence; none for no
    rows."""
    from boxmot.trackers import TrackerSpec, create_tracker
    from boxmot.trackers.box.botsort.track import STrack

    from akkf_plugin.integrations.boxmot_tracker import _Detections

    plain = boxmot_tracker(max_obs=7)
    oriented = create_tracker(TrackerSpec("akkf", geometry="obb", options=(("max_obs", 9), ("use_cmc", False))))
    rows = np.array([[10.0, 10, 20, 24, 0.3, 1, 0], [40, 40, 52, 50, 0.25, 0, 1]])  # x1 y1 x2 y2 conf cls index
    obb_rows = np.array([[15.0, 17, 10, 14, 0.4, 0.3, 1, 0], [46, 45, 12, 10, -0.2, 0.25, 0, 1]])  # + angle
    for tracker, r in ((plain, rows), (oriented, obb_rows)):
        assert list(tracker._low_score_detections(r[:0])) == []
        ours = tracker._low_score_detections(r)
        assert isinstance(ours, _Detections) is not tracker.is_obb
        theirs = [STrack(x, id_allocator=tracker.id_allocator, max_obs=tracker.max_obs, is_obb=tracker.is_obb)
                  for x in r]
        for a, b in zip(ours, theirs, strict=True):
            assert a.id_allocator is tracker.id_allocator and a.history_observations.maxlen == tracker.max_obs
            assert repr(sorted((k, v) for k, v in vars(a).items() if k != "id_allocator")) == \
                repr(sorted((k, v) for k, v in vars(b).items() if k != "id_allocator"))
