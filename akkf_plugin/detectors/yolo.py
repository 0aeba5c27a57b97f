"""An Ultralytics model (YOLO ``.pt``/``.yaml``) used as a plain per-frame detector.

``akkf track`` runs YOLO models through the real ``model.track()``; this wrapper is for code that drives the tracker
itself frame by frame (the BSB first-frame initialization, :class:`~akkf_plugin.detectors.tracking.TrackedDetector`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import empty_detections

__all__ = ("YOLODetector",)


class YOLODetector:
    """``detector(bgr_frame) -> (N, 6) x1, y1, x2, y2, conf, cls`` from ``model.predict`` (pixels of the frame).

    Args:
        model: A weights/config path (``yolo26n.pt``, ``yolo26n.yaml``) or an Ultralytics model object.
        imgsz: Inference size (int or ``(height, width)``); None: the model's default.
        conf: Default score threshold; None: 0.1, as ``model.track()``.
        **predict_kwargs: Further ``model.predict`` arguments (``classes``, ``device``, ``iou``...).
    """

    def __init__(self, model: Any = "yolo26n.pt", imgsz: Any = None, conf: float | None = None,
                 **predict_kwargs: Any) -> None:
        if isinstance(model, str):
            from ultralytics import YOLO

            model = YOLO(model)
        self.model = model
        self.names = dict(model.names)
        self.conf = conf
        self.kwargs = dict(predict_kwargs, verbose=False)
        if imgsz is not None:
            self.kwargs["imgsz"] = imgsz

    def __call__(self, frame: np.ndarray, conf: float | None = None) -> np.ndarray:
        """Detect in one (H, W, 3) uint8 BGR frame -> (N, 6) float32."""
        threshold = conf if conf is not None else (self.conf if self.conf is not None else 0.1)
        boxes = self.model.predict(frame, conf=threshold, **self.kwargs)[0].boxes
        if boxes is None or not len(boxes):
            return empty_detections()
        return boxes.data[:, :6].cpu().numpy().astype(np.float32)
