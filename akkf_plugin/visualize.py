"""Drawing of tracked frames: boxes with IDs, motion trails, coasted boxes dashed grey with ``[coast]``.

:class:`TrackAnnotator` keeps each track's recent centres, so call it once per frame in order. It reads tracked
Ultralytics ``Results`` (``boxes.xyxy``, ``boxes.id``, ``boxes.conf``, ``boxes.cls`` and the optional bool array
``result.coasted``) or plain arrays. :class:`VideoSink` writes annotated frames to an MP4.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

import cv2
import numpy as np

__all__ = ("COAST_COLOR", "TrackAnnotator", "VideoSink", "id_color")

COAST_COLOR = (160, 160, 160)  # BGR grey for coasted (predicted, undetected) boxes


def id_color(track_id: int) -> tuple[int, int, int]:
    """A stable, well-spread BGR colour for a track ID (golden-ratio hue steps, full saturation)."""
    hue = int((track_id * 0.618033988749895 % 1.0) * 180)
    bgr = cv2.cvtColor(np.uint8([[[hue, 220, 255]]]), cv2.COLOR_HSV2BGR)[0, 0]
    return int(bgr[0]), int(bgr[1]), int(bgr[2])


def _dashed_rect(img: np.ndarray, p1: tuple[int, int], p2: tuple[int, int], color, dash: int = 3) -> None:
    """Draw a dashed rectangle (dash and gap ``dash`` px) in place."""
    (x1, y1), (x2, y2) = p1, p2
    for x in range(x1, x2, 2 * dash):
        cv2.line(img, (x, y1), (min(x + dash, x2), y1), color, 1)
        cv2.line(img, (x, y2), (min(x + dash, x2), y2), color, 1)
    for y in range(y1, y2, 2 * dash):
        cv2.line(img, (x1, y), (x1, min(y + dash, y2)), color, 1)
        cv2.line(img, (x2, y), (x2, min(y + dash, y2)), color, 1)


class TrackAnnotator:
    """Draws one frame at a time; remembers the last ``trail`` centres of each track.

    Args:
        trail: Trail length in frames (0: no trails).
        names: Class index -> name, shown after the ID when there is more than one class.
        scale: Upscale factor for the output image (tiny targets are easier to see at 2x); 1 keeps the size.
    """

    def __init__(self, trail: int = 30, names: dict[int, str] | None = None, scale: float = 1.0) -> None:
        self.trail = trail
        self.names = names or {}
        self.scale = scale
        self._trails: dict[int, deque] = {}
        self._last_seen: dict[int, int] = {}
        self._frame = 0

    def draw_result(self, result: Any) -> np.ndarray:
        """Annotated copy of ``result.orig_img`` for a tracked Ultralytics ``Results``."""
        boxes = result.boxes
        n = 0 if boxes is None else len(boxes)
        if n and boxes.is_track:
            xyxy, ids = boxes.xyxy.cpu().numpy(), boxes.id.cpu().numpy().astype(int)
            conf, cls = boxes.conf.cpu().numpy(), boxes.cls.cpu().numpy().astype(int)
        else:
            xyxy, ids, conf, cls = np.zeros((0, 4)), np.zeros(0, int), np.zeros(0), np.zeros(0, int)
        coasted = getattr(result, "coasted", None)
        coasted = np.zeros(len(ids), bool) if coasted is None else np.asarray(coasted, bool)
        return self.draw(result.orig_img, xyxy, ids, conf, cls, coasted)

    def draw(self, frame: np.ndarray, xyxy: np.ndarray, ids: np.ndarray, conf: np.ndarray, cls: np.ndarray,
             coasted: np.ndarray) -> np.ndarray:
        """Annotated copy of a BGR frame.

        Args:
            frame: (H, W, 3) uint8 BGR.
            xyxy: (M, 4) boxes ``x1, y1, x2, y2`` in frame pixels.
            ids: (M,) track IDs.
            conf: (M,) scores.
            cls: (M,) class indices.
            coasted: (M,) bool, True for coasted boxes (drawn dashed grey, labelled ``[coast]``).
        """
        self._frame += 1
        s = self.scale
        img = frame.copy() if s == 1 else cv2.resize(frame, None, fx=s, fy=s, interpolation=cv2.INTER_NEAREST)
        for box, tid in zip(xyxy, ids, strict=True):
            centre = (int((box[0] + box[2]) / 2 * s), int((box[1] + box[3]) / 2 * s))
            self._trails.setdefault(int(tid), deque(maxlen=max(self.trail, 1))).append(centre)
            self._last_seen[int(tid)] = self._frame
        for tid in [t for t, f in self._last_seen.items() if self._frame - f > self.trail]:
            del self._trails[tid], self._last_seen[tid]
        if self.trail:
            for tid, pts in self._trails.items():
                if len(pts) > 1:
                    cv2.polylines(img, [np.int32(pts)], False, id_color(tid), 1, cv2.LINE_AA)
        multi_class = len(self.names) > 1
        for box, tid, sc, c, co in zip(xyxy, ids, conf, cls, coasted, strict=True):
            p1, p2 = (int(box[0] * s), int(box[1] * s)), (int(round(box[2] * s)), int(round(box[3] * s)))
            color = COAST_COLOR if co else id_color(int(tid))
            label = f"{int(tid)}" + (f" {self.names.get(int(c), c)}" if multi_class else "")
            label += " [coast]" if co else f" {sc:.2f}"
            if co:
                _dashed_rect(img, p1, p2, color)
            else:
                cv2.rectangle(img, p1, p2, color, 1)
            cv2.putText(img, label, (p1[0], max(p1[1] - 3, 9)), cv2.FONT_HERSHEY_SIMPLEX, 0.35, color, 1, cv2.LINE_AA)
        return img


class VideoSink:
    """MP4 writer (``mp4v``) opened on the first frame, so the size need not be known in advance.

    A frame of another size (an image folder of mixed sizes) is scaled to the first one's: OpenCV drops it otherwise.
    """

    def __init__(self, path: str | Path, fps: float = 30.0) -> None:
        self.path, self.fps = Path(path), fps or 30.0
        self._writer = None
        self._size = (0, 0)
        self.frames = 0

    def write(self, img: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 BGR frame."""
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            h, w = img.shape[:2]
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (w, h))
            if not self._writer.isOpened():
                raise OSError(f"OpenCV cannot write the video {self.path}")
            self._size = (w, h)
        if img.shape[1::-1] != self._size:
            img = cv2.resize(img, self._size, interpolation=cv2.INTER_AREA)
        self._writer.write(img)
        self.frames += 1

    def close(self) -> None:
        """Finish the file."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None

    def __enter__(self) -> VideoSink:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
