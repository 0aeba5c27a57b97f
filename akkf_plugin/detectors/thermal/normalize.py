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

__all__ = ("FrameNormalizer", "block_levels", "to_gray")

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
        self.quantum = 0.0  # one input grey level on the normalised scale (integer frames; 0 for float ones)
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
            self.quantum = self.scale if np.asarray(frame).dtype.kind in "ui" else 0.0
        # one OpenCV pass for (gray - lo) * scale
        return cv2.addWeighted(gray, self.scale, gray, 0.0, -self.lo * self.scale, dtype=cv2.CV_32F)


def block_levels(image: np.ndarray, tile: int, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """Robust level and spread of a (H, W) float32 image per ``tile`` x ``tile`` block (every 2nd pixel).

    Returns ``(median, 1.4826 * MAD + floor)``, each (ceil(H / tile), ceil(W / tile)): the median the smallest and the
    spread the largest over the 3x3 neighbouring blocks (a target that fills a block raises neither the level nor,
    through MAD, the noise it is judged against); blocks past the frame's edge repeat its last rows and columns.
    ``tile`` must be even.
    """
    h, w = image.shape
    th, tw = -(-h // tile), -(-w // tile)
    sub = image[::2, ::2]
    pad_h, pad_w = th * tile // 2 - sub.shape[0], tw * tile // 2 - sub.shape[1]
    if pad_h or pad_w:
        sub = np.pad(sub, ((0, pad_h), (0, pad_w)), mode="edge")
    blocks = sub.reshape(th, tile // 2, tw, tile // 2).transpose(0, 2, 1, 3).reshape(th * tw, -1)
    if np.may_share_memory(blocks, image):  # the medians below reorder the blocks in place
        blocks = blocks.copy()
    med = _row_medians(blocks)
    np.abs(np.subtract(blocks, med[:, None], out=blocks), out=blocks)
    mad = _row_medians(blocks).reshape(th, tw)
    ones = np.ones((3, 3), np.uint8)
    return (cv2.erode(med.reshape(th, tw).astype(np.float32), ones),
            cv2.dilate((1.4826 * mad + floor).astype(np.float32), ones))


def _row_medians(a: np.ndarray) -> np.ndarray:
    """The median of each row of the 2-D float array ``a``, equal to ``np.median(a, axis=1)``; sorts ``a``'s rows.

    A full in-place sort: NumPy's vectorised sort of short float rows is about ten times as fast as ``partition``
    (0.09 against 1.1 ms for 1,280 rows of 64 on the development VM), with the same middle values.
    """
    k = a.shape[1] // 2
    a.sort(axis=1)
    if a.shape[1] % 2:
        return a[:, k].copy()
    return (a[:, k - 1] + a[:, k]) / a.dtype.type(2)
