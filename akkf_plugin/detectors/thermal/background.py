"""A temporal background model registered to camera motion: what is static in the scene, as seen in this frame.

Per pixel, a running mean ``B`` and variance ``V`` of the normalised frames (a single-Gaussian background), warped by
each frame's camera shift before they are compared and updated, so static clutter stays registered while the camera
pans; pixels the pan brings into view take the current frame's values. The learning rate is ``a = max(rate, 1/t)``
(a plain running mean while the model fills); ``V`` is not learnt where the frame is foreground, so a target does not
raise the variance under itself.

The output is the motion z-score ``Z = (I - dilate(B)) / (sqrt(dilate(V)) + floor)``: a pixel must exceed the
brightest background of its 3x3 neighbourhood (cancelling the +-1 px residuals of registration along sharp edges),
in units of that neighbourhood's own temporal noise, so flickering clutter (tree lines under video compression) is
muted while a target over sky keeps its full contrast. A target that stops (hovers) fades into ``B``: its contrast
after ``t`` still frames is ``(1 - a)^t`` of the start (:meth:`RegisteredBackground.hold_frames`).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .motion import translate
from .scratch import FrameScratch

__all__ = ("DwellMap", "RegisteredBackground")


class RegisteredBackground:
    """Running mean and variance warped to the current view; ``update(gray, shift) -> Z`` (motion z-score)."""

    def __init__(self, rate: float = 0.02, floor: float = 1.0, fg_z: float = 4.0) -> None:
        if not 0 < rate < 1:
            raise ValueError(f"background rate must be in (0, 1), got {rate}")
        if floor <= 0:
            raise ValueError(f"background noise floor must be > 0, got {floor}")
        self.rate, self.floor, self.fg_z = rate, floor, fg_z
        self._bg: np.ndarray | None = None
        self._var: np.ndarray | None = None
        self._n = 0
        self._kernel = np.ones((3, 3), np.uint8)
        self._scratch = FrameScratch()  # Z and the update's intermediates, and the spare B and V a warp writes into

    def reset(self) -> None:
        """Forget the background."""
        self._bg, self._var, self._n = None, None, 0

    @staticmethod
    def hold_frames(rate: float, fraction: float) -> float:
        """Still frames after which a hovering target keeps ``fraction`` of its contrast: ``log f / log(1 - a)``."""
        return math.log(fraction) / math.log(1.0 - rate)

    def _warp(self, shift: tuple[float, float], gray: np.ndarray) -> None:
        """Move ``B`` and ``V`` by ``shift`` (dx, dy) px; the strips that come into view take the current frame."""
        dx, dy = shift
        if dx == 0.0 and dy == 0.0:
            return
        h, w = gray.shape
        ws = self._scratch
        # each warp writes into the arrays the one before left (no new frame-size arrays, scratch.py)
        bg = translate(self._bg, dx, dy, ws.get("spare_bg", gray.shape))
        var = translate(self._var, dx, dy, ws.get("spare_var", gray.shape))
        ws.put("spare_bg", self._bg)
        ws.put("spare_var", self._var)
        self._bg, self._var = bg, var
        for cols, rows in _new_strips(dx, dy, h, w):
            self._bg[rows, cols] = gray[rows, cols]

    def update(self, gray: np.ndarray, shift: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """Register the model to this (H, W) float32 frame, return its motion z-score ``Z``, then learn the frame.

        The returned ``Z`` is this model's array: the next ``update`` writes the next frame's into it.
        """
        if self._bg is None or self._bg.shape != gray.shape:
            self._bg, self._n = gray.copy(), 1
            self._var = np.full_like(gray, self.floor**2)
            return np.zeros_like(gray)
        self._warp(shift, gray)
        ws, shape = self._scratch, gray.shape
        # Z by OpenCV's elementwise ops, in place: the same IEEE float32 results as the NumPy expression
        den = cv2.dilate(self._var, self._kernel, dst=ws.get("den", shape))
        cv2.sqrt(den, dst=den)
        den += self.floor
        z = cv2.dilate(self._bg, self._kernel, dst=ws.get("z", shape))
        cv2.subtract(gray, z, dst=z)
        cv2.divide(z, den, dst=z)
        self._n += 1
        a = max(self.rate, 1.0 / self._n)
        dev = cv2.subtract(gray, self._bg, dst=den)
        background = cv2.compare(z, self.fg_z, cv2.CMP_LT, dst=ws.get("background", shape, np.uint8))  # 255: not fg
        cv2.accumulateWeighted(cv2.multiply(dev, dev, dst=dev), self._var, a, mask=background)
        cv2.accumulateWeighted(gray, self._bg, a)
        return z


def _new_strips(dx: float, dy: float, h: int, w: int) -> list[tuple[slice, slice]]:
    """``(cols, rows)`` index pairs of the strips a shift of (dx, dy) px brings into an (h, w) view."""
    cx, cy = min(math.ceil(abs(dx)), w), min(math.ceil(abs(dy)), h)
    strips = []
    if cx:
        strips.append((slice(0, cx) if dx > 0 else slice(w - cx, w), slice(None)))
    if cy:
        strips.append((slice(None), slice(0, cy) if dy > 0 else slice(h - cy, h)))
    return strips


class DwellMap:
    """Per pixel, for how many frames in a row a detection's core has covered it, registered to camera motion.

    ``update(mask, shift)`` moves the map by the frame's camera shift, adds 1 where ``mask`` (the cores of this
    frame's blobs) is set and resets the rest to 0. A blob's dwell is the mean over its core: a target that moves
    ``v`` px a frame relative to the scene dwells about ``core width / v`` frames, a static warm spot (a compact cloud,
    a lamp) as long as it is in view, and a target that stops (hovers) one more frame for each frame it stays.

    ``start``: frames credited to the cores of a stream's first frame (after :meth:`reset` or a new frame size), as
    if they had been in place that long already: what is in view from the start and never moves (a tree top, a warm
    roof) fades that much sooner, while a target that moves leaves its first pixels within a few frames.
    """

    def __init__(self, start: float = 0.0) -> None:
        self.start = float(start)
        self._map: np.ndarray | None = None
        self._spare: np.ndarray | None = None  # the map before the last warp, which the next one writes into
        self._any = False  # whether the map holds any nonzero count (an empty one needs no warp)

    def reset(self) -> None:
        """Forget the map."""
        self._map, self._spare, self._any = None, None, False

    def update(self, mask: np.ndarray, shift: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """Register to this frame's (dx, dy) ``shift``, count the (H, W) bool ``mask``; returns the (H, W) map."""
        if self._map is None or self._map.shape != mask.shape:
            self._map = np.full(mask.shape, self.start, np.float32)
        elif shift != (0.0, 0.0) and self._any:
            h, w = mask.shape
            moved = translate(self._map, *shift, out=self._spare)
            self._map, self._spare = moved, self._map  # the next warp writes into this one (scratch.py)
            for cols, rows in _new_strips(*shift, h, w):
                self._map[rows, cols] = 0.0
        self._map += 1.0
        self._map *= mask
        self._any = bool(mask.any())
        return self._map
