"""Frames per second of the thermal ``hotspot`` detector on real thermal frames, at 320x256 and 640x512.

Frames: the first ``--frames`` of the shipped demo clip (320x256), and the same frames upscaled 2x (640x512). One
process; OpenCV's own threads on this machine's cores. Two settings, taking turns pass by pass: the default (camera
motion and background on the detector's second thread, ``overlap=True``) and everything on one thread
(``overlap=False``); both give the same detections. Each runs once over the frames for warm-up, then ``--repeat``
timed passes on a fresh detector each; the best pass is reported.

``--swarm N`` (default 50) also times 640x512 frames with N drones in view: warm blobs of 5-12 px flying a grid
formation and crossing streams over a panning, cloudy sky with sensor noise, 16-bit (``akkf_plugin.eval.render``).

``--detector-args`` times another detector setting (a JSON object, a preset such as ``swarm_sky`` or a ``.json``
file, as ``akkf track`` takes it) in both settings instead of the default.

``--cv-threads N`` sets OpenCV's own threads first (``cv2.setNumThreads``). ``akkf track`` and ``akkf eval`` import
Ultralytics, which sets them to 0 (OpenCV runs its functions on the calling thread) at import: ``--cv-threads 0``
times the detector as they run it. Left out, OpenCV keeps its default (one thread per core).

``--processes N`` runs the same measurement in N processes at once (as a process-pool ``akkf eval`` runs detectors)
and prints each process's figures: what the second thread gives when the cores are already busy.

    python benchmarks/bench_thermal.py [--frames 300] [--repeat 3] [--processes 1] [--swarm 50] [--detector-args X]
        [--cv-threads N]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor

import cv2
import numpy as np

from akkf_plugin.commands.demo import REAL_CLIPS
from akkf_plugin.detectors import ThermalDetector
from akkf_plugin.eval.render import VideoModel, render_frames
from akkf_plugin.eval.video import find_labelled_videos, read_frames


def swarm_frames(n_drones: int, n_frames: int) -> list[np.ndarray]:
    """640x512 16-bit frames with ``n_drones`` drones in view (half a grid formation, half two crossing streams)."""
    rng = np.random.default_rng(0)
    half = n_drones // 2
    cols = int(np.ceil(np.sqrt(half)))
    grid = np.array([(80 + 28 * (k % cols), 60 + 26 * (k // cols)) for k in range(half)], float)
    stream = np.column_stack([rng.uniform(40, 600, n_drones - half), rng.uniform(300, 480, n_drones - half)])
    heading = np.where(np.arange(n_drones - half)[:, None] % 2, (-1.5, -0.4), (1.5, -0.3))
    size = rng.uniform(5, 12, (n_drones, 2))
    rows = []
    for t in range(n_frames):
        centres = np.concatenate([grid + (1.2 * t, 0.3 * t), (stream + heading * t) % (600, 480) + (20, 16)])
        rows += [(t + 1, k + 1, cx - w / 2, cy - h / 2, w, h) for k, ((cx, cy), (w, h)) in
                 enumerate(zip(centres, size, strict=True))]
    model = VideoModel(background="clouds", pan=(0.6, 0.15), jitter=0.2)
    return list(render_frames(np.array(rows), n_frames, 640, 512, model, rng))


def measure(n_frames: int, repeat: int, swarm: int = 0, config: str | None = None,
            cv_threads: int | None = None) -> list[str]:
    """The report lines of one process: FPS of both settings at both frame sizes (and on the swarm frames).

    ``config``: a detector config (``--detector-args``) timed instead of the default detector; ``cv_threads``:
    OpenCV's own threads (None: its default).
    """
    if cv_threads is not None:
        cv2.setNumThreads(cv_threads)
    frames = [f for _, f in zip(range(n_frames), read_frames(find_labelled_videos(REAL_CLIPS)[0]), strict=False)]
    lines = []
    sets = [(f"real clip x{scale}", [cv2.resize(f, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
                                     for f in frames]) for scale in (1, 2)]
    if swarm:
        sets.append((f"{swarm} drones in view, 16-bit", swarm_frames(swarm, min(n_frames, 150))))
    for name, fr in sets:
        best = {True: float("inf"), False: float("inf")}
        for _ in range(repeat + 1):
            for overlap in best:
                det = ThermalDetector.from_config(config or {}, overlap=overlap)
                t0 = time.perf_counter()
                for f in fr:
                    det(f)
                best[overlap] = min(best[overlap], time.perf_counter() - t0)
        h, w = fr[0].shape[:2]
        for overlap, label in ((True, "default (overlap)"), (False, "one thread")):
            lines.append(f"{w}x{h} {name}, {label}: {len(fr) / best[overlap]:.0f} FPS "
                         f"({1000 * best[overlap] / len(fr):.2f} ms/frame)")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--processes", type=int, default=1, help="measure in this many processes at once")
    ap.add_argument("--swarm", type=int, default=50, help="drones in view on the swarm frames (0: skip them)")
    ap.add_argument("--detector-args", default=None, help="detector config to time (JSON object, preset or file)")
    ap.add_argument("--cv-threads", type=int, default=None,
                    help="OpenCV's own threads (0: none, as under akkf track; default: OpenCV's)")
    args = ap.parse_args()
    if args.cv_threads is not None:
        cv2.setNumThreads(args.cv_threads)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, OpenCV threads "
          f"{cv2.getNumThreads()}; detector: {args.detector_args or 'default'}")
    if args.processes <= 1:
        print("\n".join(measure(args.frames, args.repeat, args.swarm, args.detector_args, args.cv_threads)))
        return
    with ProcessPoolExecutor(args.processes) as pool:
        reports = list(pool.map(measure, [args.frames] * args.processes, [args.repeat] * args.processes,
                                [args.swarm] * args.processes, [args.detector_args] * args.processes,
                                [args.cv_threads] * args.processes))
    for k, lines in enumerate(reports):
        print(f"process {k + 1} of {args.processes} (all at once):")
        print("\n".join(f"  {line}" for line in lines))


if __name__ == "__main__":
    main()
