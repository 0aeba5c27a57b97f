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

__all__ = ("MATCH_METRICS", "buffered_iou", "centre_gate_cost", "mahalanobis_gate_cost", "match_cost", "pool_cost")

MATCH_METRICS = ("iou", "centre", "maha")
STD_WEIGHT_POSITION = 1.0 / 20  # BoT-SORT's measurement noise: std = w / 20, h / 20


def buffered_iou(tracks_xywh: np.ndarray, dets_xywh: np.ndarray, buffer: np.ndarray | float = 0.0) -> np.ndarray:
    """IoU of buffered boxes, (N, M), for (N, 4) and (M, 4) centre boxes ``xc, yc, w, h``.

    Both boxes of a pair are enlarged by the same buffer fraction ``b`` (C-BIoU): the track's, a scalar or one value
    per track (N,), so a lost track can use a larger buffer. ``b = 0`` is plain IoU. A buffered box has sides
    ``g w, g h`` with ``g = 1 + 2 b`` (so its area is ``g^2 w h``).
    """
    t = np.asarray(tracks_xywh, dtype=np.float64).reshape(-1, 4)
    d = np.asarray(dets_xywh, dtype=np.float64).reshape(-1, 4)
    half = 0.5 + np.reshape(buffer, (-1, 1, 1))  # (N, 1, 1) or (1, 1, 1): half of the buffered side, per unit side
    t_half = t[:, None, 2:4] * half  # (N, 1, 2)
    d_half = d[None, :, 2:4] * half  # (N or 1, M, 2)
    overlap = np.minimum(t[:, None, :2] + t_half, d[None, :, :2] + d_half)
    overlap -= np.maximum(t[:, None, :2] - t_half, d[None, :, :2] - d_half)
    np.maximum(overlap, 0.0, out=overlap)
    inter = overlap[..., 0] * overlap[..., 1]
    union = 4.0 * (t_half[..., 0] * t_half[..., 1] + d_half[..., 0] * d_half[..., 1]) - inter
    return inter / np.maximum(union, 1e-12)


def centre_gate_cost(tracks_xywh: np.ndarray, dets_xywh: np.ndarray, gate: float) -> np.ndarray:
    """``d / (gate * sqrt(w h))``: centre distance in units of the track's box size, divided by ``gate``; (N, M)."""
    d = np.linalg.norm(tracks_xywh[:, None, :2] - dets_xywh[None, :, :2], axis=2)
    size = np.sqrt(np.maximum(tracks_xywh[:, 2] * tracks_xywh[:, 3], 1e-12))
    return d / (gate * size[:, None])


def mahalanobis_gate_cost(
    tracks_xywh: np.ndarray, tracks_cov: np.ndarray, dets_xywh: np.ndarray, gate: float
) -> np.ndarray:
    """Squared Mahalanobis centre distance over ``gate`` (e.g. 5.99, chi^2(2) at 0.95); (N, M).

    ``S = P[:2, :2] + diag((w/20)^2, (h/20)^2)`` per track from its state covariance (N, 8, 8); the 2x2 inverse is
    written out, so the whole matrix is one vectorized expression.
    """
    r = np.square(STD_WEIGHT_POSITION * tracks_xywh[:, 2:4])
    sxx = tracks_cov[:, 0, 0] + r[:, 0]
    syy = tracks_cov[:, 1, 1] + r[:, 1]
    sxy = tracks_cov[:, 0, 1]
    det = np.maximum(sxx * syy - sxy * sxy, 1e-12)
    dx = dets_xywh[None, :, 0] - tracks_xywh[:, None, 0]
    dy = dets_xywh[None, :, 1] - tracks_xywh[:, None, 1]
    d2 = (syy[:, None] * dx * dx - 2 * sxy[:, None] * dx * dy + sxx[:, None] * dy * dy) / det[:, None]
    return d2 / gate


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
    cost = 1.0 - buffered_iou(tracks_xywh, dets_xywh, buffer)
    if metric == "iou":
        return cost  # already in [0, 1]
    if metric == "centre":
        cost = np.minimum(cost, centre_gate_cost(tracks_xywh, dets_xywh, gate))
    elif metric == "maha":
        if tracks_cov is None:
            raise ValueError("match_metric 'maha' needs the tracks' state covariances")
        cost = np.minimum(cost, mahalanobis_gate_cost(tracks_xywh, tracks_cov, dets_xywh, gate))
    else:
        raise ValueError(f"unknown match_metric {metric!r}; expected one of {MATCH_METRICS}")
    return cost  # min(1 - BIoU in [0, 1], gate cost >= 0): in [0, 1]


def pool_cost(
    tracks: Sequence[Any],
    tracks_xywh: np.ndarray,
    dets_xywh: np.ndarray,
    metric: str,
    iou_buffer: float,
    iou_buffer_lost: float,
    gate: float,
    tracked_state: Any,
) -> np.ndarray:
    """:func:`match_cost` for a pool of track objects (any library's, with ``state`` and ``covariance``).

    Tracks whose ``state`` is not ``tracked_state`` (lost ones, being recovered) use ``iou_buffer_lost``, the others
    ``iou_buffer``; the Mahalanobis gate reads each track's (8, 8) ``covariance``. The caller supplies the boxes
    (N, 4) and (M, 4) ``xc, yc, w, h``, since each library stores them differently.
    """
    lost = np.fromiter((t.state != tracked_state for t in tracks), bool, len(tracks))
    buffer = np.where(lost, iou_buffer_lost, iou_buffer)
    cov = np.asarray([t.covariance for t in tracks]) if metric == "maha" else None
    return match_cost(metric, tracks_xywh, dets_xywh, buffer, gate, cov)
