"""Per-frame ``update()`` time of the AKKF tracker against stock Ultralytics BOTSORT on the same detections.

Seeded scenes with 5, 20, 50 and 90 targets per frame (constant-velocity targets, 12-40 px boxes, jitter, 5% misses,
two false positives per frame). Both trackers run with GMC off (no images: camera-motion estimation costs the same
for both and would dominate). AKKF runs the full pipeline: AAMD + PAVB + DMNE, TFPS, coasting 1.

The two trackers are interleaved frame by frame (order alternating ABBA) over several passes in one process; the
ratio is of the median per-frame times. Usage: ``python benchmarks/bench_tracker.py [--frames 300] [--passes 5]``.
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


def time_pair(frames: list[np.ndarray], passes: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Per-frame seconds of (AKKF, stock BOTSORT) over all passes, and AKKF's number of output rows."""
    boxes = [to_boxes(f) for f in frames]
    t_akkf, t_stock, rows = [], [], 0
    for p in range(passes):
        akkf = build_tracker("akkf.yaml", gmc_method="none")
        stock = build_tracker("botsort.yaml", gmc_method="none")
        gc.collect()
        for k, b in enumerate(boxes):
            order = ((akkf, t_akkf), (stock, t_stock)) if (k + p) % 2 == 0 else ((stock, t_stock), (akkf, t_akkf))
            for tracker, sink in order:
                t0 = time.perf_counter()
                out = tracker.update(b)
                sink.append(time.perf_counter() - t0)
                if tracker is akkf:
                    rows += len(out)
    return np.asarray(t_akkf), np.asarray(t_stock), rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--passes", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 20, 50, 90])
    args = parser.parse_args()
    print(f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numpy {np.__version__}")
    print(f"{'targets':>7} {'akkf ms/frame':>14} {'botsort ms/frame':>17} {'ratio':>6}")
    for n in args.sizes:
        frames = scene(n, args.frames, seed=n)
        time_pair(frames[:30], 1)  # warm-up
        a, s, _ = time_pair(frames, args.passes)
        ratio = np.median(a) / np.median(s)
        print(f"{n:>7} {1e3 * np.median(a):>14.3f} {1e3 * np.median(s):>17.3f} {ratio:>6.3f}")


if __name__ == "__main__":
    main()
