"""BSB test-protocol submissions: first-frame-initialized tracking and the submission files.

The protocol gives, per test sequence ``<seq>``, the frames (``TestImages/<seq>/`` image folder, or a video
``TestImages/<seq>.mp4``) and ``TestLabels_FirstFrameOnly/<seq>.txt`` with MOT rows ``frame, id, x, y, w, h, ...``
for frame 1 only. A submission is one ``<seq>.txt`` per sequence with rows ``frame,id,x,y,w,h,1,1,1`` (1-based
frames, top-left boxes in pixels), zipped flat (``<seq>.txt`` at the archive root).

Frame 1 initializes the tracker from the labels, through the Ultralytics tracker's own code path: the labels are fed
as detections of score 1 (a track born in frame 1 is confirmed at once, ``STrack.activate``), then each new track
takes its label's ID and the tracker's ID allocator is moved past the largest label ID, so later tracks never reuse
one. Frame 1 of the output is the labels themselves; later frames come from the detector and the tracker.
"""

from __future__ import annotations

import sys
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

__all__ = (
    "find_sequences",
    "init_from_labels",
    "read_first_frame_labels",
    "track_sequence",
    "write_submission",
)

SUBMISSION_FMT = ["%d", "%d", "%.2f", "%.2f", "%.2f", "%.2f", "%d", "%d", "%d"]


def read_first_frame_labels(path: str | Path) -> np.ndarray:
    """(K, 6) float rows ``frame, id, x, y, w, h`` of frame 1 from a MOT label file (comma or space separated).

    Raises:
        FileNotFoundError: No such file.
        ValueError: No frame-1 rows, fewer than 6 columns, or repeated IDs.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"first-frame labels not found: {path}")
    text = path.read_text().replace(",", " ").split("\n")
    rows = [list(map(float, line.split())) for line in text if line.strip()]
    if any(len(r) < 6 for r in rows):
        raise ValueError(f"{path}: label rows need at least 6 columns frame,id,x,y,w,h")
    labels = np.asarray([r[:6] for r in rows], float).reshape(-1, 6)
    labels = labels[labels[:, 0] == 1]
    if not len(labels):
        raise ValueError(f"{path}: no rows for frame 1")
    ids = labels[:, 1].astype(int)
    if len(set(ids)) != len(ids):
        raise ValueError(f"{path}: repeated IDs in frame 1: {sorted(i for i in set(ids) if (ids == i).sum() > 1)}")
    return labels


def find_sequences(images_dir: str | Path) -> dict[str, Path]:
    """``{seq: path}`` of the test sequences: sub-folders of images and video files of ``images_dir``, sorted."""
    from ultralytics.data.utils import IMG_FORMATS, VID_FORMATS

    images_dir = Path(images_dir)
    if not images_dir.is_dir():
        raise FileNotFoundError(f"test images folder not found: {images_dir}")
    seqs = {}
    for p in sorted(images_dir.iterdir()):
        if p.is_dir() and any(f.suffix[1:].lower() in IMG_FORMATS for f in p.iterdir()):
            seqs[p.name] = p
        elif p.is_file() and p.suffix[1:].lower() in VID_FORMATS:
            seqs[p.stem] = p
    if not seqs:
        raise FileNotFoundError(f"no image folders or videos in {images_dir}")
    return seqs


def init_from_labels(tracker: Any, labels: np.ndarray, frame: np.ndarray) -> None:
    """Start ``tracker`` (reset first) on frame 1 with the labelled boxes as confirmed tracks with the labels' IDs.

    Args:
        tracker: An Ultralytics BYTETracker-family tracker (this package's or stock), built from its config.
        labels: (K, >=6) rows ``frame, id, x, y, w, h`` of frame 1.
        frame: The (H, W, 3) BGR frame 1 (camera-motion compensation starts from it).

    Raises:
        ValueError: A label box did not become a track (zero width or height).
        TypeError: The tracker has no per-instance ID allocator (``_ids``) to move past the label IDs.
    """
    from .runner import to_boxes

    tracker.reset()
    x, y, w, h = labels[:, 2], labels[:, 3], labels[:, 4], labels[:, 5]
    n = len(labels)
    dets = np.column_stack([x, y, x + w, y + h, np.ones(n), np.zeros(n)])
    tracker.update(to_boxes(dets, frame.shape[:2]), frame)
    tracks = list(tracker.tracked_stracks)
    got = {int(t.idx) for t in tracks}
    missing = sorted(set(range(n)) - got)
    if missing:
        raise ValueError(f"labels with IDs {labels[missing, 1].astype(int).tolist()} did not start tracks (empty box?)")
    if not hasattr(tracker, "_ids"):
        raise TypeError(f"{type(tracker).__name__} has no per-instance track ID allocator '_ids'")
    # the track of detection i takes label i's ID; new IDs continue after the largest label ID
    tracker._ids = iter(range(int(labels[:, 1].max()) + 1, sys.maxsize))
    for t in tracks:
        t.track_id = int(labels[int(t.idx), 1])
        t.next_id = tracker._ids.__next__


def track_sequence(detector: Any, tracker: Any, frames: Iterable[np.ndarray], labels: np.ndarray,
                   conf: float | None = None) -> np.ndarray:
    """Submission rows of one sequence: frame 1 from ``labels``, later frames from ``detector`` and ``tracker``.

    Args:
        detector: A :class:`~akkf_plugin.detectors.base.Detector`.
        tracker: An Ultralytics tracker (e.g. from :func:`akkf_plugin.runner.build_tracker`).
        frames: The sequence's (H, W, 3) uint8 BGR frames, in order.
        labels: (K, >=6) frame-1 rows ``frame, id, x, y, w, h``.
        conf: Detection threshold; default: the tracker's ``track_low_thresh``.

    Returns:
        (N, 9) float rows ``frame, id, x, y, w, h, 1, 1, 1`` (1-based frames, top-left boxes).
    """
    from .detectors.base import detect
    from .runner import mot_rows, to_boxes

    conf = float(tracker.args.track_low_thresh) if conf is None else conf
    out = [np.column_stack([labels[:, :6], np.ones((len(labels), 3))])]
    for f, frame in enumerate(frames, 1):
        if f == 1:
            init_from_labels(tracker, labels, frame)
            continue
        dets = detect(detector, frame, conf)
        mot = mot_rows(tracker.update(to_boxes(dets, frame.shape[:2]), frame), f)
        out.append(np.column_stack([mot[:, :6], np.ones((len(mot), 3))]))
    return np.concatenate(out)


def write_submission(rows: dict[str, np.ndarray], out_dir: str | Path, zip_name: str | None = "submission.zip") -> Path:
    """Write ``<seq>.txt`` per sequence into ``out_dir`` and, if ``zip_name``, a flat zip of them.

    Args:
        rows: ``{seq: (N, 9) rows frame, id, x, y, w, h, 1, 1, 1}``.
        out_dir: Output folder.
        zip_name: Name of the zip in ``out_dir`` (``<seq>.txt`` at its root); None: no zip.

    Returns:
        The zip's path, or ``out_dir`` without a zip.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for seq, r in rows.items():
        path = out_dir / f"{seq}.txt"
        np.savetxt(path, np.asarray(r, float).reshape(-1, 9), fmt=SUBMISSION_FMT, delimiter=",")
        files.append(path)
    if not zip_name:
        return out_dir
    archive = out_dir / zip_name
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as z:
        for path in files:
            z.write(path, arcname=path.name)
    return archive
