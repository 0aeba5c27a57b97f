"""Run any detector (RF-DETR, the hot-spot detector, a YOLO predictor...) with any registered tracker config.

:class:`TrackedDetector` does per frame what ``model.track()`` does: detect, ``tracker.update(boxes, frame)`` with
the frame's Ultralytics ``Boxes`` (so TFPS, coasting, GMC and the AKKF filter run exactly as in ``model.track()``),
and build the frame's tracked Ultralytics ``Results`` with
:func:`~akkf_plugin.integrations.ultralytics_callbacks.tracked_results` (``boxes.id`` set, ``result.coasted`` marks
coasted boxes).

Detection threshold: unless given, detections are kept down to the config's ``track_low_thresh`` (ByteTrack's
second association uses scores in ``(track_low_thresh, track_high_thresh)``, so a higher threshold would cut them).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..runner import build_tracker
from .base import Detector, detect, display_bgr

__all__ = ("TrackedDetector", "iter_source")


def iter_source(source: Any, vid_stride: int = 1) -> Iterator[tuple[str, np.ndarray, bool]]:
    """Frames of a source as ``(path, frame, is_video)``.

    Videos, webcams and streams give (H, W, 3) uint8 BGR. Image folders and globs holding only images are read with
    ``cv2.IMREAD_UNCHANGED`` in sorted order, so 16-bit PNG/TIFF frames of radiometric cameras arrive unchanged
    (uint16, grey or BGR); in-memory frames are passed as given.

    Args:
        source: A video file, an image folder, a glob, a webcam index (``0`` or ``"0"``), a stream URL (read with
            Ultralytics' own loaders, exactly as ``model.track()`` reads them), or an in-memory sequence of frames
            (a list of arrays, a (T, H, W, 3) or (T, H, W) array, or one (H, W[, 3]) frame; path ``"frames"``).
        vid_stride: Read every ``vid_stride``-th video frame.

    Raises:
        FileNotFoundError: The source does not exist, holds no images or videos, or a video cannot be opened.
    """
    if isinstance(source, np.ndarray):
        # (T, H, W, C) or (T, H, W) grey stack; a single (H, W[, C]) image is one frame
        single = source.ndim == 2 or (source.ndim == 3 and source.shape[-1] in (1, 3))
        source = [source] if single else list(source)
    if isinstance(source, (list, tuple)) and len(source) and isinstance(source[0], np.ndarray):
        for frame in source:
            yield "frames", frame, True
        return
    images = _image_files(source)
    if images is not None:
        yield from _read_images(images)
        return
    from ultralytics.data.build import load_inference_source

    dataset = load_inference_source(source, batch=1, vid_stride=vid_stride)
    for paths, frames, _ in dataset:
        for path, frame in zip(paths, frames, strict=True):
            yield str(path), frame, getattr(dataset, "mode", "video") in ("video", "stream")


def _image_files(source: Any) -> list[Path] | None:
    """Sorted image files of a folder or glob that holds images only; None for anything else (videos, streams)."""
    import glob as globmod

    from ultralytics.data.utils import IMG_FORMATS, VID_FORMATS

    if not isinstance(source, (str, Path)) or str(source).isnumeric():
        return None
    text = str(source)
    if any(c in text for c in "*?["):
        files = [Path(f) for f in globmod.glob(text, recursive=True)]
    elif Path(text).is_dir():
        files = [f for f in Path(text).iterdir() if f.is_file()]
    else:
        return None
    suffixes = {f.suffix[1:].lower() for f in files}
    if not files or suffixes & VID_FORMATS or not suffixes <= IMG_FORMATS:
        return None
    return sorted(files)


def _read_images(files: list[Path]) -> Iterator[tuple[str, np.ndarray, bool]]:
    """Each image unchanged (8 or 16 bit, grey or BGR); an unreadable file is an error that names it."""
    import cv2

    for f in files:
        frame = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
        if frame is None:
            raise FileNotFoundError(f"cannot read the image {f}")
        if frame.ndim == 3 and frame.shape[2] == 4:
            frame = frame[..., :3]
        yield str(f), frame, False


class TrackedDetector:
    """A detector and a tracker, run frame by frame; yields Ultralytics ``Results`` like ``model.track()``.

    Args:
        detector: Any :class:`~akkf_plugin.detectors.base.Detector` (``detector(frame, conf=...) -> (N, 6)``).
        tracker: A tracker config: packaged name (``akkf.yaml``), Ultralytics name (``botsort.yaml``) or a path.
        conf: Detection score threshold; default: the config's ``track_low_thresh``.
        **overrides: Tracker config keys to override (validated like the YAML).

    Example:
        >>> from akkf_plugin.detectors import HotSpotDetector, TrackedDetector
        >>> from akkf_plugin.synthetic import make_swarm_clip
        >>> clip = make_swarm_clip(n_frames=5, n_targets=2)
        >>> results = list(TrackedDetector(HotSpotDetector(), "akkf.yaml").track(clip.frames))
        >>> len(results), results[-1].boxes.is_track
        (5, True)
    """

    def __init__(self, detector: Detector, tracker: str | Path = "akkf.yaml", conf: float | None = None,
                 **overrides: Any) -> None:
        self.detector = detector
        self.tracker_name = str(tracker)
        self.tracker = build_tracker(tracker, **overrides)
        args = self.tracker.args
        if getattr(args, "with_reid", False) and getattr(args, "model", "auto") == "auto":
            raise ValueError(
                f"{tracker}: with_reid with model: auto needs YOLO's own features, which "
                f"{type(detector).__name__} has none of; set model to a ReID weights file or with_reid: False"
            )
        self.conf = float(args.track_low_thresh) if conf is None else float(conf)
        self._last_video: str | None = None

    @property
    def names(self) -> dict[int, str]:
        """Class index -> name of the detector."""
        return self.detector.names

    def reset(self) -> None:
        """Forget all tracks and the detector's stream state (a new sequence starts); track IDs start at 1 again."""
        self.tracker.reset()
        self._reset_detector()
        self._last_video = None

    def _reset_detector(self) -> None:
        reset = getattr(self.detector, "reset", None)
        if callable(reset):
            reset()

    def update(self, frame: np.ndarray, path: str = "") -> Any:
        """Detect and track one frame; returns its tracked Ultralytics ``Results``.

        The detector sees the frame as given ((H, W[, 3]) uint8 or uint16); the tracker (GMC, ReID) and the
        ``Results`` get its 8-bit BGR view (:func:`~akkf_plugin.detectors.base.display_bgr`).
        """
        from ultralytics.engine.results import Results

        from ..integrations.ultralytics_callbacks import tracked_results

        raw = np.asarray(frame)
        frame = display_bgr(raw)
        t0 = time.perf_counter()
        dets = detect(self.detector, raw, self.conf)
        t1 = time.perf_counter()
        result = Results(frame, path=path, names=self.names, boxes=torch.from_numpy(dets))
        tracks = self.tracker.update(result.boxes.cpu().numpy(), frame)
        result = tracked_results(result, np.asarray(tracks, np.float32).reshape(-1, 8), False, "cpu")
        t2 = time.perf_counter()
        result.speed = {"preprocess": 0.0, "inference": 1e3 * (t1 - t0), "postprocess": 1e3 * (t2 - t1)}
        return result

    def track(self, source: Any, vid_stride: int = 1, persist: bool = True) -> Iterator[Any]:
        """Tracked ``Results`` for every frame of ``source`` (see :func:`iter_source`), one at a time.

        The tracker is reset when a new video starts (a folder of videos gives one sequence per video); all images
        of an image folder or glob form one sequence. With ``persist=False`` the tracker is also reset first.
        """
        if not persist:
            self.reset()
        for path, frame, is_video in iter_source(source, vid_stride):
            if is_video and path != self._last_video:
                if self._last_video is not None:
                    self.tracker.reset()
                    self._reset_detector()
                self._last_video = path
            yield self.update(frame, path)

    def __call__(self, frames: Iterable[np.ndarray]) -> list:
        """Tracked ``Results`` of an in-memory sequence of frames, as a list."""
        return list(self.track(list(frames) if not isinstance(frames, np.ndarray) else frames))
