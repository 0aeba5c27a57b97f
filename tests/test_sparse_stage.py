"""The sparse (grid-gated) first stage on a handful of tracks: ``gating_min_pairs`` lowered so it runs at test size.

Small, fast checks of each step against its dense definition (brute force, ``match_cost``, ``lap``), with the edge
cases the swarm-scale comparisons rarely reach: empty pools, tracks outside the detections' grid, spread-out
detections that grow the cells, the exact reach of each gate, ties at the threshold and the tracked-first cascade.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from akkf_plugin.association import (
    MATCH_METRICS,
    candidate_pairs,
    cascade_assignment,
    drop_duplicates,
    first_stage_assignment,
    gating_applies,
    linear_assignment,
    match_cost,
    match_reach,
    overlapping_pairs,
    pool_cost,
    sparse_assignment,
    sparse_match_cost,
    sparse_pool_cost,
    to_dense,
)
from akkf_plugin.runner import run_tracker

GATE = {"iou": 1.0, "centre": 1.7, "maha": 5.99}


def boxes(rng, n: int, extent: float) -> np.ndarray:
    return np.c_[rng.uniform(0, extent, (n, 2)), rng.uniform(6, 16, (n, 2))]


def covariances(rng, n: int) -> np.ndarray:
    cov = np.zeros((n, 8, 8))
    a = rng.normal(0, 2, (n, 2, 2))
    cov[:, :2, :2] = a @ a.transpose(0, 2, 1) + np.eye(2)
    return cov


def pairs_of(rows, cols) -> set:
    return set(zip(np.asarray(rows).tolist(), np.asarray(cols).tolist(), strict=True))


def within(t, reach, d) -> set:
    """Brute force: the pairs whose centres are within ``reach`` of the track on both axes."""
    near = (np.abs(t[:, None, :2] - d[None, :, :2]) <= reach[:, None]).all(axis=2)
    return pairs_of(*np.nonzero(near))


# ------------------------------------------------------------------------------------------------------------------
# candidate_pairs / overlapping_pairs
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("seed", "extent"), [(0, 40.0), (1, 150.0), (2, 1e5), (3, 3e6)])
def test_candidate_pairs_are_exactly_the_pairs_within_reach_on_a_small_pool(seed, extent):
    """Tracks near detections and far outside their grid; the last two extents make the cells grow."""
    rng = np.random.default_rng(seed)
    d = np.c_[rng.uniform(0, extent, (15, 2)), np.ones((15, 2))]
    near = d[rng.integers(0, 15, 9), :2] + rng.normal(0, 6, (9, 2))
    outside = np.array([[-60.0, 10.0], [extent + 60, 10.0], [10.0, -60.0], [10.0, extent + 60]])
    t = np.c_[np.vstack([near, outside]), np.ones((13, 2))]
    reach = rng.uniform(3, 12, (13, 2))
    rows, cols = candidate_pairs(t, reach, d)
    assert rows.dtype.kind == cols.dtype.kind == "i" and len(rows) == len(cols)
    assert pairs_of(rows, cols) == within(t, reach, d)
    assert len(pairs_of(rows, cols)) == len(rows)  # each pair once


def test_candidate_pairs_of_one_track_among_many_spread_detections():
    """Far more detections than tracks (a first frame, clutter), spread so widely that the cells grow."""
    rng = np.random.default_rng(7)
    d = np.c_[rng.uniform(0, 1e6, (300, 2)), np.ones((300, 2))]
    d[:3, :2] = [[500.0, 500.0], [505.0, 497.0], [520.0, 500.0]]
    t = np.array([[502.0, 499.0, 1, 1]])
    rows, cols = candidate_pairs(t, np.full((1, 2), 8.0), d)
    assert pairs_of(rows, cols) == within(t, np.full((1, 2), 8.0), d) == {(0, 0), (0, 1)}


def test_candidate_pairs_include_the_pairs_exactly_at_reach_and_the_cell_edges():
    """Offsets equal to the reach count (the cost decides there); detections in the 3 x 3 cells around a track."""
    t = np.array([[10.0, 10.0, 1, 1]])
    offsets = [(-10, -10), (-10, 0), (-10, 10), (0, -10), (0, 0), (0, 10), (10, -10), (10, 0), (10, 10), (10.01, 0),
               (0, -10.01)]
    d = np.array([[10.0 + dx, 10.0 + dy, 1, 1] for dx, dy in offsets])
    rows, cols = candidate_pairs(t, np.full((1, 2), 10.0), d)
    assert pairs_of(rows, cols) == {(0, j) for j in range(9)}


def test_candidate_pairs_at_reach_from_a_track_near_a_cell_edge():
    """The cells are a hair larger than the reach, so a detection exactly at reach is at most one cell away, wherever
    the track sits: here at positions within a few 1e-9 of the reach (a cell edge, give or take the margin)."""
    reach = 10.0
    for x in reach * np.linspace(1 - 3e-9, 1 + 1e-9, 81):
        for sign in (1.0, -1.0):
            t = np.array([[sign * x, 0.0, 1, 1]])
            rows, cols = candidate_pairs(t, np.full((1, 2), reach), np.array([[sign * (x + reach), 0.0, 1, 1]]))
            assert pairs_of(rows, cols) == {(0, 0)}, (sign, x)


def test_candidate_pairs_keep_a_pair_a_hair_within_a_sub_pixel_reach():
    t = np.array([[0.0, 0.0, 0.4, 0.4]])
    for dx in (0.5 - 1e-10, -(0.5 - 1e-10)):
        rows, cols = candidate_pairs(t, np.full((1, 2), 0.5), np.array([[dx, 0.0, 0.4, 0.4]]))
        assert pairs_of(rows, cols) == {(0, 0)}


def test_candidate_pairs_of_an_empty_side_are_empty_index_arrays():
    t = np.array([[1.0, 1.0, 2, 2]])
    for a, b in ((t, np.empty((0, 4))), (np.empty((0, 4)), t)):
        rows, cols = candidate_pairs(a, np.full((len(a), 2), 3.0), b)
        assert rows.shape == cols.shape == (0,) and rows.dtype == cols.dtype == np.intp


def test_overlapping_pairs_hold_every_overlapping_pair():
    rng = np.random.default_rng(4)
    a, b = boxes(rng, 20, 80.0), boxes(rng, 25, 80.0)
    rows, cols = overlapping_pairs(a, b)
    overlap = match_cost("iou", a, b) < 1
    assert pairs_of(*np.nonzero(overlap)) <= pairs_of(rows, cols)
    # the reach is half the summed sides with the widest and tallest b: no pair beyond it
    assert pairs_of(rows, cols) == within(a, (a[:, 2:4] + b[:, 2:4].max(axis=0)) / 2, b)


def test_overlapping_pairs_reach_on_x_takes_the_widest_box_and_on_y_the_tallest():
    a = np.array([[0.0, 0.0, 2.0, 2.0]])
    wide = np.array([[10.0, 0.0, 20.0, 2.0], [11.5, 0.0, 20.0, 2.0]])  # 10 < (2 + 20) / 2: overlaps; 11.5 does not
    tall = wide[:, [1, 0, 3, 2]]  # the same, transposed
    for b in (wide, tall):
        assert (match_cost("iou", a, b)[0] < 1).tolist() == [True, False]
        assert (0, 0) in pairs_of(*overlapping_pairs(a, b))


def test_overlapping_pairs_of_an_empty_pool_are_empty_index_arrays():
    a = np.array([[1.0, 1.0, 2, 2]])
    for x, y in ((a, np.empty((0, 4))), (np.empty((0, 4)), a), (np.empty((0, 4)), np.empty((0, 4)))):
        rows, cols = overlapping_pairs(x, y)
        assert rows.shape == cols.shape == (0,) and rows.dtype == cols.dtype == np.intp


def test_drop_duplicates_drops_the_younger_track_and_a_tie_from_the_first_pool():
    a, b = ["a0", "a1", "a2", "a3"], ["b0", "b1", "b2"]
    age = {"a0": 5, "a1": 2, "a2": 7, "a3": 1, "b0": 3, "b1": 2, "b2": 9}.get
    rows, cols = np.array([0, 1, 2, 3]), np.array([0, 1, 2, 0])
    duplicate = np.array([True, True, False, False])  # a0 (5) vs b0 (3): b0 goes; a1 vs b1 (2, 2): a1 goes
    assert drop_duplicates(a, b, rows, cols, duplicate, age) == (["a0", "a2", "a3"], ["b1", "b2"])
    kept_a, kept_b = drop_duplicates(a, b, rows, cols, np.zeros(4, bool), age)
    assert kept_a is a and kept_b is b  # nothing dropped: the pools themselves
    assert drop_duplicates(a, b, rows, cols, np.array([False, False, False, True]), age) == (a[:3], b)


# ------------------------------------------------------------------------------------------------------------------
# match_reach: the bound is exact, so the grid gate can neither lose a pair nor keep far ones
# ------------------------------------------------------------------------------------------------------------------
def test_match_reach_is_where_the_buffered_overlap_ends():
    t = np.array([[100.0, 100.0, 10.0, 8.0], [300.0, 100.0, 6.0, 12.0]])
    buffer = np.array([0.5, 1.0])
    d_wh = np.array([14.0, 9.0])
    reach = match_reach("iou", t, buffer, 1.0, d_wh)
    np.testing.assert_allclose(reach, [[2.0 * 24.0 / 2, 2.0 * 17.0 / 2], [3.0 * 20.0 / 2, 3.0 * 21.0 / 2]])
    for k in range(2):
        for axis in range(2):
            for scale, below in ((0.999, True), (1.001, False)):
                det = np.r_[t[k, :2], d_wh].copy()
                det[axis] += scale * reach[k, axis]
                c = match_cost("iou", t[k:k + 1], det[None], buffer[k])[0, 0]
                assert (c < 1) == below


@pytest.mark.parametrize(("metric", "wh"), [("centre", (4.0, 9.0)), ("centre", (0.5, 0.5)), ("maha", (4.0, 9.0))])
def test_match_reach_is_where_the_gate_ends(metric, wh):
    """Beyond the overlap, the gate's own reach: centre ``g sqrt(w h)`` (sub-pixel boxes too); maha
    ``sqrt(g lambda_max(S))``."""
    t = np.array([[100.0, 100.0, *wh]])
    cov = np.zeros((1, 8, 8))
    cov[0, :2, :2] = [[30.0, 0.0], [0.0, 6.0]] if metric == "maha" else np.eye(2)
    gate = 3.0 if metric == "centre" else 5.99
    reach = match_reach(metric, t, np.zeros(1), gate, np.array([1.0, 1.0]), cov)
    if metric == "centre":
        np.testing.assert_allclose(reach, [[3.0 * np.sqrt(wh[0] * wh[1])] * 2])
    else:
        sxx = 30.0 + (4.0 / 20) ** 2
        np.testing.assert_allclose(reach, [[np.sqrt(5.99 * sxx)] * 2])
    for scale, below in ((0.999, True), (1.001, False)):  # along x, the gate's long axis
        det = np.array([[100.0 + scale * reach[0, 0], 100.0, 1.0, 1.0]])
        c = match_cost(metric, t, det, 0.0, gate, cov)[0, 0]
        assert (c < 1) == below


def test_maha_reach_takes_the_long_axis_of_a_tilted_innovation():
    t = np.array([[0.0, 0.0, 2.0, 2.0]])
    cov = np.zeros((1, 8, 8))
    cov[0, :2, :2] = [[10.0, 6.0], [6.0, 5.0]]
    r = 0.01  # (w / 20)^2
    sxx, syy, sxy = 10.0 + r, 5.0 + r, 6.0
    lam = (sxx + syy) / 2 + np.sqrt(((sxx - syy) / 2) ** 2 + sxy**2)
    reach = match_reach("maha", t, np.zeros(1), 4.0, np.array([1.0, 1.0]), cov)
    np.testing.assert_allclose(reach, [[np.sqrt(4.0 * lam)] * 2])


# ------------------------------------------------------------------------------------------------------------------
# sparse costs: the dense matrix's entries below 1, bit for bit
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("metric", MATCH_METRICS)
@pytest.mark.parametrize("seed", [0, 1])
def test_sparse_match_cost_is_the_dense_cost_on_a_small_pool(metric, seed):
    rng = np.random.default_rng(10 + seed)
    t, d = boxes(rng, 9, 70.0), boxes(rng, 7, 70.0)
    buffer, cov = rng.choice([0.0, 0.4, 1.2], 9), covariances(rng, 9)
    dense = match_cost(metric, t, d, buffer, GATE[metric], cov)
    rows, cols, cost = sparse_match_cost(metric, t, d, buffer, GATE[metric], cov)
    assert 0 < len(rows) == (dense < 1).sum() < dense.size
    assert cost.dtype == np.float64 and (cost < 1).all()
    order = rows * 7 + cols
    assert (np.diff(order) > 0).all()  # row-major, as a dense matrix is read
    np.testing.assert_array_equal(to_dense(9, 7, rows, cols, cost), dense)


def test_sparse_match_cost_takes_lists_a_scalar_buffer_and_empty_sides():
    t, d = [[10.0, 10.0, 8, 8], [40.0, 10.0, 8, 8]], [[12.0, 11.0, 8, 8]]
    rows, cols, cost = sparse_match_cost("iou", t, d, 0.3)
    dense = match_cost("iou", np.array(t), np.array(d), 0.3)
    np.testing.assert_array_equal(to_dense(2, 1, rows, cols, cost), dense)
    for a, b in ((t, np.empty((0, 4))), (np.empty((0, 4)), d)):
        rows, cols, cost = sparse_match_cost("centre", a, b, 0.0, 2.0)
        assert rows.shape == cols.shape == cost.shape == (0,) and rows.dtype == cols.dtype == np.intp


@pytest.mark.parametrize("metric", ["centre", "maha"])
def test_sparse_match_cost_scores_float32_boxes_in_float64_with_match_cost_s_default_gate(metric):
    rng = np.random.default_rng(12)
    t, d = boxes(rng, 9, 50.0), boxes(rng, 7, 50.0)
    buffer, cov = rng.choice([0.0, 0.4], 9), covariances(rng, 9)
    t32, d32, b32 = t.astype(np.float32), d.astype(np.float32), buffer.astype(np.float32)
    got = sparse_match_cost(metric, t32, d32, b32, tracks_cov=cov)  # gate: the default, 1 as match_cost's
    b64 = b32.astype(np.float64)
    want = sparse_match_cost(metric, t32.astype(np.float64), d32.astype(np.float64), b64, 1.0, cov)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    dense = match_cost(metric, t32.astype(np.float64), d32.astype(np.float64), b64, tracks_cov=cov)
    np.testing.assert_array_equal(to_dense(9, 7, *got), dense)


def test_sparse_match_cost_reaches_a_wide_detection_on_x_and_a_tall_one_on_y():
    t = np.array([[0.0, 0.0, 2.0, 2.0]])
    wide = np.array([[10.0, 0.0, 20.0, 2.0], [100.0, 100.0, 2.0, 2.0]])  # 10 < (2 + 20) / 2: overlaps
    for d in (wide, wide[:, [1, 0, 3, 2]]):
        rows, cols, cost = sparse_match_cost("iou", t, d, np.zeros(1))
        np.testing.assert_array_equal(to_dense(1, 2, rows, cols, cost), match_cost("iou", t, d))
        assert pairs_of(rows, cols) == {(0, 0)}


def test_sparse_match_cost_refuses_what_match_cost_refuses():
    t = np.array([[10.0, 10.0, 8, 8]])
    with pytest.raises(ValueError, match="unknown match_metric 'giou'"):
        sparse_match_cost("giou", t, t, 0.0)
    with pytest.raises(ValueError, match="needs the tracks' state covariances"):
        sparse_match_cost("maha", t, t, 0.0, 5.99)


@pytest.mark.parametrize(("metric", "reach"), [("iou", 0.0), ("centre", 1.0), ("maha", 1.5)])
def test_sparse_pool_cost_is_pool_cost(metric, reach):
    rng = np.random.default_rng(20)
    t, d, cov = boxes(rng, 8, 60.0), boxes(rng, 6, 60.0), covariances(rng, 8)
    tracks = [SimpleNamespace(state="tracked" if k % 3 else "lost", covariance=cov[k]) for k in range(8)]
    args = (metric, 0.3, 1.5, GATE[metric], "tracked", reach)
    rows, cols, cost, lost = sparse_pool_cost(tracks, t, d, *args)
    np.testing.assert_array_equal(lost, [k % 3 == 0 for k in range(8)])
    np.testing.assert_array_equal(to_dense(8, 6, rows, cols, cost), pool_cost(tracks, t, d, *args))


def test_sparse_pool_cost_default_reach_is_pool_cost_s_off():
    rng = np.random.default_rng(21)
    t, d = boxes(rng, 8, 40.0), boxes(rng, 6, 40.0)
    tracks = [SimpleNamespace(state="tracked" if k % 2 else "lost", covariance=np.eye(8)) for k in range(8)]
    rows, cols, cost, _ = sparse_pool_cost(tracks, t, d, "iou", 0.2, 1.8, 1.0, "tracked")
    np.testing.assert_array_equal(to_dense(8, 6, rows, cols, cost), pool_cost(tracks, t, d, "iou", 0.2, 1.8, 1.0,
                                                                               "tracked"))
    bounded = pool_cost(tracks, t, d, "iou", 0.2, 1.8, 1.0, "tracked", 1.0)
    assert not np.array_equal(bounded, pool_cost(tracks, t, d, "iou", 0.2, 1.8, 1.0, "tracked"))  # the bound bites


# ------------------------------------------------------------------------------------------------------------------
# assignment
# ------------------------------------------------------------------------------------------------------------------
def lap_assignment(dense: np.ndarray, thresh: float):
    """The libraries' solver on the dense matrix: lap.lapjv with extend_cost and cost_limit."""
    import lap

    _, x, y = lap.lapjv(dense, extend_cost=True, cost_limit=thresh)
    rows = np.flatnonzero(x >= 0)
    return np.column_stack([rows, x[rows]]), np.flatnonzero(x < 0), np.flatnonzero(y < 0)


def test_linear_assignment_is_lap_with_the_cost_limit():
    cost = np.array([[0.1, 0.5, 0.95], [0.2, 0.9, 1.0], [1.0, 0.3, 0.97]])
    matches, u_rows, u_cols = linear_assignment(cost, 0.8)
    assert matches.tolist() == [[0, 0], [2, 1]] and matches.dtype.kind == "i"
    assert u_rows.tolist() == [1] and u_cols.tolist() == [2]
    for shape in ((0, 3), (2, 0)):
        m, r, c = linear_assignment(np.ones(shape), 0.8)
        assert m.shape == (0, 2) and m.dtype.kind == "i"
        assert r.tolist() == list(range(shape[0])) and c.tolist() == list(range(shape[1]))


@pytest.mark.parametrize("seed", range(4))
def test_sparse_assignment_is_the_dense_assignment_on_small_crowds(seed):
    rng = np.random.default_rng(30 + seed)
    n, m = rng.integers(2, 12, 2)
    t, d = boxes(rng, n, 40.0), boxes(rng, m, 40.0)
    buffer = rng.choice([0.0, 0.5], n)
    dense = match_cost("iou", t, d, buffer)
    want = lap_assignment(dense, 0.8)
    got = sparse_assignment(n, m, *sparse_match_cost("iou", t, d, buffer), 0.8)
    np.testing.assert_array_equal(got[0], want[0][np.argsort(want[0][:, 0])])
    np.testing.assert_array_equal(got[1], want[1])
    np.testing.assert_array_equal(got[2], want[2])


def test_sparse_assignment_lone_pairs_components_and_the_threshold():
    """Lone entries match directly, a contested component is solved as lap would, an entry at the threshold may
    match and one above it may not."""
    rows = np.array([0, 1, 1, 2, 3, 4])
    cols = np.array([0, 1, 2, 1, 3, 4])
    cost = np.array([0.2, 0.3, 0.35, 0.1, 0.5, 0.51])  # track 1 and 2 both want detection 1
    matches, u_rows, u_cols = sparse_assignment(6, 6, rows, cols, cost, 0.5)
    assert matches.tolist() == [[0, 0], [1, 2], [2, 1], [3, 3]] and matches.dtype.kind == "i"
    assert u_rows.tolist() == [4, 5] and u_cols.tolist() == [4, 5]
    only_lone = sparse_assignment(3, 3, np.array([0, 2]), np.array([1, 0]), np.array([0.4, 0.1]), 0.5)
    assert only_lone[0].tolist() == [[0, 1], [2, 0]] and only_lone[1].tolist() == [1] and only_lone[2].tolist() == [2]
    nothing = sparse_assignment(2, 3, np.array([0]), np.array([1]), np.array([0.9]), 0.5)
    assert nothing[0].shape == (0, 2) and nothing[1].tolist() == [0, 1] and nothing[2].tolist() == [0, 1, 2]


def test_cascade_gives_tracked_tracks_first_pick_and_lost_ones_the_rest():
    # track 0 tracked, track 1 lost: the lost one is cheaper on detection 0, but the tracked one picks first
    rows, cols = np.array([0, 1, 1, 2]), np.array([0, 0, 1, 2])
    cost = np.array([0.4, 0.1, 0.3, 0.2])
    lost = np.array([False, True, True])
    matches, u_rows, u_cols = cascade_assignment(4, 4, rows, cols, cost, lost, 0.5)
    assert matches.tolist() == [[0, 0], [1, 1], [2, 2]] and u_rows.tolist() == [3] and u_cols.tolist() == [3]
    joint = sparse_assignment(4, 4, rows, cols, cost, 0.5)
    assert joint[0].tolist() == [[1, 0], [2, 2]]  # jointly, the lost track takes detection 0 (0.1 + nothing)
    lost_only = cascade_assignment(2, 1, np.array([0, 1]), np.array([0, 0]), np.array([0.3, 0.2]),
                                   np.array([True, True]), 0.5)
    assert lost_only[0].tolist() == [[1, 0]] and lost_only[1].tolist() == [0] and lost_only[2].tolist() == []


def test_gating_applies_needs_every_condition():
    assert gating_applies(10, 10, 100, False, 0.8, False)
    assert not gating_applies(10, 9, 100, False, 0.8, False)  # 90 pairs < 100
    assert gating_applies(1, 1, 0, False, 0.8, False)  # 0: always (at least one pair)
    assert not gating_applies(0, 5, 0, False, 0.8, False)
    assert not gating_applies(10, 10, 100, True, 0.8, False)  # plain IoU keeps the stock stage
    assert not gating_applies(10, 10, 100, False, 1.0, False)  # a pair costing 1 could match
    assert not gating_applies(10, 10, 100, False, 0.8, True)  # ReID's appearance term is dense


@pytest.mark.parametrize("cascade", [False, True])
@pytest.mark.parametrize("fuse", [False, True])
def test_first_stage_gated_equals_dense(cascade, fuse):
    rng = np.random.default_rng(40)
    t, d = boxes(rng, 10, 50.0), boxes(rng, 8, 50.0)
    scores = rng.uniform(0.3, 1.0, 8)
    tracks = [SimpleNamespace(state="tracked" if k % 4 else "lost", covariance=np.eye(8)) for k in range(10)]
    keys = SimpleNamespace(match_metric="centre", iou_buffer=0.3, iou_buffer_lost=1.0, gate_thresh=1.5,
                           lost_buffer_reach=0.0, lost_cascade=cascade)

    def dense():
        c = pool_cost(tracks, t, d, "centre", 0.3, 1.0, 1.5, "tracked")
        return 1 - (1 - c) * scores if fuse else c

    common = dict(boxes=lambda: (t, d), dense_cost=dense, scores=(lambda: scores) if fuse else None)
    gated = first_stage_assignment(tracks, 8, keys, "tracked", 0.7, gated=True, **common)
    plain = first_stage_assignment(tracks, 8, keys, "tracked", 0.7, gated=False, **common)
    lost = np.array([t.state == "lost" for t in tracks])
    want = (cascade_assignment(10, 8, *np.nonzero(dense() < 1), dense()[dense() < 1], lost, 0.7) if cascade
            else lap_assignment(dense(), 0.7))
    assert len(gated[0]) > 3
    for g, p, w in zip(gated, plain, want, strict=True):
        np.testing.assert_array_equal(g, p)
        np.testing.assert_array_equal(g, w[np.argsort(w[:, 0])] if w.ndim == 2 else w)


# ------------------------------------------------------------------------------------------------------------------
# the sparse stage inside both trackers, on a handful of tracks
# ------------------------------------------------------------------------------------------------------------------
def small_swarm(n: int = 8, frames: int = 12, seed: int = 5) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(30, 200, (n, 2))
    vel, size = rng.normal(0, 1.5, (n, 2)), rng.uniform(6, 14, (n, 2))
    out = []
    for f in range(frames):
        pos = pos + vel
        seen = rng.random(n) > (0.0 if f < 2 else 0.2)
        c, wh = pos[seen], size[seen]
        out.append(np.c_[c - wh / 2, c + wh / 2, rng.uniform(0.3, 0.95, seen.sum()), np.zeros(seen.sum())])
    return out


@pytest.mark.parametrize("settings", [{}, {"lost_cascade": True}, {"match_metric": "maha", "gate_thresh": 5.99}])
def test_sparse_stage_tracks_equal_dense_tracks_on_a_handful_of_tracks(make_tracker, settings):
    frames = small_swarm()
    sparse = list(run_tracker(make_tracker("akkf.yaml", gating_min_pairs=1, **settings), frames, (256, 256)))
    dense = list(run_tracker(make_tracker("akkf.yaml", gating_min_pairs=10**9, **settings), frames, (256, 256)))
    assert sum(len(o) for o in sparse) > 50
    for a, b in zip(sparse, dense, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("settings", [{}, {"lost_cascade": True}])
def test_boxmot_sparse_stage_tracks_equal_dense_tracks_on_a_handful_of_tracks(settings):
    from conftest import boxmot_tracker

    frames = small_swarm(seed=6)
    img = np.zeros((256, 256, 3), np.uint8)
    sparse, dense = (boxmot_tracker("akkf", gating_min_pairs=g, **settings) for g in (1, 10**9))
    total = 0
    for dets in frames:
        a, b = sparse.update(dets, img), dense.update(dets, img)
        np.testing.assert_array_equal(a, b)
        total += len(a)
    assert total > 50
