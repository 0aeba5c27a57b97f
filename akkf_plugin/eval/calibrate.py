"""Fit the thermal detector's box calibration to a dataset's labels: each dataset labels its drones its own way.

The thermal detector segments a drone's warm core; how far a label reaches beyond it (a tight box on the airframe, a
loose hand-drawn one, a tracker's output taken as ground truth) is the labelling's choice, and the labels are the
truth a user is scored against. :func:`fit_calibration` runs the detector over labelled videos (``<seq>/gt/gt.txt``
with ``<seq>/<seq>.mp4`` or ``<seq>/img1/``, :mod:`.video`), pairs each label with the detector's blob inside it, and
fits :class:`~akkf_plugin.detectors.thermal.BoxCalibration` (``label side = a * blob side + b`` per side, the
median centre offset) for the most overlap between boxes and labels (:func:`fit_overlap`). A pair
counts when exactly one label holds the blob's centre and the blob is the label's strongest one (in a dense swarm a
blob that could be either of two drones is no size sample), and the side ratio label / blob is in [0.25, 4] (a blob
merged with clutter is none either).

``akkf calibrate DATA --out cal.json`` writes the result as a detector config (:mod:`~akkf_plugin.detectors.thermal.
presets`) that ``akkf track``, ``akkf eval`` (``--detector-args cal.json``) and ``ThermalDetector.from_config`` read.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ("CALIBRATION_KEYS", "box_pairs", "fit_calibration", "fit_overlap")

CALIBRATION_KEYS = ("a_w", "b_w", "a_h", "b_h", "d_x", "d_y")


def box_pairs(seq_dir: str | Path, classes: Sequence[int] | None = (1,), params: dict | None = None,
              max_frames: int | None = None) -> np.ndarray:
    """(K, 8) ``blob x1 y1 x2 y2, label x1 y1 x2 y2`` pairs of one labelled sequence (see the module docstring).

    Args:
        seq_dir: A labelled sequence folder.
        classes: Label classes used (column 8 of gt.txt); None: all.
        params: Thermal detector keyword arguments (the blobs of that detector setting are fitted).
        max_frames: Read at most this many frames.
    """
    from ..detectors.thermal import ThermalDetector
    from .video import read_frames, read_gt

    gt = read_gt(seq_dir, classes)
    det = ThermalDetector.from_kwargs(**dict(params or {}))
    out = [np.zeros((0, 8))]
    for f, frame in enumerate(read_frames(seq_dir), 1):
        if max_frames is not None and f > max_frames:
            break
        c = det.candidates(frame)
        g = gt[gt[:, 0] == f]
        if not len(g) or not len(c["xyxy"]):
            continue
        lab = np.column_stack([g[:, 2], g[:, 3], g[:, 2] + g[:, 4], g[:, 3] + g[:, 5]])
        centre = (c["xyxy"][:, :2] + c["xyxy"][:, 2:]) / 2
        inside = ((centre[:, None, 0] >= lab[None, :, 0]) & (centre[:, None, 0] <= lab[None, :, 2])
                  & (centre[:, None, 1] >= lab[None, :, 1]) & (centre[:, None, 1] <= lab[None, :, 3]))
        single = inside.sum(1) == 1  # the blob's centre lies in exactly one label
        for j in range(len(lab)):
            own = np.flatnonzero(inside[:, j] & single)
            if len(own):
                best = own[np.argmax(c["snr"][own])]
                out.append(np.concatenate([c["xyxy"][best], lab[j]])[None])
    return np.concatenate(out)


def fit_overlap(blob_xyxy: np.ndarray, label_xyxy: np.ndarray, slopes: np.ndarray | None = None,
                offsets: np.ndarray | None = None):
    """The :class:`BoxCalibration` whose boxes overlap their labels most, side by side, from matched pairs.

    Per side, ``(a, b)`` on a grid (``slopes`` x ``offsets`` px) maximising the mean 1-D overlap ``min(L, P) / max(L,
    P)`` of label side ``L`` and calibrated side ``P = a * blob side + b`` (the IoU of two centred intervals; the
    product over the sides is the boxes' IoU); the centre offset is the median. Least squares (:func:`fit_box_
    calibration`) fits the mean side instead and, with noisy blob sides, flattens the slope (regression dilution).
    """
    from ..detectors.thermal import BoxCalibration

    blob, label = np.asarray(blob_xyxy, float), np.asarray(label_xyxy, float)
    slopes = np.round(np.arange(0.25, 3.0001, 0.025), 4) if slopes is None else slopes
    offsets = np.round(np.arange(-4.0, 12.0001, 0.25), 4) if offsets is None else offsets
    coef = []
    for i in range(2):
        b_side = blob[:, 2 + i] - blob[:, i]
        l_side = label[:, 2 + i] - label[:, i]
        overlap = np.empty((len(slopes), len(offsets)))
        for j, a in enumerate(slopes):  # (one slope at a time: offsets x pairs)
            pred = np.maximum(a * b_side + offsets[:, None], 1.0)
            overlap[j] = (np.minimum(pred, l_side) / np.maximum(pred, l_side)).mean(-1)
        a, b = np.unravel_index(np.argmax(overlap), overlap.shape)
        coef += [float(slopes[a]), float(offsets[b])]
    centre = (label[:, :2] + label[:, 2:] - blob[:, :2] - blob[:, 2:]) / 2
    d_x, d_y = np.median(centre, 0)
    return BoxCalibration(*coef, float(d_x), float(d_y))


def _pairs_job(job: tuple) -> np.ndarray:
    return box_pairs(*job)


def fit_calibration(data_dir: str | Path, classes: Sequence[int] | None = (1,), params: dict | None = None,
                    workers: int = 1, max_frames: int | None = None) -> dict[str, Any]:
    """Fit the box calibration on every labelled video of ``data_dir``.

    Args:
        data_dir: A folder of labelled sequences.
        classes: Label classes used; None: all.
        params: Other thermal detector keyword arguments, kept in the result (a complete detector config).
        workers: Processes (one sequence each).
        max_frames: Frames read per sequence (None: all).

    Returns:
        ``{"args": params with the fitted a_w, b_w, a_h, b_h, d_x, d_y, "about": {...}}``: the pairs used, the
        median label / blob and label / calibrated-box side ratios, the data folder.

    Raises:
        ValueError: Fewer than 10 usable pairs (too few labels, or the detector finds no blob inside them).
    """
    from ..detectors.thermal import BoxCalibration
    from .video import find_labelled_videos

    params = {k: v for k, v in dict(params or {}).items() if k not in CALIBRATION_KEYS}
    seqs = find_labelled_videos(data_dir)
    jobs = [(seq, classes, params, max_frames) for seq in seqs]
    if workers <= 1 or len(jobs) == 1:
        parts = [_pairs_job(j) for j in jobs]
    else:
        with ProcessPoolExecutor(min(workers, len(jobs))) as pool:
            parts = list(pool.map(_pairs_job, jobs))
    pairs = np.concatenate(parts)
    blob, label = pairs[:, :4], pairs[:, 4:]
    ratio = (label[:, 2:] - label[:, :2]) / np.maximum(blob[:, 2:] - blob[:, :2], 1.0)
    ok = ((ratio >= 0.25) & (ratio <= 4)).all(1)
    if ok.sum() < 10:
        raise ValueError(f"only {int(ok.sum())} blob-label pairs in {data_dir} (need 10): too few labels, or the "
                         "detector finds no blob inside them")
    cal = fit_overlap(blob[ok], label[ok])
    keep = ok
    fitted = {k: round(float(getattr(cal, k)), 4) for k in CALIBRATION_KEYS}
    BoxCalibration(**fitted)  # validates (a_w, a_h > 0)
    boxes = cal(blob[keep])
    label_wh = label[keep, 2:] - label[keep, :2]
    about = {"fitted_by": "akkf calibrate", "data": str(data_dir), "sequences": len(seqs), "pairs": int(keep.sum()),
             "median_label_over_blob": [round(float(v), 3) for v in np.median(ratio[keep], 0)],
             "median_label_over_box": [round(float(v), 3) for v in
                                       np.median(label_wh / np.maximum(boxes[:, 2:] - boxes[:, :2], 1e-6), 0)]}
    return {"args": {**params, **fitted}, "about": about}
