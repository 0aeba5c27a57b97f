"""Frames of any thermal camera (uint8 or uint16, grey or BGR) as float32 grey on one stable scale per stream.

Radiometric cameras write 16-bit counts that use a narrow band of the range (e.g. 7,000-8,500 of 65,535); an 8-bit
stream spans 0-255. :class:`FrameNormalizer` maps both to about 0-255 with one affine map ``(g - lo) * s`` fixed on
the first frame of a stream from robust percentiles (so the scale never flickers frame to frame as an automatic gain
would), and every later threshold of the detector is in units of robust noise sigma. Any positive affine rescaling of
a stream (``uint16 = 257 * uint8 + c``) therefore gives the same normalised frames and the same detections.
"""

from __future__ import annotations

import warnings

import cv2
import numpy as np

__all__ = ("FrameNormalizer", "to_gray")

SUPPORTED_DTYPES = (np.uint8, np.uint16, np.float32, np.float64)


def to_gray(frame: np.ndarray) -> np.ndarray:
    """(H, W) float32 grey from a (H, W), (H, W, 1) or (H, W, 3) BGR frame of uint8, uint16 or float.

    Raises:
        ValueError: Wrong shape or dtype, or a float frame with NaN / inf values.
    """
    frame = np.asarray(frame)
    if frame.dtype.type not in SUPPORTED_DTYPES:
        raise ValueError(f"a frame must be uint8, uint16 or float; got {frame.dtype}")
    if frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[..., 0]
    if frame.ndim == 3 and frame.shape[2] == 3:
        if frame.dtype == np.float64:
            frame = frame.astype(np.float32)
        frame = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    elif frame.ndim != 2:
        raise ValueError(f"a frame must be (H, W), (H, W, 1) or (H, W, 3); got shape {frame.shape}")
    gray = frame.astype(np.float32, copy=False)
    if gray.dtype.kind == "f" and frame.dtype.kind == "f" and not np.isfinite(gray).all():
        raise ValueError("a float frame must not hold NaN or inf values")
    return gray


class FrameNormalizer:
    """Per-stream affine map of grey levels to about 0-255, fixed on the first frame (and again after a reset).

    ``lo, hi`` are the ``percentiles`` of the first frame (every ``stride``-th pixel); ``s = 255 / (hi - lo)``. A frame
    of another size than the previous one starts a new stream: the map is fitted again and :attr:`size_changed` is
    True for that frame, so the owner can reset its models (with a warning).
    """

    def __init__(self, percentiles: tuple[float, float] = (0.5, 99.5), stride: int = 4) -> None:
        self.percentiles, self.stride = percentiles, stride
        self.lo = 0.0
        self.scale = 1.0
        self.shape: tuple[int, int] | None = None
        self.size_changed = False

    def reset(self) -> None:
        """Forget the map; the next frame fits a new one."""
        self.shape = None

    def __call__(self, frame: np.ndarray) -> np.ndarray:
        """Normalised (H, W) float32 grey of one frame."""
        gray = to_gray(frame)
        self.size_changed = self.shape is not None and gray.shape != self.shape
        if self.size_changed:
            warnings.warn(f"frame size changed from {self.shape[::-1]} to {gray.shape[::-1]} (W, H) mid-stream; "
                          "the detector's background and intensity models start again", stacklevel=3)
        if self.shape is None or self.size_changed:
            lo, hi = np.percentile(gray[:: self.stride, :: self.stride], self.percentiles)
            self.lo = float(lo)
            self.scale = 255.0 / float(hi - lo) if hi > lo else 1.0
            self.shape = gray.shape
        # one OpenCV pass for (gray - lo) * scale
        return cv2.addWeighted(gray, self.scale, gray, 0.0, -self.lo * self.scale, dtype=cv2.CV_32F)
