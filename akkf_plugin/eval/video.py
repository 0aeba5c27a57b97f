"""Labelled videos as evaluation data: run a detector over their frames once, as sequences every tracker shares.

A labelled video sequence is a folder ``<seq>/`` with ``gt/gt.txt`` (MOTChallenge rows ``frame, id, x, y, w, h,
conf, class, visibility``, 1-based frames, top-left pixel boxes; the layout of ``svanstrom_ir``) and its frames as
one video file (``<seq>/<seq>.mp4`` or any single video in the folder) or an image folder ``<seq>/img1/`` (8- or
16-bit images, read unchanged).

:func:`prepare_detections` runs a detector (``hotspot``, ``tophat``, RF-DETR, YOLO: any
:func:`~akkf_plugin.detectors.load_detector` model) over every frame of every sequence, one spawned process per
sequence, and writes a MOTChallenge tree that :func:`akkf_plugin.eval.evaluate.evaluate` (and so ``akkf eval``,
``ablate`` and ``tune``) reads: ``<out>/<seq>/det/det.txt`` (all detections down to ``conf``), ``gt/gt.txt`` (the
labels of the chosen classes) and ``seqinfo.ini`` whose ``source`` key names the frames, so each tracker job reads
the frames again for its image-based steps (BoT-SORT's camera-motion compensation), as ``akkf track`` does.
"""

from __future__ import annotations

import configparser
import os
from collections.abc import Iterator, Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ("find_labelled_videos", "frame_source", "prepare_detections", "read_frames", "read_gt")

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".mpg", ".mpeg", ".wmv", ".webm")


def frame_source(seq_dir: str | Path) -> Path | None:
    """The frames of a sequence folder: ``<seq>/<seq>.<video>``, the folder's only video, or ``img1/``; else None."""
    seq_dir = Path(seq_dir)
    for suffix in VIDEO_SUFFIXES:
        if (seq_dir / f"{seq_dir.name}{suffix}").is_file():
            return seq_dir / f"{seq_dir.name}{suffix}"
    videos = sorted(f for f in seq_dir.iterdir() if f.suffix.lower() in VIDEO_SUFFIXES)
    if len(videos) == 1:
        return videos[0]
    return seq_dir / "img1" if (seq_dir / "img1").is_dir() else None


def find_labelled_videos(data_dir: str | Path) -> list[Path]:
    """Sequence folders of ``data_dir`` with ``gt/gt.txt`` and frames (see module docstring), sorted by name."""
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise FileNotFoundError(f"data folder not found: {data_dir}")
    seqs = sorted(p for p in data_dir.iterdir()
                  if p.is_dir() and (p / "gt" / "gt.txt").is_file() and frame_source(p) is not None)
    if not seqs:
        raise FileNotFoundError(f"no labelled videos (<seq>/gt/gt.txt with <seq>/<seq>.mp4 or <seq>/img1/) in "
                                f"{data_dir}")
    return seqs


def read_gt(seq_dir: str | Path, classes: Sequence[int] | None = (1,)) -> np.ndarray:
    """(K, 9) label rows of the given classes (column 8, 1-based class id); all rows when ``classes`` is None.

    Rows with fewer than 8 columns have no class and are all kept.
    """
    path = Path(seq_dir) / "gt" / "gt.txt"
    a = np.loadtxt(path, delimiter=",", ndmin=2) if path.stat().st_size else np.zeros((0, 9))
    if a.size and a.shape[1] < 6:
        raise ValueError(f"{path}: rows must be frame,id,x,y,w,h[,conf,class,vis]; got {a.shape[1]} columns")
    if classes is not None and a.size and a.shape[1] >= 8:
        a = a[np.isin(a[:, 7].astype(int), list(classes))]
    if a.size and a.shape[1] < 9:
        a = np.column_stack([a, np.ones((len(a), 9 - a.shape[1]))])
    return a.reshape(-1, 9)


def read_frames(seq_dir_or_source: str | Path) -> Iterator[np.ndarray]:
    """Frames of a sequence folder or of a video / image folder: video frames as uint8 BGR, images unchanged."""
    import cv2

    from ..detectors.tracking import iter_source

    src = Path(seq_dir_or_source)
    if src.is_dir() and src.name != "img1" and (src / "gt").is_dir():
        found = frame_source(src)
        if found is None:
            raise FileNotFoundError(f"no frames (a video or img1/) in {src}")
        src = found
    if src.is_file():
        cap = cv2.VideoCapture(str(src))
        if not cap.isOpened():
            raise FileNotFoundError(f"cannot open the video {src}")
        try:
            while True:
                ok, frame = cap.read()
                if not ok:
                    return
                yield frame
        finally:
            cap.release()
    for _, frame, _ in iter_source(str(src)):
        yield frame


def _seq_info(seq_dir: Path) -> dict[str, str]:
    ini = configparser.ConfigParser()
    ini.read(seq_dir / "seqinfo.ini")
    return dict(ini["Sequence"]) if ini.has_section("Sequence") else {}


def _detect_job(seq_dir: str, out_dir: str, model: str | None, detector_kwargs: dict[str, Any], conf: float,
                classes: tuple[int, ...] | None) -> tuple[str, int, int]:
    """Worker: detect every frame of one sequence and write its MOTChallenge folder; returns (name, frames, dets)."""
    from ..detectors import load_detector
    from ..detectors.base import detect

    seq, out = Path(seq_dir), Path(out_dir) / Path(seq_dir).name
    detector = load_detector(model, **detector_kwargs)
    rows, n, shape = [], 0, (0, 0)
    for n, frame in enumerate(read_frames(seq), 1):
        shape = frame.shape[:2]
        d = detect(detector, frame, conf).astype(float)
        if len(d):
            rows.append(np.column_stack([np.full(len(d), n), -np.ones(len(d)), d[:, :2], d[:, 2:4] - d[:, :2],
                                         d[:, 4], -np.ones((len(d), 3))]))
    (out / "det").mkdir(parents=True, exist_ok=True)
    (out / "gt").mkdir(parents=True, exist_ok=True)
    det = np.concatenate(rows) if rows else np.zeros((0, 10))
    np.savetxt(out / "det" / "det.txt", det, fmt=["%d", "%d"] + ["%.2f"] * 4 + ["%.4f"] + ["%d"] * 3, delimiter=",")
    gt = read_gt(seq, classes)
    np.savetxt(out / "gt" / "gt.txt", gt, fmt=["%d", "%d"] + ["%.2f"] * 4 + ["%d"] * 3, delimiter=",")
    info = _seq_info(seq)
    ini = configparser.ConfigParser()
    ini["Sequence"] = {"name": seq.name, "frameRate": info.get("framerate", "30"), "seqLength": str(n),
                       "imWidth": str(shape[1]), "imHeight": str(shape[0]),
                       "source": str(frame_source(seq).resolve())}
    with open(out / "seqinfo.ini", "w") as f:
        ini.write(f)
    return seq.name, n, len(det)


def parallel_detector_kwargs(model: str | None, detector_kwargs: dict[str, Any] | None, workers: int,
                             backend: str) -> dict[str, Any]:
    """The detector's keyword arguments for jobs that run side by side: the thermal detector's second thread off.

    The thermal detector's ``overlap`` thread only pays where a core is idle. Detection jobs that fill the cores
    (a process pool of at least as many workers as this machine has cores, or Ray tasks, which Ray schedules one per
    CPU) run it on one thread (``overlap=False``; the same detections, tested): with two detector processes on two
    cores the thread cost 2-5 % at 320x256 and 13-19 % at 640x512 (``benchmarks/bench_thermal.py --processes 2``).
    An ``overlap`` the user gave is kept; other detectors are unchanged.
    """
    from ..detectors import model_kind

    kwargs = dict(detector_kwargs or {})
    fills_cores = backend == "ray" or (backend != "serial" and workers > 1 and workers >= (os.cpu_count() or 1))
    if fills_cores and "overlap" not in kwargs and model_kind(model) == "hotspot":
        kwargs["overlap"] = False
    return kwargs


def prepare_detections(data_dir: str | Path, out_dir: str | Path, model: str | None = None,
                       detector_kwargs: dict[str, Any] | None = None, conf: float = 0.05,
                       classes: Sequence[int] | None = (1,), workers: int = 2, progress: bool = True,
                       backend: Any = None) -> Path:
    """Detect on every labelled video of ``data_dir``; write the shared MOTChallenge tree into ``out_dir``.

    Args:
        data_dir: Folder of labelled video sequences (module docstring).
        out_dir: Where ``<seq>/det/det.txt``, ``<seq>/gt/gt.txt`` and ``<seq>/seqinfo.ini`` go.
        model: Detector: None / ``hotspot`` (thermal), ``tophat``, an RF-DETR or YOLO model.
        detector_kwargs: Keyword arguments of the detector (e.g. ``ThermalParams`` fields).
        conf: Keep detections scored at least this (lower than every tracker's ``track_low_thresh``).
        classes: Label classes to score (column 8 of gt.txt); None keeps all.
        workers: Parallel processes (one sequence each); ``<= 1`` runs in this process.
        progress: Show a progress bar.
        backend: Where the per-sequence jobs run (:mod:`akkf_plugin.eval.backends`); None: ``workers`` processes.

    Returns:
        ``out_dir`` as a ``Path``.
    """
    from .backends import make_backend, run_jobs

    seqs = find_labelled_videos(data_dir)
    out_dir = Path(out_dir)
    with nullcontext(backend) if backend is not None else make_backend(None, workers) as runner:
        kwargs = parallel_detector_kwargs(model, detector_kwargs, runner.workers, runner.name)
        jobs = [(str(s), str(out_dir), model, kwargs, float(conf), None if classes is None else tuple(classes))
                for s in seqs]
        run_jobs(_detect_job, jobs, workers, progress, "detecting", runner)
    return out_dir
