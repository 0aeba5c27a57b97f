"""Global camera motion between consecutive thermal frames: a sub-pixel translation by phase correlation.

A pan/tilt platform moves the whole scene by nearly one translation per frame; the tiny targets cover too few pixels
to bias it. The estimate runs on a ``downscale``-times smaller frame (speed) with a Hann window (no wrap-around
edges), ``(dx, dy) = phaseCorrelate(prev, cur)``, scaled back. An estimate whose correlation peak ``response`` is
below ``min_response`` (a flat or changed scene) or larger than ``max_shift`` is not trusted: the motion is then 0
and :attr:`reliable` is False.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ("PhaseCorrelationMotion",)


class PhaseCorrelationMotion:
    """``motion(frame) -> (dx, dy)``: the shift (px) that maps the previous frame onto this one (0 on the first)."""

    def __init__(self, downscale: int = 2, min_response: float = 0.05, max_shift: float = 40.0) -> None:
        if downscale < 1:
            raise ValueError(f"downscale must be >= 1, got {downscale}")
        self.downscale, self.min_response, self.max_shift = downscale, min_response, max_shift
        self._prev: np.ndarray | None = None
        self._window: np.ndarray | None = None
        self.reliable = True
        self.response = 1.0

    def reset(self) -> None:
        """Forget the previous frame."""
        self._prev = None

    def __call__(self, gray: np.ndarray) -> tuple[float, float]:
        """Shift of the (H, W) float32 frame against the previous one, in full-resolution pixels."""
        d = self.downscale
        small = gray if d == 1 else cv2.resize(gray, (gray.shape[1] // d, gray.shape[0] // d),
                                               interpolation=cv2.INTER_AREA)
        prev, self._prev = self._prev, small
        if prev is None or prev.shape != small.shape:
            self.reliable, self.response = True, 1.0
            return 0.0, 0.0
        if self._window is None or self._window.shape != small.shape:
            self._window = cv2.createHanningWindow(small.shape[::-1], cv2.CV_32F)
        (dx, dy), self.response = cv2.phaseCorrelate(prev, small, self._window)
        dx, dy = dx * d, dy * d
        self.reliable = self.response >= self.min_response and max(abs(dx), abs(dy)) <= self.max_shift
        return (float(dx), float(dy)) if self.reliable else (0.0, 0.0)
