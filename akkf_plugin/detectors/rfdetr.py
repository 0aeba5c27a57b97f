"""RF-DETR (rfdetr 1.11: Nano, Small, Medium, Large, or a fine-tuned checkpoint) as a detector for the trackers.

:class:`RFDETRDetector` turns one OpenCV frame into ``(N, 6)`` detections ``x1, y1, x2, y2, conf, cls``;
``RFDETRDetector(...).track(source, tracker="akkf.yaml")`` yields Ultralytics ``Results`` with ``boxes.id`` through
the same per-frame tracker update as ``model.track()`` (see :class:`~akkf_plugin.detectors.tracking.TrackedDetector`).

What the adapter takes care of:

- colour order: OpenCV frames are BGR, RF-DETR expects RGB; grey frames are repeated over three channels;
- class ids: COCO checkpoints return sparse COCO category ids 1..90 (``rfdetr.predict`` rule: the model has more
  logit slots than ``class_names`` and the names are COCO's); they become the contiguous 0..79 indices of
  Ultralytics' COCO names (``person`` = 0). Fine-tuned checkpoints are 0-based already. Ids with no class (gaps in
  the COCO ids, the background slot) are dropped;
- inference shape: rfdetr 1.11 supports non-square ``(height, width)`` shapes whose sides are multiples of
  ``patch_size * num_windows`` (32 for Nano..Large), e.g. ``imgsz=(512, 640)`` for 640x512 TIR frames. The frame is
  resized to it without letterboxing (RF-DETR's own preprocessing) and boxes come back in frame pixels;
- threshold: default ``conf=None`` keeps scores down to the tracker's ``track_low_thresh`` when tracking (0.1 when
  called alone), so the tracker's second association gets its low-score boxes;
- duplicates: RF-DETR is set-based (one-to-one matching in training), so it does no NMS and rarely outputs
  duplicates. The few it does output for a tiny target overlap almost fully; the tracker matches one of them and the
  other, if scored above ``new_track_thresh``, may start a track that TFPS keeps unconfirmed unless it persists.
  Pass ``nms_iou`` (e.g. 0.7) to suppress them class-wise before tracking if they persist on your data;
- weights offline: a missing checkpoint is a :class:`WeightsNotFoundError` naming the file and how to provide it,
  never a network traceback.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .base import as_bgr, empty_detections

__all__ = ("RFDETR_VARIANTS", "RFDETRDetector", "WeightsNotFoundError", "coco_sparse_to_contiguous")

# CLI / API name -> rfdetr class name
RFDETR_VARIANTS = {
    "rfdetr-nano": "RFDETRNano",
    "rfdetr-small": "RFDETRSmall",
    "rfdetr-medium": "RFDETRMedium",
    "rfdetr-large": "RFDETRLarge",
}
OFFLINE_ENV = ("AKKF_OFFLINE", "YOLO_OFFLINE", "HF_HUB_OFFLINE")


class WeightsNotFoundError(FileNotFoundError):
    """RF-DETR weights are not on disk and cannot be downloaded."""


def _offline() -> bool:
    return any(os.environ.get(k, "").strip().lower() in ("1", "true", "yes", "on") for k in OFFLINE_ENV)


def coco_sparse_to_contiguous(class_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map COCO category ids (1..90, with gaps) to contiguous indices 0..79 in the order of ``COCO_CLASS_NAMES``.

    Returns:
        ``(cls, keep)``: (N,) int indices and an (N,) bool mask, False for ids that are no COCO category.
    """
    from rfdetr.assets.coco_classes import COCO_CLASSES

    lut = np.full(max(COCO_CLASSES) + 2, -1, int)
    lut[sorted(COCO_CLASSES)] = np.arange(len(COCO_CLASSES))
    ids = np.asarray(class_ids, int)
    cls = np.where((ids >= 0) & (ids < len(lut)), lut[np.clip(ids, 0, len(lut) - 1)], -1)
    return cls, cls >= 0


def _load_variant(name: str, download: bool, **kwargs: Any):
    """Build an rfdetr variant by its ``rfdetr-*`` name; its COCO weights must be on disk or downloadable."""
    import rfdetr
    from rfdetr.assets.model_weights import ModelWeights, get_model_cache_dir

    cls = getattr(rfdetr, RFDETR_VARIANTS[name])
    if "pretrain_weights" in kwargs:  # None (random init, e.g. tests) or an explicit file
        weights = kwargs["pretrain_weights"]
        if weights is not None and Path(weights).name != str(weights) and not Path(weights).is_file():
            raise WeightsNotFoundError(f"RF-DETR weights file not found: {weights}")
        return cls(**kwargs)
    filename = cls._model_config_class.model_fields["pretrain_weights"].default
    path = Path(get_model_cache_dir()) / filename
    url = ModelWeights.get_url(filename)
    how = (
        f"download it from {url} to {path} (or set RF_HOME to the folder that holds {filename}), "
        "or pass the path of a checkpoint as the model"
    )
    if not path.is_file() and (not download or _offline()):
        raise WeightsNotFoundError(f"RF-DETR weights '{filename}' for {name} not found at {path}; {how}")
    try:
        return cls(**kwargs)
    except OSError as e:  # requests' ConnectionError/Timeout are OSErrors: no network
        raise WeightsNotFoundError(
            f"RF-DETR weights '{filename}' for {name} are not at {path} and could not be downloaded "
            f"({type(e).__name__}); {how}"
        ) from e


class RFDETRDetector:
    """An RF-DETR model as a detector: ``detector(bgr_frame) -> (N, 6) x1, y1, x2, y2, conf, cls`` (pixels).

    Args:
        model: ``"rfdetr-nano" | "rfdetr-small" | "rfdetr-medium" | "rfdetr-large"`` (COCO weights from the rfdetr
            cache, ``RF_HOME``), the path of a checkpoint (``.pth``, fine-tuned or not), or an rfdetr model object.
        imgsz: Inference shape: an int (square) or ``(height, width)``, sides multiples of 32; default: the model's
            resolution (square).
        conf: Default score threshold; None: 0.1 (and the tracker's ``track_low_thresh`` when tracking).
        classes: Keep only these (output, 0-based) class indices.
        names: Override the class names (list or dict); default: the model's (COCO's for COCO weights).
        nms_iou: Class-wise NMS IoU threshold applied to RF-DETR's output (default None: no NMS, see module doc).
        download: Allow rfdetr to download missing COCO weights (never when ``AKKF_OFFLINE``/``YOLO_OFFLINE`` is set).
        **model_kwargs: rfdetr model config fields (``pretrain_weights=None``, ``resolution``, ``device``...).

    Raises:
        WeightsNotFoundError: The checkpoint is missing and cannot be downloaded.
        ValueError: ``model`` is no known name, or ``imgsz`` is not a multiple of the model's block size.
    """

    def __init__(self, model: Any = "rfdetr-nano", imgsz: int | tuple[int, int] | None = None,
                 conf: float | None = None, classes: list[int] | None = None,
                 names: list[str] | dict[int, str] | None = None, nms_iou: float | None = None,
                 download: bool = True, **model_kwargs: Any) -> None:
        self.model = self._load(model, download, **model_kwargs)
        cfg = self.model.model_config
        self.block = int(getattr(cfg, "patch_size", 16)) * int(getattr(cfg, "num_windows", 1))
        self.shape = self._shape(imgsz)
        class_names = list(self.model.class_names)
        args = getattr(self.model.model, "args", None)
        n_slots = int(getattr(args, "num_classes", len(class_names)))
        from rfdetr.assets.coco_classes import COCO_CLASS_NAMES

        # the rule rfdetr.predict uses to decide that class ids are COCO category ids
        self.coco_sparse = n_slots > len(class_names) and class_names == list(COCO_CLASS_NAMES)
        if names is not None:
            class_names = list(names.values()) if isinstance(names, dict) else list(names)
        self.names = dict(enumerate(class_names))
        self.conf = conf
        self.classes = None if classes is None else np.asarray(classes, int)
        self.nms_iou = nms_iou

    @staticmethod
    def _load(model: Any, download: bool, **kwargs: Any):
        if hasattr(model, "predict") and hasattr(model, "model_config"):
            return model
        name = str(model)
        if name.lower() in RFDETR_VARIANTS:
            return _load_variant(name.lower(), download, **kwargs)
        path = Path(name)
        if path.suffix.lower() in (".pth", ".pt", ".ckpt") or path.parent != Path("."):
            if not path.is_file():
                raise WeightsNotFoundError(
                    f"RF-DETR checkpoint not found: {path}; give an existing .pth file (fine-tuned with rfdetr) or "
                    f"one of {', '.join(RFDETR_VARIANTS)}"
                )
            import rfdetr

            return rfdetr.from_checkpoint(str(path), **kwargs)
        raise ValueError(
            f"unknown RF-DETR model '{name}'; use one of {', '.join(RFDETR_VARIANTS)} or a checkpoint path"
        )

    def _shape(self, imgsz: int | tuple[int, int] | None) -> tuple[int, int] | None:
        """Validated ``(height, width)`` or None (model resolution)."""
        if imgsz is None:
            return None
        hw = (int(imgsz), int(imgsz)) if np.isscalar(imgsz) else tuple(int(v) for v in imgsz)
        if len(hw) == 1:
            hw = (hw[0], hw[0])
        if len(hw) != 2 or any(v <= 0 or v % self.block for v in hw):
            raise ValueError(f"RF-DETR imgsz must be (height, width) with sides multiples of {self.block}; got {imgsz}")
        return hw

    def __call__(self, frame: np.ndarray, conf: float | None = None) -> np.ndarray:
        """Detect in one (H, W, 3) uint8 BGR (or (H, W) grey) frame -> (N, 6) float32 in frame pixels."""
        threshold = conf if conf is not None else (self.conf if self.conf is not None else 0.1)
        rgb = np.ascontiguousarray(as_bgr(frame)[..., ::-1])  # BGR -> RGB
        # rfdetr keeps scores > threshold; nudge below so that the documented ">= conf" holds
        det = self.model.predict(rgb, threshold=max(threshold - 1e-6, 0.0), shape=self.shape,
                                 include_source_image=False)
        if det.xyxy is None or not len(det.xyxy):
            return empty_detections()
        ids = np.asarray(det.class_id, int)
        if self.coco_sparse:
            cls, keep = coco_sparse_to_contiguous(ids)
        else:
            cls, keep = ids, (ids >= 0) & (ids < len(self.names))
        if self.classes is not None:
            keep &= np.isin(cls, self.classes)
        out = np.column_stack([det.xyxy, det.confidence, cls])[keep].astype(np.float32)
        return _nms(out, self.nms_iou) if self.nms_iou is not None and len(out) else out

    def track(self, source: Any, tracker: str | Path = "akkf.yaml", conf: float | None = None,
              **overrides: Any):
        """Track ``source`` (video, folder, glob, webcam, frames); yields tracked Ultralytics ``Results``."""
        from .tracking import TrackedDetector

        pipeline = TrackedDetector(self, tracker, conf=conf if conf is not None else self.conf, **overrides)
        yield from pipeline.track(source)


def _nms(dets: np.ndarray, iou: float) -> np.ndarray:
    """Class-wise NMS of (N, 6) detections (torchvision), highest score first."""
    import torch
    from torchvision.ops import batched_nms

    t = torch.from_numpy(dets)
    keep = batched_nms(t[:, :4], t[:, 4], t[:, 5].long(), iou).numpy()
    return dets[keep]
