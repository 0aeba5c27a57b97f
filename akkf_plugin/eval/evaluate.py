"""Run tracker configs on the det.txt detections of MOTChallenge sequences and score them with TrackEval.

``DATA_DIR`` holds one folder per sequence (``<seq>/seqinfo.ini``, ``<seq>/gt/gt.txt``, ``<seq>/det/det.txt``, as
written by :mod:`akkf_plugin.eval.scenes`, or by :func:`akkf_plugin.eval.video.prepare_detections` from labelled
videos, whose ``seqinfo.ini`` key ``source`` names the frames: Ultralytics trackers then get each frame's pixels
for their camera-motion compensation, as in ``akkf track``). Every tracker sees the same detections. Each
(tracker, sequence) pair is one job; jobs run serially, in ``workers`` spawned processes or as Ray tasks
(:mod:`akkf_plugin.eval.backends`); each job builds a fresh tracker and is deterministic, and results are collected in
job order, so a parallel run equals a serial one. As with any ``spawn`` pool, a script calling :func:`evaluate` with
``workers > 1`` needs an ``if __name__ == "__main__":`` guard.
"""

from __future__ import annotations

import configparser
import pickle
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..console import WarningTally, add_counts, merge
from ..runner import mot_rows
from .backends import Backend, run_jobs
from .metrics import score
from .trackers import make_tracker

__all__ = ("Sequence", "TrackerSetting", "evaluate", "find_sequences", "load_sequence", "run_jobs", "run_sequence")

_REPEATS_NOTE = "[akkf: repeats in every sequence are counted and summarized at the end; --verbose shows each]"


@dataclass(frozen=True)
class TrackerSetting:
    """One tracker to evaluate: a display ``label``, a tracker ``name`` and its key ``overrides``.

    ``overrides`` is a tuple of ``(key, value)`` pairs so the setting is hashable and picklable.
    """

    label: str
    name: str
    overrides: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def of(cls, name: str, label: str | None = None, **overrides: Any) -> TrackerSetting:
        """A setting from a name and keyword overrides; the label defaults to the name."""
        return cls(label or name, name, tuple(sorted(overrides.items())))


@dataclass
class Sequence:
    """One loaded sequence.

    Attributes:
        name: Folder name.
        gt: (K, 9) rows ``frame, id, x, y, w, h, 1, 1, 1`` (1-based, top-left px).
        frames: ``n_frames`` arrays, (N, 6) ``x1, y1, x2, y2, conf, cls`` per frame (cls 0).
        width: Frame width (px).
        height: Frame height (px).
        source: The video or image folder the detections came from (None: detections only, no pixels).
    """

    name: str
    gt: np.ndarray
    frames: list[np.ndarray] = field(repr=False)
    width: int = 640
    height: int = 512
    source: str | None = None


def find_sequences(data_dir: str | Path) -> list[Path]:
    """Sequence folders of ``data_dir`` (those with ``det/det.txt``), sorted by name."""
    seqs = sorted(p for p in Path(data_dir).iterdir() if (p / "det" / "det.txt").is_file())
    if not seqs:
        raise FileNotFoundError(f"no sequences (<seq>/det/det.txt) in {data_dir}")
    return seqs


def _read_rows(path: Path, cols: int) -> np.ndarray:
    a = np.loadtxt(path, delimiter=",", ndmin=2) if path.stat().st_size else np.zeros((0, cols))
    return a.reshape(-1, a.shape[1] if a.size else cols)


def load_sequence(seq_dir: str | Path) -> Sequence:
    """Read a MOTChallenge sequence folder; missing ``gt/gt.txt`` gives an empty ground truth."""
    seq_dir = Path(seq_dir)
    ini = configparser.ConfigParser()
    ini.read(seq_dir / "seqinfo.ini")
    info = ini["Sequence"] if ini.has_section("Sequence") else {}
    dets = _read_rows(seq_dir / "det" / "det.txt", 10)
    gt_path = seq_dir / "gt" / "gt.txt"
    gt = _read_rows(gt_path, 9) if gt_path.is_file() else np.zeros((0, 9))
    n = int(info.get("seqLength", max(dets[:, 0].max(initial=0), gt[:, 0].max(initial=0))))
    xyxy = np.column_stack([dets[:, 2:4], dets[:, 2:4] + dets[:, 4:6], dets[:, 6], np.zeros(len(dets))])
    frame_of = dets[:, 0].astype(int)
    frames = [xyxy[frame_of == f] for f in range(1, n + 1)]
    return Sequence(seq_dir.name, gt, frames, int(info.get("imWidth", 640)), int(info.get("imHeight", 512)),
                    info.get("source"))


def _images(seq: Sequence) -> Any:
    """The sequence's frames as 8-bit BGR (None per frame when it has no pixels)."""
    import itertools

    if seq.source is None:
        return itertools.repeat(None)
    from ..detectors.base import display_bgr
    from .video import read_frames

    return itertools.chain((display_bgr(f) for f in read_frames(seq.source)), itertools.repeat(None))


def _state_kib(obj: Any) -> float | None:
    """Size of the tracker's pickled state in KiB, a proxy for its memory; None if it cannot be pickled."""
    try:
        return len(pickle.dumps(obj)) / 1024
    except (pickle.PicklingError, TypeError, AttributeError):
        return None


def run_sequence(setting: TrackerSetting, seq: Sequence, show_warnings: str = "none") -> dict[str, Any]:
    """Run one tracker on one sequence.

    Per-frame warnings (Ultralytics' GMC on textureless frames, NaN/inf detections dropped) are counted in a
    :class:`~akkf_plugin.console.WarningTally` that shows ``show_warnings`` of them (``"none"``, ``"first"``; all
    with ``AKKF_VERBOSE=1``).

    Returns:
        ``res``: (M, 7) rows ``frame, id, x, y, w, h, conf`` (1-based frames, top-left px, coasted boxes included);
        ``update_s``: (n_frames,) seconds spent in the tracker's update per frame; ``state_kib``: the pickled size
        of the tracker after the last frame (None if not picklable); ``warnings``: the counts
        (:meth:`~akkf_plugin.console.WarningTally.as_dict`).
    """
    tracker = make_tracker(setting.name, dict(setting.overrides), (seq.height, seq.width))
    rows, times = [], np.zeros(len(seq.frames))
    with WarningTally(show_warnings, note=_REPEATS_NOTE) as tally:
        for i, (dets, image) in enumerate(zip(seq.frames, _images(seq), strict=False)):  # _images never ends
            prepared = tracker.prepare(dets)
            t0 = time.perf_counter()
            out = tracker.update(prepared, image)
            times[i] = time.perf_counter() - t0
            if len(out):
                rows.append(mot_rows(out, i + 1))
    res = np.vstack(rows) if rows else np.zeros((0, 7))
    return {"res": res, "update_s": times, "state_kib": _state_kib(tracker.tracker), "warnings": tally.as_dict()}


def _job(setting: TrackerSetting, seq_dir: str, show_warnings: str = "none") -> dict[str, Any]:
    """Worker entry point: load one sequence and run one tracker on it."""
    return run_sequence(setting, load_sequence(seq_dir), show_warnings)


def evaluate(data_dir: str | Path, settings: Iterable[TrackerSetting], workers: int = 2,
             progress: bool = True, backend: Backend | None = None) -> dict[str, dict[str, Any]]:
    """Run every tracker setting on every sequence of ``data_dir`` and score it.

    The jobs run on ``backend`` (:mod:`akkf_plugin.eval.backends`: serial, process pool or Ray), by default a
    process pool of ``workers`` (serial for 1); every backend gives the same result.

    Returns:
        ``{label: {HOTA, HOTA0, DetA, AssA, MOTA, IDF1, IDSW, FP, FN, frames, fps, ms_per_frame, state_kib, name,
        overrides, per_sequence, warnings, tracks}}`` where ``frames`` is the frames tracked over every sequence (each
        sequence's ``seqLength``), ``fps`` those frames divided by the total time in tracker updates,
        ``state_kib`` the mean pickled tracker size, ``per_sequence`` the per-sequence metrics, ``warnings`` the
        per-frame warnings counted over the sequences (:func:`akkf_plugin.console.merge`; also added to the running
        ``akkf`` command's count) and ``tracks`` the ``{sequence: (M, 7) array}`` tracker output (not written to
        JSON).
    """
    settings = list(settings)
    labels = [s.label for s in settings]
    if len(set(labels)) != len(labels):
        raise ValueError(f"tracker labels must be unique; got {labels}")
    seq_dirs = find_sequences(data_dir)
    gt = {p.name: load_sequence(p).gt for p in seq_dirs}
    # the first sequence of each tracker shows the first per-frame warning of each kind; all are counted
    jobs = [(s, str(p), "first" if i == 0 else "none") for s in settings for i, p in enumerate(seq_dirs)]
    outs = iter(run_jobs(_job, jobs, workers, progress, "tracking", backend))
    results = {}
    for s in settings:
        runs = {p.name: next(outs) for p in seq_dirs}
        tracks = {k: v["res"] for k, v in runs.items()}
        total_s = sum(float(v["update_s"].sum()) for v in runs.values())
        n_frames = sum(len(v["update_s"]) for v in runs.values())
        sizes = [v["state_kib"] for v in runs.values() if v["state_kib"] is not None]
        metrics = score(gt, tracks)
        results[s.label] = {**metrics, "name": s.name, "overrides": dict(s.overrides), "frames": n_frames,
                            "fps": n_frames / total_s if total_s > 0 else float("inf"),
                            "ms_per_frame": 1000 * total_s / max(n_frames, 1),
                            "state_kib": float(np.mean(sizes)) if sizes else None, "tracks": tracks,
                            "warnings": merge(v["warnings"] for v in runs.values())}
        add_counts(results[s.label]["warnings"])  # for the summary of a running akkf command
    return results
