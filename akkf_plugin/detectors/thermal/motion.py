"""Global camera motion between consecutive thermal frames: a sub-pixel translation by phase correlation.

A pan/tilt platform moves the whole scene by nearly one translation per frame; the tiny targets cover too few pixels
to bias it. The estimate runs on a ``downscale``-times smaller frame (speed) with a Hann window (no wrap-around
edges), ``(dx, dy) = phaseCorrelate(prev, cur)``, scaled back. The window is a Tukey window (flat over the middle,
cosine tapers over the outer ``taper`` of each side), not a Hann window: a Hann window keeps only the middle of the
frame, where a lone drone over flat sky would then be all the correlation sees, and the shift of the drone would be
taken for the camera's; the horizon and tree lines near the frame edges must count. An estimate whose correlation
peak ``response`` is below ``min_response`` (a flat or changed scene) or larger than ``max_shift`` is not trusted:
the motion is then 0 and :attr:`reliable` is False.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ("PhaseCorrelationMotion",)


class PhaseCorrelationMotion:
    """``motion(frame) -> (dx, dy)``: the shift (px) that maps the previous frame onto this one (0 on the first)."""

    def __init__(self, downscale: int = 1, min_response: float = 0.05, max_shift: float = 40.0,
                 taper: float = 0.1) -> None:
        if downscale < 1:
            raise ValueError(f"downscale must be >= 1, got {downscale}")
        if not 0 < taper <= 0.5:
            raise ValueError(f"taper must be in (0, 0.5], got {taper}")
        self.downscale, self.min_response, self.max_shift, self.taper = downscale, min_response, max_shift, taper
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
            self._window = np.outer(_tukey(small.shape[0], self.taper), _tukey(small.shape[1], self.taper))
            self._window = self._window.astype(np.float32)
        (dx, dy), self.response = cv2.phaseCorrelate(prev, small, self._window)
        if max(abs(dx), abs(dy)) > 0.25:
            # the sub-pixel peak of phase correlation is biased toward whole pixels: refine once on the re-aligned
            # frame, where the residual shift is small and its estimate unbiased
            aligned = cv2.warpAffine(prev, np.float32([[1, 0, dx], [0, 1, dy]]), prev.shape[::-1],
                                     flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            (rx, ry), _ = cv2.phaseCorrelate(aligned, small, self._window)
            dx, dy = dx + rx, dy + ry
        dx, dy = dx * d, dy * d
        self.reliable = self.response >= self.min_response and max(abs(dx), abs(dy)) <= self.max_shift
        return (float(dx), float(dy)) if self.reliable else (0.0, 0.0)


def _tukey(n: int, taper: float) -> np.ndarray:
    """(n,) Tukey window: 1 in the middle, a half-cosine rise over ``taper * n`` samples at each end."""
    m = max(int(taper * n), 1)
    w = np.ones(n)
    ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(m) + 0.5) / m)
    w[:m], w[n - m:] = ramp, ramp[::-1]
    return w
