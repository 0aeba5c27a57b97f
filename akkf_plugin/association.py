"""Association costs that work for 10-pixel targets: buffered IoU and scale-aware gates (beyond the paper).

At 10x9 px a one- or two-pixel prediction error, or one missed frame, drops plain IoU to zero. Two remedies, both
vectorized over all (track, detection) pairs:

- buffered IoU (C-BIoU, Yang et al., WACV 2023): each box is enlarged by ``b`` times its own width and height on
  every side before the overlap is computed, ``[x1 - b w, y1 - b h, x2 + b w, y2 + b h]``; ``b`` may differ per
  track (a larger buffer for lost tracks);
- a scale-aware gate that can match boxes which do not overlap at all, judged relative to size and uncertainty:
  ``centre``: ``c = d / (g * s)`` with ``d`` the centre distance and ``s = sqrt(w h)`` of the track's box;
  ``maha``: ``c = d^T S^-1 d / g`` with ``S = P_xy + R_xy`` the filter's position-innovation covariance.
  The gate cost is combined with the (buffered) IoU cost as ``min(1 - BIoU, c)``, which lies in [0, 1] because
  ``1 - BIoU`` does and ``c >= 0``, so a pair is matched when either its overlap or its size-normalized distance is
  good enough.

All costs are in [0, 1] like Ultralytics' ``iou_distance``, so ``match_thresh``, ``fuse_score`` and BoT-SORT's
ReID proximity mask keep their meaning.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = (
    "MATCH_METRICS",
    "buffered_iou",
    "candidate_pairs",
    "cascade_assignment",
    "centre_gate_cost",
    "dense_entries",
    "drop_duplicates",
    "first_stage_assignment",
    "fuse_score_entries",
    "gating_applies",
    "linear_assignment",
    "lost_buffers",
    "mahalanobis_gate_cost",
    "match_cost",
    "match_reach",
    "overlapping_pairs",
    "pool_cost",
    "sparse_assignment",
    "sparse_match_cost",
    "sparse_pool_cost",
    "to_dense",
)

MATCH_METRICS = ("iou", "centre", "maha")
STD_WEIGHT_POSITION = 1.0 / 20  # BoT-SORT's measurement noise: std = w / 20, h / 20
SMALL_PAIRS = 144  # buffered_iou: up to this many pairs the strided form is faster (fewer NumPy calls)
NEAREST_TREE_MIN_PAIRS = 20000  # lost x pool pairs from which the nearest track is found by a k-d tree, not densely


def _biou(t: np.ndarray, d: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Buffered IoU of box pairs, elementwise over broadcastable ``(..., 4)`` boxes and ``(..., 1)`` half sides."""
    t_half = t[..., 2:4] * half
    d_half = d[..., 2:4] * half
    overlap = np.minimum(t[..., :2] + t_half, d[..., :2] + d_half)
    overlap -= np.maximum(t[..., :2] - t_half, d[..., :2] - d_half)
    np.maximum(overlap, 0.0, out=overlap)
    inter = overlap[..., 0] * overlap[..., 1]
    union = 4.0 * (t_half[..., 0] * t_half[..., 1] + d_half[..., 0] * d_half[..., 1]) - inter
    return inter / np.maximum(union, 1e-12)


def _centre(t: np.ndarray, d: np.ndarray, gate: float) -> np.ndarray:
    """Centre gate cost of box pairs, elementwise (see :func:`centre_gate_cost`)."""
    dist = np.linalg.norm(t[..., :2] - d[..., :2], axis=-1)
    return dist / (gate * np.sqrt(np.maximum(t[..., 2] * t[..., 3], 1e-12)))


def _innovation_xy(tracks_xywh: np.ndarray, tracks_cov: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sxx, syy, sxy`` (N,) of each track's position-innovation covariance ``P[:2, :2] + R_xy``."""
    r = np.square(STD_WEIGHT_POSITION * tracks_xywh[:, 2:4])
    return tracks_cov[:, 0, 0] + r[:, 0], tracks_cov[:, 1, 1] + r[:, 1], tracks_cov[:, 0, 1]


def _maha(t: np.ndarray, d: np.ndarray, sxx, syy, sxy, gate: float) -> np.ndarray:
    """Mahalanobis gate cost of box pairs, elementwise (see :func:`mahalanobis_gate_cost`)."""
    det = np.maximum(sxx * syy - sxy * sxy, 1e-12)
    dx = d[..., 0] - t[..., 0]
    dy = d[..., 1] - t[..., 1]
    return (syy * dx * dx - 2 * sxy * dx * dy + sxx * dy * dy) / det / gate


def buffered_iou(tracks_xywh: np.ndarray, dets_xywh: np.ndarray, buffer: np.ndarray | float = 0.0) -> np.ndarray:
    """IoU of buffered boxes, (N, M), for (N, 4) and (M, 4) centre boxes ``xc, yc, w, h``.

    Both boxes of a pair are enlarged by the same buffer fraction ``b`` (C-BIoU): the track's, a scalar or one value
    per track (N,), so a lost track can use a larger buffer. ``b = 0`` is plain IoU. A buffered box has sides
    ``g w, g h`` with ``g = 1 + 2 b`` (so its area is ``g^2 w h``).
    """
    t = np.asarray(tracks_xywh, dtype=np.float64).reshape(-1, 4)
    d = np.asarray(dets_xywh, dtype=np.float64).reshape(-1, 4)
    half = 0.5 + np.reshape(buffer, (-1, 1))  # (N, 1) or (1, 1): half of the buffered side, per unit side
    if len(t) * len(d) <= SMALL_PAIRS:  # few pairs: fewer NumPy calls, strided (N, M, 2) arrays
        return _biou(t[:, None], d[None], half[:, None])
    # more: _biou's arithmetic on contiguous (N, M) planes, one per axis
    tx, ty, tw, th = t.T[:, :, None]  # (N, 1) each
    dx, dy, dw, dh = d.T  # (M,) each
    tw, th, dw, dh = tw * half, th * half, dw * half, dh * half  # half sides: (N, 1); (N, M) or (1, M)
    ox = np.minimum(tx + tw, dx + dw)
    ox -= np.maximum(tx - tw, dx - dw)
    oy = np.minimum(ty + th, dy + dh)
    oy -= np.maximum(ty - th, dy - dh)
    inter = np.maximum(ox, 0.0, out=ox)
    inter *= np.maximum(oy, 0.0, out=oy)
    union = 4.0 * (tw * th + dw * dh) - inter
    return inter / np.maximum(union, 1e-12)


def centre_gate_cost(tracks_xywh: np.ndarray, dets_xywh: np.ndarray, gate: float) -> np.ndarray:
    """``d / (gate * sqrt(w h))``: centre distance in units of the track's box size, divided by ``gate``; (N, M)."""
    return _centre(tracks_xywh[:, None], dets_xywh[None], gate)


def mahalanobis_gate_cost(
    tracks_xywh: np.ndarray, tracks_cov: np.ndarray, dets_xywh: np.ndarray, gate: float
) -> np.ndarray:
    """Squared Mahalanobis centre distance over ``gate`` (e.g. 5.99, chi^2(2) at 0.95); (N, M).

    ``S = P[:2, :2] + diag((w/20)^2, (h/20)^2)`` per track from its state covariance (N, 8, 8); the 2x2 inverse is
    written out, so the whole matrix is one vectorized expression.
    """
    sxx, syy, sxy = (v[:, None] for v in _innovation_xy(tracks_xywh, tracks_cov))
    return _maha(tracks_xywh[:, None], dets_xywh[None], sxx, syy, sxy, gate)


def match_cost(
    metric: str,
    tracks_xywh: np.ndarray,
    dets_xywh: np.ndarray,
    buffer: np.ndarray | float = 0.0,
    gate: float = 1.0,
    tracks_cov: np.ndarray | None = None,
) -> np.ndarray:
    """Association cost in [0, 1], (N, M): ``1 - BIoU``, combined with a gate cost for ``centre`` / ``maha``."""
    n, m = len(tracks_xywh), len(dets_xywh)
    if n == 0 or m == 0:
        return np.zeros((n, m))
    _check_metric(metric, tracks_cov)
    cost = 1.0 - buffered_iou(tracks_xywh, dets_xywh, buffer)
    if metric == "centre":
        cost = np.minimum(cost, centre_gate_cost(tracks_xywh, dets_xywh, gate))
    elif metric == "maha":
        cost = np.minimum(cost, mahalanobis_gate_cost(tracks_xywh, tracks_cov, dets_xywh, gate))
    return cost  # min(1 - BIoU in [0, 1], gate cost >= 0): in [0, 1]


def _check_metric(metric: str, tracks_cov: np.ndarray | None) -> None:
    if metric not in MATCH_METRICS:
        raise ValueError(f"unknown match_metric {metric!r}; expected one of {MATCH_METRICS}")
    if metric == "maha" and tracks_cov is None:
        raise ValueError("match_metric 'maha' needs the tracks' state covariances")


# ----------------------------------------------------------------------------------------------------------------
# Swarm scale (thousands of tracks): only the pairs that can cost less than 1 are scored, found on a uniform grid over
# the box centres; the assignment then splits off the pairs no other pair competes with (:func:`sparse_assignment`).
# Every other pair costs exactly 1 in the dense matrix (no buffered overlap, gate cost >= 1), which no association
# threshold below 1 accepts, so the sparse stage finds the same matches as the dense one.
# ----------------------------------------------------------------------------------------------------------------
def match_reach(
    metric: str,
    tracks_xywh: np.ndarray,
    buffer: np.ndarray,
    gate: float,
    max_det_wh: np.ndarray,
    tracks_cov: np.ndarray | None = None,
) -> np.ndarray:
    """(N, 2): per track, the centre offset on x and y beyond which every detection costs exactly 1.

    Buffered boxes overlap only while ``|dx| < (1/2 + b)(w_t + w_d)`` (and so on y), bounded with the largest
    detection size; the centre gate is below 1 only within ``gate * sqrt(w h)``; the Mahalanobis gate only within
    ``sqrt(gate * lambda_max(S))``.
    """
    reach = (0.5 + buffer)[:, None] * (tracks_xywh[:, 2:4] + max_det_wh)
    if metric == "centre":
        radius = gate * np.sqrt(np.maximum(tracks_xywh[:, 2] * tracks_xywh[:, 3], 1e-12))
        reach = np.maximum(reach, radius[:, None])
    elif metric == "maha":
        sxx, syy, sxy = _innovation_xy(tracks_xywh, tracks_cov)
        lam = 0.5 * (sxx + syy) + np.sqrt(0.25 * (sxx - syy) ** 2 + sxy * sxy)
        reach = np.maximum(reach, np.sqrt(gate * lam)[:, None])
    return reach


def candidate_pairs(
    tracks_xywh: np.ndarray, reach: np.ndarray, dets_xywh: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the (track, detection) pairs whose centres may lie within ``reach`` (N, 2) of each other.

    A uniform grid with cells at least as large as the largest reach: each detection falls in one cell, and every
    detection within reach of a track lies in the 3 x 3 cells around it. Detections are sorted by cell (column-major
    keys) with a table of where each cell's run starts, so each of the three columns of that block is one run. Cells
    grow where the detections' extent would need more than about ``4 (N + M)`` of them (few, scattered detections).
    The work grows with the number of tracks and candidates, not with N x M. Pairs whose centres are further apart
    than ``reach`` on either axis are dropped; the rest is a superset of the pairs that can match: the cost decides.
    """
    n, m = len(tracks_xywh), len(dets_xywh)
    if n == 0 or m == 0:
        return np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
    centres = dets_xywh[:, :2]
    cell = max(float(reach.max()), 1e-6) * (1 + 1e-9)
    d_cell = np.floor(centres / cell).astype(np.int64)
    lo = d_cell.min(axis=0)
    span = d_cell.max(axis=0) - lo + 1  # cells per axis holding detections
    max_cells = 4 * (n + m) + 1024
    while float(span[0]) * float(span[1]) > max_cells:  # larger cells, at most about 4 (N + M) (floats: no overflow)
        cell *= float(np.sqrt(float(span[0]) * float(span[1]) / max_cells)) + 1.0
        d_cell = np.floor(centres / cell).astype(np.int64)
        lo = d_cell.min(axis=0)
        span = d_cell.max(axis=0) - lo + 1
    d_key = (d_cell[:, 0] - lo[0]) * span[1] + (d_cell[:, 1] - lo[1])
    order = np.argsort(d_key, kind="stable")
    run_start = np.zeros(span[0] * span[1] + 1, dtype=np.int64)  # detections in cells before each key
    np.cumsum(np.bincount(d_key, minlength=span[0] * span[1]), out=run_start[1:])
    t_cell = np.floor(tracks_xywh[:, :2] / cell).astype(np.int64) - lo
    cy_lo, cy_hi = np.maximum(t_cell[:, 1] - 1, 0), np.minimum(t_cell[:, 1] + 1, span[1] - 1)
    starts, counts, owners = [], [], []
    for dx in (-1, 0, 1):
        cx = t_cell[:, 0] + dx
        inside = np.flatnonzero((cx >= 0) & (cx < span[0]) & (cy_lo <= cy_hi))
        base = cx[inside] * span[1]
        first = run_start[base + cy_lo[inside]]
        starts.append(first)
        counts.append(run_start[base + cy_hi[inside] + 1] - first)
        owners.append(inside)
    starts, counts, owners = np.concatenate(starts), np.concatenate(counts), np.concatenate(owners)
    total = int(counts.sum())
    rows = np.repeat(owners, counts)
    within = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    cols = order[np.repeat(starts, counts) + within]
    # np.take: row gathers at a tenth of the cost of fancy indexing, the same values
    limit = np.take(reach, rows, axis=0) * (1 + 1e-9) + 1e-9  # rounding margin: the cost decides at the edge
    offset = np.abs(np.take(tracks_xywh, rows, axis=0)[:, :2] - np.take(dets_xywh, cols, axis=0)[:, :2])
    near = (offset[:, 0] <= limit[:, 0]) & (offset[:, 1] <= limit[:, 1])
    return rows[near], cols[near]


def overlapping_pairs(a_xywh: np.ndarray, b_xywh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)``: a superset of the pairs of centre boxes ``a[i]``, ``b[j]`` that overlap, on the grid.

    Two boxes overlap only if their centres are closer than half their summed widths and heights; each ``a`` box
    takes the widest and tallest ``b`` as its partner for that reach (:func:`candidate_pairs`).
    """
    if not len(a_xywh) or not len(b_xywh):
        return np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
    return candidate_pairs(a_xywh, (a_xywh[:, 2:4] + b_xywh[:, 2:4].max(axis=0)) / 2, b_xywh)


def drop_duplicates(pool_a: list, pool_b: list, rows: np.ndarray, cols: np.ndarray, duplicate: np.ndarray,
                    age: Any) -> tuple[list, list]:
    """``pool_a`` and ``pool_b`` without the younger track of each pair ``(rows[k], cols[k])`` flagged ``duplicate``.

    A tie drops the ``pool_a`` one, as both libraries' end-of-frame duplicate tests decide; ``age(track)`` is a
    track's age (frames since its start). Pools without drops are returned as they are.
    """
    drop_a, drop_b = set(), set()
    for p, q in zip(rows[duplicate].tolist(), cols[duplicate].tolist(), strict=True):
        (drop_b.add(q) if age(pool_a[p]) > age(pool_b[q]) else drop_a.add(p))
    if drop_a:
        pool_a = [t for i, t in enumerate(pool_a) if i not in drop_a]
    if drop_b:
        pool_b = [t for i, t in enumerate(pool_b) if i not in drop_b]
    return pool_a, pool_b


def sparse_match_cost(
    metric: str,
    tracks_xywh: np.ndarray,
    dets_xywh: np.ndarray,
    buffer: np.ndarray,
    gate: float = 1.0,
    tracks_cov: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`match_cost` as its entries below 1: ``(rows, cols, cost)``; every pair not listed costs exactly 1.

    ``buffer`` is per track (N,). The entries equal the dense matrix's to the last bit (the same elementwise
    arithmetic); rows are in increasing order, as a dense matrix is read.
    """
    t = np.asarray(tracks_xywh, dtype=np.float64).reshape(-1, 4)
    d = np.asarray(dets_xywh, dtype=np.float64).reshape(-1, 4)
    _check_metric(metric, tracks_cov)
    buffer = np.broadcast_to(np.asarray(buffer, dtype=np.float64), (len(t),))
    if len(t) == 0 or len(d) == 0:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty, np.empty(0)
    reach = match_reach(metric, t, buffer, gate, d[:, 2:4].max(axis=0), tracks_cov)
    rows, cols = candidate_pairs(t, reach, d)
    tp, dp = np.take(t, rows, axis=0), np.take(d, cols, axis=0)
    cost = 1.0 - _biou(tp, dp, np.take(0.5 + buffer, rows)[:, None])
    if metric == "centre":
        cost = np.minimum(cost, _centre(tp, dp, gate))
    elif metric == "maha":
        sxx, syy, sxy = (v[rows] for v in _innovation_xy(t, tracks_cov))
        cost = np.minimum(cost, _maha(tp, dp, sxx, syy, sxy, gate))
    keep = np.flatnonzero(cost < 1.0)
    keep = keep[np.argsort(rows[keep] * len(d) + cols[keep], kind="stable")]  # row-major, as a dense matrix is read
    return rows[keep], cols[keep], cost[keep]


def to_dense(n: int, m: int, rows: np.ndarray, cols: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """The (n, m) matrix of sparse entries, 1 elsewhere (the cost of a pair that cannot match)."""
    dense = np.ones((n, m))
    dense[rows, cols] = cost
    return dense


def lost_buffers(
    tracks_xywh: np.ndarray, lost: np.ndarray, iou_buffer: float, iou_buffer_lost: float, reach: float = 0.0
) -> np.ndarray:
    """Per-track buffer (N,): ``iou_buffer`` for tracked tracks; for lost ones ``iou_buffer_lost``, bounded by spacing.

    Dense swarms: a lost track's large recovery buffer reaches the neighbouring UAVs, so it is re-found on
    the wrong one. With ``reach > 0`` each lost track's buffer is bounded by the distance ``d`` to the nearest other
    track of the pool (their predicted centres). Two boxes of side ``s = sqrt(w h)`` buffered by ``b`` overlap up to a
    centre distance ``(1 + 2 b) s``, so the bound

        ``b_lost = min(iou_buffer_lost, max(iou_buffer, (reach * d / s - 1) / 2))``

    lets the buffered lost box reach ``reach`` of the way to its nearest neighbour (``reach = 1``: a detection at the
    neighbour's centre just stops overlapping) and never below the tracked tracks' buffer. A lone lost track keeps the
    full ``iou_buffer_lost``. ``reach = 0`` switches the bound off (today's behaviour).
    """
    buffer = np.where(lost, iou_buffer_lost, iou_buffer)
    if reach <= 0 or len(lost) < 2 or not lost.any():
        return buffer
    lost_idx = np.flatnonzero(lost)
    size = np.sqrt(np.maximum(tracks_xywh[lost_idx, 2] * tracks_xywh[lost_idx, 3], 1e-12))
    bound = (reach * nearest_other(tracks_xywh[:, :2], lost_idx) / size - 1.0) / 2.0
    buffer[lost_idx] = np.minimum(iou_buffer_lost, np.maximum(iou_buffer, bound))
    return buffer


def nearest_other(centres: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Distance from each of the points ``centres[idx]`` to the nearest other point of ``centres`` (N, 2); (len(idx),).

    Dense distances for small pools; from ``NEAREST_TREE_MIN_PAIRS`` pairs on (swarm scale) a k-d tree's two nearest
    points, of which the one that is not the point itself (another point at the same place is at distance 0 either
    way).
    """
    if len(idx) * len(centres) < NEAREST_TREE_MIN_PAIRS:
        x, y = centres.T
        dx, dy = x[idx, None] - x, y[idx, None] - y  # (L, N) each
        square = dx * dx
        square += dy * dy  # the two-term sum of np.linalg.norm's, so the same distances
        square[np.arange(len(idx)), idx] = np.inf  # not its own neighbour
        return np.sqrt(square.min(axis=1))  # the square root keeps the order: the root of the least is the least
    from scipy.spatial import cKDTree

    dist, nearest = cKDTree(centres).query(centres[idx], k=2)
    return np.where(nearest[:, 0] == idx, dist[:, 1], dist[:, 0])


def _pool_terms(tracks, tracks_xywh, metric, iou_buffer, iou_buffer_lost, tracked_state, lost_buffer_reach,
                lost=None):
    """Lost mask (N,), per-track buffer (N,) and the covariances (``maha`` only) of a pool of track objects.

    ``lost``: the mask when the caller has it (the tracks whose ``state`` is not ``tracked_state``).
    """
    if lost is None:
        lost = np.fromiter((t.state != tracked_state for t in tracks), bool, len(tracks))
    buffer = lost_buffers(tracks_xywh, lost, iou_buffer, iou_buffer_lost, lost_buffer_reach)
    cov = np.asarray([t.covariance for t in tracks]) if metric == "maha" else None
    return lost, buffer, cov


def pool_cost(
    tracks: Sequence[Any],
    tracks_xywh: np.ndarray,
    dets_xywh: np.ndarray,
    metric: str,
    iou_buffer: float,
    iou_buffer_lost: float,
    gate: float,
    tracked_state: Any,
    lost_buffer_reach: float = 0.0,
    lost: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`match_cost` for a pool of track objects (any library's, with ``state`` and ``covariance``).

    Tracks whose ``state`` is not ``tracked_state`` (lost ones, being recovered) use ``iou_buffer_lost``, the others
    ``iou_buffer``, bounded by the spacing to the nearest other track when ``lost_buffer_reach > 0``
    (:func:`lost_buffers`); the Mahalanobis gate reads each track's (8, 8) ``covariance``. The caller supplies the
    boxes (N, 4) and (M, 4) ``xc, yc, w, h``, since each library stores them differently, and may supply the (N,)
    ``lost`` mask of those tracks when it has it.
    """
    _, buffer, cov = _pool_terms(tracks, tracks_xywh, metric, iou_buffer, iou_buffer_lost, tracked_state,
                                 lost_buffer_reach, lost)
    return match_cost(metric, tracks_xywh, dets_xywh, buffer, gate, cov)


def sparse_pool_cost(
    tracks: Sequence[Any],
    tracks_xywh: np.ndarray,
    dets_xywh: np.ndarray,
    metric: str,
    iou_buffer: float,
    iou_buffer_lost: float,
    gate: float,
    tracked_state: Any,
    lost_buffer_reach: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`pool_cost` as sparse entries (:func:`sparse_match_cost`): ``(rows, cols, cost, lost)``."""
    lost, buffer, cov = _pool_terms(tracks, tracks_xywh, metric, iou_buffer, iou_buffer_lost, tracked_state,
                                    lost_buffer_reach)
    return (*sparse_match_cost(metric, tracks_xywh, dets_xywh, buffer, gate, cov), lost)


def fuse_score_entries(cost: np.ndarray, scores: np.ndarray) -> np.ndarray:
    """Score fusion ``1 - (1 - c) s`` of sparse entries, the same arithmetic as both libraries' ``fuse_score``."""
    return 1 - (1 - cost) * scores


def linear_assignment(cost: np.ndarray, thresh: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-cost assignment of rows to columns where only pairs costing at most ``thresh`` may match.

    Returns ``(matches (K, 2) [row, col], unmatched rows, unmatched cols)``, as Ultralytics' and BoxMOT's
    ``linear_assignment`` (the same solver: ``lap.lapjv`` with ``extend_cost`` and ``cost_limit=thresh``).
    """
    import lap

    n, m = cost.shape
    if n == 0 or m == 0:
        return np.empty((0, 2), dtype=int), np.arange(n), np.arange(m)
    _, x, y = lap.lapjv(cost, extend_cost=True, cost_limit=thresh)
    rows = (x >= 0).nonzero()[0]
    matches = np.empty((len(rows), 2), dtype=int)
    matches[:, 0] = rows
    matches[:, 1] = x[rows]
    return matches, (x < 0).nonzero()[0], (y < 0).nonzero()[0]


def sparse_assignment(
    n: int, m: int, rows: np.ndarray, cols: np.ndarray, cost: np.ndarray, thresh: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`linear_assignment` of a sparse cost (entries ``rows, cols, cost``; every other pair cannot match).

    Only entries at most ``thresh`` can match (``lap.lapjv`` with ``cost_limit`` never prefers a dearer pair to
    leaving both unmatched). An entry alone in its row and its column (a track with one candidate that no other
    track wants: most pairs of a sparse swarm) is a match; the other entries form whole connected components, which
    share no row or column with those, so one :func:`linear_assignment` on the dense block of their rows and columns
    solves them all. Returns ``(matches (K, 2) in increasing row order, unmatched rows, unmatched cols)``.
    """
    keep = cost <= thresh
    rows, cols, cost = rows[keep], cols[keep], cost[keep]
    if len(rows) == 0:
        return np.empty((0, 2), dtype=int), np.arange(n), np.arange(m)
    alone = (np.bincount(rows, minlength=n)[rows] == 1) & (np.bincount(cols, minlength=m)[cols] == 1)
    found = [np.column_stack([rows[alone], cols[alone]])]
    if not alone.all():
        rest = ~alone
        r, ri = np.unique(rows[rest], return_inverse=True)
        c, ci = np.unique(cols[rest], return_inverse=True)
        block = np.full((len(r), len(c)), thresh + 1.0)  # pairs without an entry: above the limit
        block[ri, ci] = cost[rest]
        pairs, _, _ = linear_assignment(block, thresh)
        found.append(np.column_stack([r[pairs[:, 0]], c[pairs[:, 1]]]))
    return _with_unmatched(n, m, np.vstack(found).astype(int))


def _with_unmatched(n: int, m: int, matches: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(matches in increasing row order, unmatched rows, unmatched cols)`` of an (n, m) assignment."""
    matches = matches[np.argsort(matches[:, 0], kind="stable")]
    matched_rows, matched_cols = np.zeros(n, bool), np.zeros(m, bool)
    matched_rows[matches[:, 0]], matched_cols[matches[:, 1]] = True, True
    return matches, np.flatnonzero(~matched_rows), np.flatnonzero(~matched_cols)


def cascade_assignment(
    n: int, m: int, rows: np.ndarray, cols: np.ndarray, cost: np.ndarray, lost: np.ndarray, thresh: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tracked tracks first, then lost tracks on the detections left (a two-level matching cascade, as DeepSORT's).

    Dense swarms: in one joint assignment a lost track, with its large recovery buffer, can win a
    neighbour's detection from the tracked track that follows it, and the neighbour then takes the lost track's
    detection (an identity swap). Matching the tracks seen last frame first gives each its own detection; lost tracks
    are recovered on what remains, still with their full buffer. The cost is sparse as in
    :func:`sparse_assignment` (:func:`dense_entries` turns a matrix into entries); ``lost`` (n,) bool. Returns
    :func:`sparse_assignment`'s triple.
    """
    first = ~lost[rows]
    tracked_matches, _, _ = sparse_assignment(n, m, rows[first], cols[first], cost[first], thresh)
    taken = np.zeros(m, bool)
    taken[tracked_matches[:, 1]] = True
    second = lost[rows] & ~taken[cols]
    lost_matches, _, _ = sparse_assignment(n, m, rows[second], cols[second], cost[second], thresh)
    return _with_unmatched(n, m, np.vstack([tracked_matches, lost_matches]))


def dense_entries(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A dense (N, M) cost as sparse entries ``(rows, cols, cost)`` of its pairs below 1 (row-major order)."""
    rows, cols = np.nonzero(cost < 1.0)
    return rows, cols, cost[rows, cols]


def gating_applies(n_tracks: int, n_dets: int, min_pairs: int, plain_iou: bool, match_thresh: float,
                   reid: bool) -> bool:
    """Whether a first stage scores only nearby pairs (large pools: the dense matrix grows with their product).

    It needs at least ``min_pairs`` (N x M) pairs, the configured cost (plain IoU keeps the stock stage), a threshold
    below 1 (a pair costing exactly 1 cannot match) and no ReID (whose appearance term is dense).
    """
    return n_tracks * n_dets >= max(min_pairs, 1) and not plain_iou and match_thresh < 1 and not reid


def first_stage_assignment(
    tracks: Sequence[Any],
    n_dets: int,
    keys: Any,
    tracked_state: Any,
    thresh: float,
    *,
    gated: bool,
    boxes: Any,
    dense_cost: Any,
    scores: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first association of a pool on its cost entries, shared by both integrations.

    ``keys`` carries the association keys as attributes (``match_metric``, ``iou_buffer``, ``iou_buffer_lost``,
    ``gate_thresh``, ``lost_buffer_reach``, ``lost_cascade``): the Ultralytics config or the BoxMOT tracker. With
    ``gated`` the cost is :func:`sparse_pool_cost` of ``boxes()`` (tracks (N, 4), detections (M, 4)), fused with the
    detection scores ``scores()`` (M,) unless ``scores`` is None; otherwise it is the library's dense matrix
    ``dense_cost()``. Matches are tracked-first (:func:`cascade_assignment`) with ``lost_cascade``, else joint
    (:func:`sparse_assignment`); returns their ``(matches, unmatched tracks, unmatched detections)``.
    """
    n = len(tracks)
    if gated:
        rows, cols, cost, lost = sparse_pool_cost(
            tracks, *boxes(), keys.match_metric, keys.iou_buffer, keys.iou_buffer_lost, keys.gate_thresh,
            tracked_state, keys.lost_buffer_reach,
        )
        if scores is not None:
            cost = fuse_score_entries(cost, scores()[cols])
    else:
        lost = np.fromiter((t.state != tracked_state for t in tracks), bool, n)
        rows, cols, cost = dense_entries(dense_cost())
    if keys.lost_cascade:
        return cascade_assignment(n, n_dets, rows, cols, cost, lost, thresh)
    return sparse_assignment(n, n_dets, rows, cols, cost, thresh)
