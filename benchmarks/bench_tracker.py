"""Per-frame ``update()`` time of the AKKF trackers against stock Ultralytics BOTSORT on the same detections.

Seeded scenes with 5, 20, 50 and 90 targets per frame (constant-velocity targets, 12-40 px boxes, jitter, 5% misses,
two false positives per frame). All trackers run with GMC off (no images: camera-motion estimation costs the same
for all and would dominate). ``akkf_paper.yaml``: AAMD + PAVB + DMNE, TFPS, coasting 1, IoU association (the paper's
pipeline); ``akkf.yaml``: the shipped defaults (buffered-IoU association, see README).

The trackers are interleaved frame by frame (the order rotating every frame) over several passes in one process;
each ratio is of median per-frame times against stock BOTSORT.
Usage: ``python benchmarks/bench_tracker.py [--frames 300] [--passes 5] [--configs akkf_paper.yaml akkf.yaml]``.
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import time

os.environ.setdefault("YOLO_OFFLINE", "1")

import numpy as np

from akkf_plugin.runner import build_tracker, to_boxes


def scene(n_targets: int, n_frames: int, seed: int = 0) -> list[np.ndarray]:
    """Per-frame (N, 6) detections ``x1, y1, x2, y2, conf, cls`` for ``n_targets`` moving targets."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform([40, 40], [600, 470], (n_targets, 2))
    vel = rng.normal(0, 1.5, (n_targets, 2))
    size = rng.uniform(12, 40, (n_targets, 2))
    frames = []
    for _ in range(n_frames):
        pos = pos + vel
        vel[(pos[:, 0] < 20) | (pos[:, 0] > 620), 0] *= -1
        vel[(pos[:, 1] < 20) | (pos[:, 1] > 492), 1] *= -1
        seen = rng.random(n_targets) > 0.05
        c = pos[seen] + rng.normal(0, 0.5, (seen.sum(), 2))
        wh = size[seen] * rng.normal(1, 0.03, (seen.sum(), 2))
        conf = rng.uniform(0.3, 0.95, seen.sum())
        fp_c = rng.uniform([0, 0], [640, 512], (2, 2))
        fp = np.c_[fp_c - 5, fp_c + 5, rng.uniform(0.15, 0.5, 2), np.zeros(2)]
        det = np.c_[c - wh / 2, c + wh / 2, conf, np.zeros(len(c))]
        frames.append(np.vstack([det, fp]).astype(np.float32))
    return frames


def time_trackers(names: list[str], frames: list[np.ndarray], passes: int) -> dict[str, np.ndarray]:
    """Per-frame seconds of each named tracker config over all passes, interleaved frame by frame."""
    boxes = [to_boxes(f) for f in frames]
    times: dict[str, list[float]] = {n: [] for n in names}
    for p in range(passes):
        trackers = [(n, build_tracker(n, gmc_method="none")) for n in names]
        gc.collect()
        for k, b in enumerate(boxes):
            shift = (k + p) % len(trackers)
            for name, tracker in trackers[shift:] + trackers[:shift]:
                t0 = time.perf_counter()
                tracker.update(b)
                times[name].append(time.perf_counter() - t0)
    return {n: np.asarray(t) for n, t in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--passes", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 20, 50, 90])
    parser.add_argument("--configs", nargs="+", default=["akkf_paper.yaml", "akkf.yaml"])
    args = parser.parse_args()
    print(f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numpy {np.__version__}; median ms per update(), ratio to botsort")
    names = ["botsort.yaml", *args.configs]
    print(f"{'targets':>7} " + " ".join(f"{n:>22}" for n in names) + "  " + " ".join(f"{'ratio ' + n:>24}"
                                                                                  for n in args.configs))
    for n in args.sizes:
        frames = scene(n, args.frames, seed=n)
        time_trackers(names, frames[:30], 1)  # warm-up
        med = {k: float(np.median(v)) for k, v in time_trackers(names, frames, args.passes).items()}
        ratios = [med[c] / med["botsort.yaml"] for c in args.configs]
        print(f"{n:>7} " + " ".join(f"{1e3 * med[k]:>22.3f}" for k in names) + "  "
              + " ".join(f"{r:>24.3f}" for r in ratios))


if __name__ == "__main__":
    main()
