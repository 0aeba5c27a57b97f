"""Swarm scale (issue 11): grid-gated sparse costs, per-component assignment and the stacked filter update give the
same tracks as the dense path, on the Ultralytics and the BoxMOT side."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import boxmot_tracker

from akkf_plugin.association import (
    MATCH_METRICS,
    candidate_pairs,
    match_cost,
    sparse_assignment,
    sparse_match_cost,
    to_dense,
)
from akkf_plugin.kalman import AKKFKalmanFilter
from akkf_plugin.runner import run_tracker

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
    dets = np.array([[9.0, 5.0, 4, 4], [5.0, 14.9, 4, 4], [30.0, 30.0, 4, 4], [51.0, 49.0, 4, 4]])
    rows, cols = candidate_pairs(tracks, np.full((2, 2), 10.0), dets)
    pairs = set(zip(rows.tolist(), cols.tolist(), strict=True))
    assert {(0, 0), (0, 1), (1, 3)} <= pairs  # all within reach are candidates
    assert (0, 3) not in pairs and (1, 0) not in pairs  # cells far apart are never scored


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
@pytest.mark.parametrize(("n", "frames"), [(5, 40), (50, 40), (300, 12)], ids=["5targets", "50targets", "300targets"])
def test_gated_tracks_equal_dense_tracks_boxmot(n, frames, settings):
    if n == 300 and settings:
        pytest.skip("300 targets: the shipped config only (time)")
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
