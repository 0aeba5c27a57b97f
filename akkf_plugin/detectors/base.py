"""The detector interface every adapter follows, so a detector can stand anywhere a model does.

A detector is called on one frame (and optionally a score threshold) and returns its detections as an ``(N, 6)``
float32 array ``x1, y1, x2, y2, conf, cls`` in pixels of that frame (class indices into ``names``).
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

__all__ = ("Detector", "as_bgr", "detect", "display_bgr", "empty_detections", "params_from_kwargs")


@runtime_checkable
class Detector(Protocol):
    """What :func:`akkf_plugin.detectors.tracking.track` and the ``akkf`` commands need from a detector.

    Attributes:
        names: Class index -> class name, as in Ultralytics ``Results.names``.
    """

    names: dict[int, str]

    def __call__(self, frame: np.ndarray, conf: float | None = None) -> np.ndarray:
        """Detect in one frame: (H, W, 3) uint8 BGR or (H, W) grey -> (N, 6) ``x1, y1, x2, y2, conf, cls``.

        ``conf`` is the score threshold (keep scores ``>= conf``); None: the detector's own default.
        """
        ...


P = TypeVar("P")


def params_from_kwargs(params_cls: type[P], what: str, kwargs: dict[str, Any]) -> P:
    """A detector's frozen parameter dataclass from keyword arguments; unknown keys are an error naming them."""
    known = {f.name for f in fields(params_cls)}
    unknown = sorted(set(kwargs) - known)
    if unknown:
        raise ValueError(f"unknown {what} parameter(s) {unknown}; known: {sorted(known)}")
    return params_cls(**kwargs)


def empty_detections() -> np.ndarray:
    """A (0, 6) float32 detection array."""
    return np.zeros((0, 6), np.float32)


def detect(detector: Detector, frame: np.ndarray, conf: float | None = None) -> np.ndarray:
    """``detector(frame, conf=conf)`` as an (N, 6) float32 array; any other shape is an error naming the detector.

    Raises:
        ValueError: The output is not (N, 6), e.g. rows without the class column (nothing is guessed from its size).
    """
    out = np.asarray(detector(frame, conf=conf), np.float32)
    if out.size == 0:
        return empty_detections()
    if out.ndim != 2 or out.shape[1] != 6:
        raise ValueError(f"detector {type(detector).__name__} returned detections of shape {out.shape}; a detector "
                         "returns (N, 6) rows x1, y1, x2, y2, conf, cls")
    return out


def as_bgr(frame: np.ndarray) -> np.ndarray:
    """A frame as (H, W, 3) uint8 BGR: grey (H, W) or (H, W, 1) is repeated over three channels."""
    frame = np.asarray(frame)
    if frame.ndim == 2:
        frame = frame[..., None]
    if frame.ndim != 3 or frame.shape[2] not in (1, 3):
        raise ValueError(f"a frame must be (H, W), (H, W, 1) or (H, W, 3); got shape {frame.shape}")
    if frame.dtype != np.uint8:
        raise ValueError(f"a frame must be uint8; got {frame.dtype}")
    return np.repeat(frame, 3, axis=2) if frame.shape[2] == 1 else frame


def display_bgr(frame: np.ndarray) -> np.ndarray:
    """A frame of any depth as (H, W, 3) uint8 BGR for drawing and image-based tracker steps (GMC, ReID).

    uint8 passes through :func:`as_bgr`; uint16 or float frames (radiometric thermal) are stretched from their 0.5th
    to 99.5th percentile to 0-255 (the detector itself always sees the frame unchanged).
    """
    frame = np.asarray(frame)
    if frame.dtype != np.uint8 and frame.ndim in (2, 3):
        lo, hi = np.percentile(frame[::4, ::4], (0.5, 99.5))
        scale = 255.0 / (hi - lo) if hi > lo else 1.0
        frame = ((frame.astype(np.float32) - lo) * scale).clip(0, 255).astype(np.uint8)
    return as_bgr(frame)
