"""Detectors that feed the trackers: RF-DETR, the weight-free thermal detectors, YOLO as a predictor.

Weight-free: ``hotspot`` (the default) is :class:`~akkf_plugin.detectors.thermal.ThermalDetector`, local spatial
contrast with a camera-motion registered background and calibrated boxes, built for real thermal footage;
``tophat`` is the earlier single-frame top-hat :class:`HotSpotDetector` (no temporal model).

All share one interface (:class:`~akkf_plugin.detectors.base.Detector`): ``detector(frame, conf=None)`` with an
(H, W, 3) uint8 BGR (or (H, W) grey) frame returns ``(N, 6)`` float32 ``x1, y1, x2, y2, conf, cls`` in pixels, and
``detector.names`` maps class indices to names. :class:`TrackedDetector` runs one with any tracker config and yields
Ultralytics ``Results`` like ``model.track()``. :func:`model_kind` and :func:`load_detector` resolve model names.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .base import Detector, as_bgr, empty_detections
from .hotspot import HotSpotDetector, HotSpotParams
from .thermal import ThermalDetector, ThermalParams
from .tracking import TrackedDetector, iter_source

__all__ = (
    "Detector",
    "HotSpotDetector",
    "HotSpotParams",
    "RFDETRDetector",
    "ThermalDetector",
    "ThermalParams",
    "TrackedDetector",
    "YOLODetector",
    "as_bgr",
    "empty_detections",
    "iter_source",
    "load_detector",
    "model_kind",
)

YOLO_SUFFIXES = (".pt", ".yaml", ".yml")
RFDETR_SUFFIXES = (".pth", ".ckpt")


def model_kind(model: str | None) -> str:
    """``'hotspot'``, ``'tophat'``, ``'yolo'`` or ``'rfdetr'`` for a model name or path.

    None / ``hotspot`` -> the thermal detector; ``tophat`` -> the single-frame top-hat detector;
    ``rfdetr-nano|small|medium|large`` or a ``.pth``/``.ckpt`` checkpoint -> RF-DETR; ``.pt``/``.yaml``
    (``yolo26n.pt``, ``yolo26n.yaml``) -> Ultralytics.

    Raises:
        ValueError: Any other name, with the accepted forms.
    """
    from .rfdetr import RFDETR_VARIANTS

    if model is None or str(model).lower() == "hotspot":
        return "hotspot"
    if str(model).lower() == "tophat":
        return "tophat"
    name = str(model)
    if name.lower() in RFDETR_VARIANTS or Path(name).suffix.lower() in RFDETR_SUFFIXES:
        return "rfdetr"
    if Path(name).suffix.lower() in YOLO_SUFFIXES:
        return "yolo"
    raise ValueError(
        f"unknown model '{name}'; use hotspot, tophat, {', '.join(RFDETR_VARIANTS)}, an RF-DETR .pth checkpoint, "
        "or an Ultralytics .pt/.yaml (e.g. yolo26n.pt)"
    )


def load_detector(model: str | None = None, imgsz: Any = None, **kwargs: Any) -> Detector:
    """The detector a model name stands for (see :func:`model_kind`), with detector-specific keyword arguments."""
    kind = model_kind(model)
    if kind == "hotspot":
        return ThermalDetector.from_kwargs(**kwargs)
    if kind == "tophat":
        return HotSpotDetector.from_kwargs(**kwargs)
    if kind == "rfdetr":
        from .rfdetr import RFDETRDetector

        return RFDETRDetector(str(model), imgsz=imgsz, **kwargs)
    from .yolo import YOLODetector

    return YOLODetector(str(model), imgsz=imgsz, **kwargs)


def __getattr__(name: str):
    """Import the RF-DETR and YOLO adapters on first use (they import rfdetr / ultralytics)."""
    if name == "RFDETRDetector":
        from .rfdetr import RFDETRDetector

        return RFDETRDetector
    if name == "YOLODetector":
        from .yolo import YOLODetector

        return YOLODetector
    raise AttributeError(f"module 'akkf_plugin.detectors' has no attribute {name!r}")
