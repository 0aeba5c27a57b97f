"""Box extent calibration: from the hot blob a detector segments to the extent people label a drone with.

A thermal detector segments the warm core of a drone (body and motors); annotators draw the whole airframe, often 1.5-2
times larger, and their boxes sit about 1 px right of and below the blob's centre. :class:`BoxCalibration` maps a blob
box of centre ``(cx, cy)`` and size ``(w, h)`` to centre ``(cx + d_x, cy + d_y)`` and size
``(a_w * w + b_w, a_h * h + b_h)``: an affine model per side fitted by least squares and the mean centre offset, on
matched (blob, label) pairs (:func:`fit_box_calibration`); the packaged coefficients were fitted on the
``svanstrom_ir`` train videos by ``benchmarks/fit_thermal_detector.py`` (docs/detectors.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ("BoxCalibration", "fit_box_calibration")


@dataclass(frozen=True)
class BoxCalibration:
    """``w' = a_w w + b_w``, ``h' = a_h h + b_h``, centre moved by ``(d_x, d_y)`` (pixels); identity (1, 0, 1, 0)."""

    a_w: float = 1.0
    b_w: float = 0.0
    a_h: float = 1.0
    b_h: float = 0.0
    d_x: float = 0.0
    d_y: float = 0.0

    def __post_init__(self) -> None:
        if not (self.a_w > 0 and self.a_h > 0 and np.isfinite([self.b_w, self.b_h, self.d_x, self.d_y]).all()):
            raise ValueError(f"box calibration needs a_w, a_h > 0 and finite b_w, b_h; got {self}")

    def __call__(self, xyxy: np.ndarray) -> np.ndarray:
        """Calibrated (N, 4) ``x1, y1, x2, y2`` boxes (sizes floored at 1 px)."""
        xyxy = np.asarray(xyxy, np.float32).reshape(-1, 4)
        c = (xyxy[:, :2] + xyxy[:, 2:]) / 2 + np.float32([self.d_x, self.d_y])
        wh = xyxy[:, 2:] - xyxy[:, :2]
        w = np.maximum(self.a_w * wh[:, 0] + self.b_w, 1.0)
        h = np.maximum(self.a_h * wh[:, 1] + self.b_h, 1.0)
        half = np.column_stack([w, h]) / 2
        return np.column_stack([c - half, c + half]).astype(np.float32)


def fit_box_calibration(blob_xyxy: np.ndarray, label_xyxy: np.ndarray) -> BoxCalibration:
    """Least-squares ``label side = a * blob side + b`` per side, and the mean centre offset, from matched pairs.

    Args:
        blob_xyxy: (K, 4) ``x1, y1, x2, y2`` blob boxes.
        label_xyxy: (K, 4) the labelled boxes they match.

    Raises:
        ValueError: Fewer than 2 pairs, or shapes that differ.
    """
    blob, label = np.asarray(blob_xyxy, float), np.asarray(label_xyxy, float)
    if blob.shape != label.shape or blob.ndim != 2 or blob.shape[1] != 4 or len(blob) < 2:
        raise ValueError(f"need two (K >= 2, 4) xyxy arrays; got {blob.shape} and {label.shape}")
    blob_wh, label_wh = blob[:, 2:] - blob[:, :2], label[:, 2:] - label[:, :2]
    offset = ((label[:, :2] + label[:, 2:]) - (blob[:, :2] + blob[:, 2:])).mean(0) / 2
    coef = []
    for i in range(2):
        design = np.column_stack([blob_wh[:, i], np.ones(len(blob_wh))])
        (a, b), *_ = np.linalg.lstsq(design, label_wh[:, i], rcond=None)
        coef += [float(a), float(b)]
    return BoxCalibration(*coef, float(offset[0]), float(offset[1]))
