"""A seeded model of a tiny-target detector: turns a scene's ground truth into MOTChallenge detections.

The error processes, each parameterized by a field of :class:`~akkf_plugin.eval.profiles.DetectorModel`:

1. Recall falling with box area: ``p(A) = r_min + (r_max - r_min) * (1 - exp(-A / A_r))``.
2. Burst misses: a visible target enters a run of consecutive misses with probability ``burst_rate`` per frame;
   the run lasts ``U{burst_len}`` frames (occlusion, thermal crossover).
3. Jitter scaled to the box: centre ``+ N(0, (jitter_frac * sqrt(w h))^2)`` per axis, ``w, h * (1 + N(0, s^2))``.
4. Aspect-ratio anomalies: with probability ``aspect_rate`` the w or the h is stretched by ``U(aspect_scale)``.
5. Confidences: ordinary true detections ``N(conf_mean, conf_sd)`` clipped to [0.3, 1]; with probability
   ``low_conf_rate`` a true detection gets a low score ``U(low_conf_range)``.
6. Transient one-frame false positives: ``Poisson(fp_per_frame)`` per frame, uniform in the frame.
7. Flickering clutter hot spots: ``clutter_spots`` fixed points per scene, each firing with probability
   ``clutter_on_prob`` per frame, position noise ``N(0, clutter_jitter_px^2)``.

Boxes are clipped to the frame; boxes thinner than 1 px after clipping are dropped.
"""

from __future__ import annotations

import numpy as np

from .profiles import DetectorModel, SceneModel

__all__ = ("recall_curve", "simulate_detections")

SOURCE_FP = -1  # ``source`` value of a transient false positive
SOURCE_CLUTTER = -2  # ``source`` value of a clutter hot-spot detection


def recall_curve(area: np.ndarray, dm: DetectorModel) -> np.ndarray:
    """Detection probability of boxes of the given areas (px^2), outside bursts."""
    return dm.recall_min + (dm.recall_max - dm.recall_min) * (1.0 - np.exp(-np.asarray(area) / dm.recall_area_px2))


def _miss_mask(gt: np.ndarray, dm: DetectorModel, rng: np.random.Generator) -> np.ndarray:
    """(K,) bool: True where a ground-truth row is missed (recall curve or burst)."""
    miss = rng.random(len(gt)) > recall_curve(gt[:, 4] * gt[:, 5], dm)
    burst_start = rng.random(len(gt)) < dm.burst_rate
    burst_len = rng.integers(dm.burst_len[0], dm.burst_len[1] + 1, len(gt))
    for tid in np.unique(gt[:, 1]):
        idx = np.flatnonzero(gt[:, 1] == tid)  # rows of this target, in frame order
        frames = gt[idx, 0]
        until = -np.inf  # last frame of the running burst
        for j, f in zip(idx, frames, strict=True):
            if f <= until:
                miss[j] = True
            elif burst_start[j]:
                until = f + burst_len[j] - 1
                miss[j] = True
    return miss


def _true_detections(gt: np.ndarray, dm: DetectorModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Noisy boxes and scores of the detected ground-truth rows: ((D, 5) x, y, w, h, conf; (D,) gt row index)."""
    keep = np.flatnonzero(~_miss_mask(gt, dm, rng))
    g = gt[keep]
    n = len(g)
    w, h = g[:, 4].copy(), g[:, 5].copy()
    side = np.sqrt(w * h)
    cx = g[:, 2] + w / 2 + rng.normal(0.0, 1.0, n) * dm.jitter_frac * side
    cy = g[:, 3] + h / 2 + rng.normal(0.0, 1.0, n) * dm.jitter_frac * side
    w = w * np.maximum(0.2, 1 + rng.normal(0.0, dm.size_jitter_frac, n))
    h = h * np.maximum(0.2, 1 + rng.normal(0.0, dm.size_jitter_frac, n))
    anomaly = rng.random(n) < dm.aspect_rate
    stretch = rng.uniform(*dm.aspect_scale, n)
    on_w = rng.random(n) < 0.5
    w = np.where(anomaly & on_w, w * stretch, w)
    h = np.where(anomaly & ~on_w, h * stretch, h)
    conf = np.clip(rng.normal(dm.conf_mean, dm.conf_sd, n), 0.3, 1.0)
    low = rng.random(n) < dm.low_conf_rate
    conf = np.where(low, rng.uniform(*dm.low_conf_range, n), conf)
    return np.column_stack([cx - w / 2, cy - h / 2, w, h, conf]), keep


def _false_positives(frames: int, dm: DetectorModel, sm: SceneModel, rng: np.random.Generator) -> np.ndarray:
    """Transient FPs and clutter hot spots: (F, 7) frame, x, y, w, h, conf, source."""
    n_fp = rng.poisson(dm.fp_per_frame, frames)
    f_fp = np.repeat(np.arange(1, frames + 1), n_fp)
    side = rng.uniform(*sm.box_px, (len(f_fp), 2))
    xy = rng.uniform([0, 0], [sm.width, sm.height], (len(f_fp), 2)) - side / 2
    fp = np.column_stack([f_fp, xy, side, rng.uniform(*dm.fp_conf_range, len(f_fp)),
                          np.full(len(f_fp), SOURCE_FP)])
    spots = rng.uniform([0, 0], [sm.width, sm.height], (dm.clutter_spots, 2))
    spot_side = rng.uniform(*sm.box_px, (dm.clutter_spots, 2))
    fires = rng.random((frames, dm.clutter_spots)) < dm.clutter_on_prob
    f_idx, s_idx = np.nonzero(fires)
    c_xy = spots[s_idx] + rng.normal(0.0, dm.clutter_jitter_px, (len(s_idx), 2)) - spot_side[s_idx] / 2
    clutter = np.column_stack([f_idx + 1, c_xy, spot_side[s_idx], rng.uniform(*dm.clutter_conf_range, len(s_idx)),
                               np.full(len(s_idx), SOURCE_CLUTTER)])
    return np.vstack([fp, clutter])


def simulate_detections(gt: np.ndarray, dm: DetectorModel, sm: SceneModel,
                        rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Detections of one scene.

    Args:
        gt: (K, >=6) ground truth ``frame, id, x, y, w, h, ...`` (1-based frames, top-left px), sorted by frame.
        dm: Detector model parameters.
        sm: Scene parameters (frame size, length, FP box sizes).
        rng: The scene's detector random generator.

    Returns:
        ``dets``: (D, 10) MOTChallenge rows ``frame, -1, x, y, w, h, conf, -1, -1, -1`` sorted by frame;
        ``source``: (D,) int, the gt row index of a true detection, ``-1`` for a transient FP, ``-2`` for clutter.
    """
    boxes, keep = _true_detections(gt, dm, rng)
    true = np.column_stack([gt[keep, 0], boxes, keep])
    allrows = np.vstack([true, _false_positives(sm.n_frames, dm, sm, rng)])
    x1 = np.clip(allrows[:, 1], 0, sm.width)
    y1 = np.clip(allrows[:, 2], 0, sm.height)
    x2 = np.clip(allrows[:, 1] + allrows[:, 3], 0, sm.width)
    y2 = np.clip(allrows[:, 2] + allrows[:, 4], 0, sm.height)
    ok = (x2 - x1 >= 1) & (y2 - y1 >= 1)
    order = np.argsort(allrows[ok, 0], kind="stable")
    a = allrows[ok][order]
    n = len(a)
    dets = np.column_stack([a[:, 0], -np.ones(n), x1[ok][order], y1[ok][order], (x2 - x1)[ok][order],
                            (y2 - y1)[ok][order], a[:, 5], -np.ones((n, 3))])
    return dets, a[:, 6].astype(int)
