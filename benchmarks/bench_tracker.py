"""Per-frame ``update()`` time of the AKKF trackers against stock Ultralytics BOTSORT on the same detections.

Seeded scenes with 5, 20, 50 and 90 targets per frame (constant-velocity targets, 12-40 px boxes, jitter, 5% misses,
two false positives per frame). All trackers run with GMC off (no images: camera-motion estimation costs the same
for all and would dominate). ``akkf_paper.yaml``: AAMD + PAVB + DMNE, TFPS, coasting 1, IoU association (the paper's
pipeline); ``akkf.yaml``: the shipped defaults (buffered-IoU association, see docs/method.md).

Swarm scale (issue 11, ``--scale-sizes``, default 300, 1000 and 3000 targets): the same target density as 90 targets
in 640 x 512 on a frame that grows with the swarm (1920 x 1080 holds about 900), 6-16 px boxes, 10 % misses; the
growth factor of each config from the smallest to the largest of these sizes is printed too.

Small swarms: the trackers are interleaved frame by frame (the order rotating every frame) over several passes in one
process, so VM noise hits all alike. Swarm scale: each tracker runs the whole scene alone in each pass (the order
rotating every pass; the sizes take turns pass by pass, so the machine's drift does not fall on one size), because
there one tracker's working set (thousands of track objects) evicts the other's from
the caches between interleaved frames, which no user's single-tracker pipeline does; ``--scale-interleaved``
measures it interleaved too. Each ratio is of median per-frame times against stock BOTSORT.
The printed output, with the command and its provenance line, goes into ``docs/speed.md`` between the
``<!-- tracker -->`` markers (not with ``--no-docs``); the README's speed table is ``bench_peers.py``'s.
Usage: ``python benchmarks/bench_tracker.py [--frames 300] [--passes 5] [--configs akkf_paper.yaml akkf.yaml]
[--scale-sizes 300 1000 3000] [--scale-frames 40] [--scale-passes 3] [--scale-interleaved] [--no-docs]``.
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import time

os.environ.setdefault("YOLO_OFFLINE", "1")

import numpy as np
from _report import record_run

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


def swarm_scene(n_targets: int, n_frames: int, seed: int = 0) -> tuple[list[np.ndarray], tuple[int, int]]:
    """Detections of a swarm at a fixed density (90 targets per 640 x 512), and the (h, w) of the 16:9 frame."""
    rng = np.random.default_rng(seed)
    area = n_targets * 640 * 512 / 90
    width = np.sqrt(area * 16 / 9)
    height = area / width
    pos = rng.uniform([20, 20], [width - 20, height - 20], (n_targets, 2))
    vel = rng.normal(0, 1.5, (n_targets, 2))
    size = rng.uniform(6, 16, (n_targets, 2))
    frames = []
    for _ in range(n_frames):
        pos = pos + vel
        vel[(pos[:, 0] < 10) | (pos[:, 0] > width - 10), 0] *= -1
        vel[(pos[:, 1] < 10) | (pos[:, 1] > height - 10), 1] *= -1
        seen = rng.random(n_targets) > 0.1
        c = pos[seen] + rng.normal(0, 0.5, (seen.sum(), 2))
        wh = size[seen] * rng.normal(1, 0.03, (seen.sum(), 2))
        conf = rng.uniform(0.3, 0.95, seen.sum())
        frames.append(np.c_[c - wh / 2, c + wh / 2, conf, np.zeros(len(c))].astype(np.float32))
    return frames, (int(height) + 1, int(width) + 1)


def time_trackers(
    names: list[str], frames: list[np.ndarray], passes: int, shape: tuple[int, int] = (512, 640),
    interleave: bool = True, first_pass: int = 0,
) -> dict[str, np.ndarray]:
    """Per-frame seconds of each named tracker config over all passes.

    ``interleave``: the trackers take turns frame by frame (the order rotating every frame), so all see the same
    machine; otherwise each runs the whole scene alone, the order rotating every pass (``first_pass``: the index of
    the first, for callers that run one pass at a time).
    """
    boxes = [to_boxes(f, shape) for f in frames]
    times: dict[str, list[float]] = {n: [] for n in names}
    for p in range(first_pass, first_pass + passes):
        trackers = [(n, build_tracker(n, gmc_method="none")) for n in names]
        gc.collect()
        if interleave:
            for k, b in enumerate(boxes):
                shift = (k + p) % len(trackers)
                for name, tracker in trackers[shift:] + trackers[:shift]:
                    t0 = time.perf_counter()
                    tracker.update(b)
                    times[name].append(time.perf_counter() - t0)
            continue
        shift = p % len(trackers)
        for name, tracker in trackers[shift:] + trackers[:shift]:
            gc.collect()
            for b in boxes:
                t0 = time.perf_counter()
                tracker.update(b)
                times[name].append(time.perf_counter() - t0)
    return {n: np.asarray(t) for n, t in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--passes", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="*", default=[5, 20, 50, 90])
    parser.add_argument("--configs", nargs="+", default=["akkf_paper.yaml", "akkf.yaml"])
    parser.add_argument("--scale-sizes", type=int, nargs="*", default=[300, 1000, 3000])
    parser.add_argument("--scale-frames", type=int, default=40, help="frames per swarm-scale pass (10 more warm up)")
    parser.add_argument("--scale-passes", type=int, default=3,
                        help="passes over the swarm-scale sizes (the sizes take turns; tracker order rotating)")
    parser.add_argument("--scale-interleaved", action="store_true",
                        help="swarm scale interleaved frame by frame too (default: each tracker runs the scene alone)")
    parser.add_argument("--no-docs", action="store_true", help="only print: leave docs/speed.md as it is")
    args = parser.parse_args()
    record_run("tracker", "bench_tracker.py", measure, args)


def measure(args: argparse.Namespace) -> None:
    """Time the small swarms, then the swarm-scale sizes, printing each row as it is measured."""
    print(f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numpy {np.__version__}; median ms per update(), ratio to botsort")
    names = ["botsort.yaml", *args.configs]
    header = (f"{'targets':>7} " + " ".join(f"{n:>22}" for n in names) + "  "
              + " ".join(f"{'ratio ' + n:>24}" for n in args.configs))
    print(header)
    for n in args.sizes:
        frames = scene(n, args.frames, seed=n)
        time_trackers(names, frames[:30], 1)  # warm-up
        print_row(n, names, args.configs, time_trackers(names, frames, args.passes))
    if not args.scale_sizes:
        return
    print(f"\nswarm scale: {90 / (640 * 512) * 1e6:.0f} targets per megapixel, 6-16 px boxes, 10 % misses; "
          f"median of {args.scale_frames} frames after 10 warm-up frames x {args.scale_passes} passes, "
          + ("interleaved" if args.scale_interleaved else "each tracker alone"))
    print(header)
    # the sizes take turns pass by pass, so a drift of the machine's speed does not fall on one size (the growth)
    scenes = {n: swarm_scene(n, args.scale_frames + 10, seed=n) for n in args.scale_sizes}
    warm = {n: {k: [] for k in names} for n in args.scale_sizes}
    for p in range(args.scale_passes):
        for n, (frames, shape) in scenes.items():
            times = time_trackers(names, frames, 1, shape, interleave=args.scale_interleaved, first_pass=p)
            for k, v in times.items():
                warm[n][k].append(v[10:])
    medians = {}
    for n, (_, shape) in scenes.items():
        medians[n] = print_row(n, names, args.configs, {k: np.concatenate(v) for k, v in warm[n].items()},
                               f" ({shape[1]}x{shape[0]})")
    lo, hi = min(medians), max(medians)
    if hi > lo:
        print(f"growth {lo} -> {hi} targets ({hi / lo:.1f}x): "
              + ", ".join(f"{k} {medians[hi][k] / medians[lo][k]:.2f}x" for k in names))


def print_row(n: int, names: list[str], configs: list[str], times: dict[str, np.ndarray], note: str = "") -> dict:
    """Print one size's medians (ms) and ratios to botsort; returns the medians in seconds."""
    med = {k: float(np.median(v)) for k, v in times.items()}
    ratios = [med[c] / med["botsort.yaml"] for c in configs]
    print(f"{n:>7} " + " ".join(f"{1e3 * med[k]:>22.3f}" for k in names) + "  "
          + " ".join(f"{r:>24.3f}" for r in ratios) + note, flush=True)
    return med


if __name__ == "__main__":
    main()
