"""Box extent calibration: from the hot blob a detector segments to the extent people label a drone with.

A thermal detector segments the warm core of a drone (body and motors); annotators draw the whole airframe, often 1.5-2
times larger. :class:`BoxCalibration` maps a blob box of size ``(w, h)`` about its centre to
``(a_w * w + b_w, a_h * h + b_h)``, an affine model per side fitted by least squares on matched (blob, label) pairs
(:func:`fit_box_calibration`); the packaged coefficients were fitted on the ``svanstrom_ir`` train videos by
``benchmarks/fit_box_calibration.py`` (docs/detectors.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ("BoxCalibration", "fit_box_calibration")


@dataclass(frozen=True)
class BoxCalibration:
    """``w' = a_w w + b_w``, ``h' = a_h h + b_h`` about the box centre (pixels); the identity is (1, 0, 1, 0)."""

    a_w: float = 1.0
    b_w: float = 0.0
    a_h: float = 1.0
    b_h: float = 0.0

    def __post_init__(self) -> None:
        if not (self.a_w > 0 and self.a_h > 0 and np.isfinite([self.b_w, self.b_h]).all()):
            raise ValueError(f"box calibration needs a_w, a_h > 0 and finite b_w, b_h; got {self}")

    def __call__(self, xyxy: np.ndarray) -> np.ndarray:
        """Calibrated (N, 4) ``x1, y1, x2, y2`` boxes (sizes floored at 1 px)."""
        xyxy = np.asarray(xyxy, np.float32).reshape(-1, 4)
        c = (xyxy[:, :2] + xyxy[:, 2:]) / 2
        wh = xyxy[:, 2:] - xyxy[:, :2]
        w = np.maximum(self.a_w * wh[:, 0] + self.b_w, 1.0)
        h = np.maximum(self.a_h * wh[:, 1] + self.b_h, 1.0)
        half = np.column_stack([w, h]) / 2
        return np.column_stack([c - half, c + half]).astype(np.float32)


def fit_box_calibration(blob_wh: np.ndarray, label_wh: np.ndarray) -> BoxCalibration:
    """Least-squares ``label = a * blob + b`` per side from (K, 2) blob and label sizes of matched pairs.

    Raises:
        ValueError: Fewer than 2 pairs, or shapes that differ.
    """
    blob_wh, label_wh = np.asarray(blob_wh, float), np.asarray(label_wh, float)
    if blob_wh.shape != label_wh.shape or blob_wh.ndim != 2 or blob_wh.shape[1] != 2 or len(blob_wh) < 2:
        raise ValueError(f"need two (K >= 2, 2) arrays of sizes; got {blob_wh.shape} and {label_wh.shape}")
    coef = []
    for i in range(2):
        design = np.column_stack([blob_wh[:, i], np.ones(len(blob_wh))])
        (a, b), *_ = np.linalg.lstsq(design, label_wh[:, i], rcond=None)
        coef += [float(a), float(b)]
    return BoxCalibration(*coef)
