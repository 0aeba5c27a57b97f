"""Frames per second of the thermal ``hotspot`` detector on real thermal frames, at 320x256 and 640x512.

Frames: the first ``--frames`` of the shipped demo clip (320x256), and the same frames upscaled 2x (640x512). One
process; OpenCV's own threads on this machine's cores. Two settings, taking turns pass by pass: the default (camera
motion and background on the detector's second thread, ``overlap=True``) and everything on one thread
(``overlap=False``); both give the same detections. Each runs once over the frames for warm-up, then ``--repeat``
timed passes on a fresh detector each; the best pass is reported.

    python benchmarks/bench_thermal.py [--frames 300] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import cv2

from akkf_plugin.commands.demo import REAL_CLIPS
from akkf_plugin.detectors import ThermalDetector, ThermalParams
from akkf_plugin.eval.video import find_labelled_videos, read_frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    frames = [f for _, f in zip(range(args.frames), read_frames(find_labelled_videos(REAL_CLIPS)[0]), strict=False)]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, OpenCV threads "
          f"{cv2.getNumThreads()}")
    for scale in (1, 2):
        fr = [cv2.resize(f, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR) for f in frames]
        best = {True: float("inf"), False: float("inf")}
        for _ in range(args.repeat + 1):
            for overlap in best:
                det = ThermalDetector(ThermalParams(overlap=overlap))
                t0 = time.perf_counter()
                for f in fr:
                    det(f)
                best[overlap] = min(best[overlap], time.perf_counter() - t0)
        h, w = fr[0].shape[:2]
        for overlap, label in ((True, "default (overlap)"), (False, "one thread")):
            print(f"{w}x{h} {label}: {len(fr) / best[overlap]:.0f} FPS ({1000 * best[overlap] / len(fr):.2f} ms/frame)")


if __name__ == "__main__":
    main()
