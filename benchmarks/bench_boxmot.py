"""Per-frame ``update()`` time of BoxMOT AKKF (``akkf``) against BoxMOT's own ``botsort``, same options and input.

Both trackers get the BoT-SORT option values of the shipped ``akkf`` YAML (``use_cmc=False``,
``use_embeddings=False``) and the same seeded detections (AABB rows ``x1, y1, x2, y2, conf, cls``) at 5, 20, 50
and 90 targets per frame. The two are interleaved in one process frame by frame (alternating which goes first), so
machine load affects both alike; each sequence is repeated and the median over all timed frames is reported.

Swarm scale (issue 11): ``--scale-sizes`` (default 300, 1000, 3000) targets at a fixed density on a growing frame,
6-16 px boxes, 10 % misses (``bench_tracker.swarm_scene``), one pass of ``--scale-frames`` after 10 untimed frames.

The printed output, with the command and its provenance line, goes into ``docs/speed.md`` between the
``<!-- boxmot -->`` markers (not with ``--no-docs``).

Run: ``python benchmarks/bench_boxmot.py [--frames 60] [--repeats 15] [--scale-sizes 300 1000 3000] [--no-docs]``.
"""

from __future__ import annotations

import argparse
import logging
import platform
import time

import numpy as np
from _report import record_run
from boxmot.trackers import TrackerSpec, create_tracker
from boxmot.trackers.config import load_tracker_defaults

TARGETS = (5, 20, 50, 90)
WARMUP_FRAMES = 5  # track births dominate the first frames; they are run but not timed


def scene(n_targets: int, frames: int, seed: int) -> list[np.ndarray]:
    """Seeded (N, 6) detections per frame: moving boxes with jitter, 5 % misses and one false positive per frame."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(40, 1240, (n_targets, 2))
    vel = rng.uniform(-2, 2, (n_targets, 2))
    size = rng.uniform(8, 40, (n_targets, 2))
    out = []
    for f in range(frames):
        centre = pos + vel * f + rng.normal(0, 0.5, (n_targets, 2))
        keep = rng.random(n_targets) > 0.05
        boxes = np.concatenate([centre - size / 2, centre + size / 2], axis=1)[keep]
        conf = rng.uniform(0.3, 0.95, len(boxes))
        fp = rng.uniform(40, 1200, 2)
        rows = np.vstack([np.column_stack([boxes, conf, np.zeros(len(boxes))]), [*fp, *(fp + 10), 0.5, 0]])
        out.append(rows)
    return out


def shared_options() -> tuple[tuple[str, object], ...]:
    """The akkf YAML's values of the keys both trackers have, with CMC and embeddings off."""
    akkf, botsort = load_tracker_defaults("akkf"), load_tracker_defaults("botsort")
    options = {k: v for k, v in akkf.items() if k in botsort}
    options.update(use_cmc=False, use_embeddings=False)
    return tuple(sorted(options.items()))


def bench(n_targets: int, frames: int, repeats: int, make_scene=None, warmup: int = WARMUP_FRAMES) -> dict:
    """Median per-frame update time (ms) of both trackers and the mean output rows, over ``repeats`` runs."""
    make_scene = make_scene or scene
    options = shared_options()
    trackers = {name: create_tracker(TrackerSpec(name, options=options)) for name in ("akkf", "botsort")}
    times: dict[str, list[float]] = {name: [] for name in trackers}
    rows: dict[str, int] = dict.fromkeys(trackers, 0)
    order = list(trackers)
    for rep in range(repeats):
        dets = make_scene(n_targets, frames, seed=rep)
        for tracker in trackers.values():
            tracker.reset()
        for f, d in enumerate(dets):
            order.reverse()  # alternate which tracker runs first
            for name in order:
                t0 = time.perf_counter()
                out = trackers[name].update(d)
                dt = time.perf_counter() - t0
                if f >= warmup:
                    times[name].append(dt)
                    rows[name] += len(out)
    timed = repeats * (frames - warmup)
    result = {f"{name}_ms": 1e3 * float(np.median(t)) for name, t in times.items()}
    result.update({f"{name}_rows": rows[name] / timed for name in trackers})
    result["ratio"] = result["akkf_ms"] / result["botsort_ms"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--sizes", type=int, nargs="*", default=list(TARGETS))
    parser.add_argument("--scale-sizes", type=int, nargs="*", default=[300, 1000, 3000])
    parser.add_argument("--scale-frames", type=int, default=40)
    parser.add_argument("--no-docs", action="store_true", help="only print: leave docs/speed.md as it is")
    args = parser.parse_args()
    record_run("boxmot", "bench_boxmot.py", measure, args)


def measure(args: argparse.Namespace) -> None:
    """Time the small swarms, then the swarm-scale sizes, printing each row as it is measured."""
    logging.disable(logging.INFO)  # BoxMOT logs its parameters at construction
    import boxmot

    print(f"boxmot {boxmot.__version__}, numpy {np.__version__}, python {platform.python_version()}, "
          f"{platform.machine()}; {args.frames} frames x {args.repeats} repeats, first {WARMUP_FRAMES} untimed")
    head = f"{'targets':>7} {'akkf ms':>9} {'botsort ms':>10} {'ratio':>6} {'akkf rows':>9} {'botsort rows':>12}"
    print(head)
    for n in args.sizes:
        print_row(n, bench(n, args.frames, args.repeats))
    if not args.scale_sizes:
        return
    from bench_tracker import swarm_scene

    print(f"\nswarm scale (bench_tracker.swarm_scene): {args.scale_frames} frames after 10 untimed\n{head}")
    akkf_ms = {}
    for n in args.scale_sizes:
        r = bench(n, args.scale_frames + 10, 1, lambda k, f, seed: swarm_scene(k, f, seed + k)[0], warmup=10)
        print_row(n, r)
        akkf_ms[n] = (r["akkf_ms"], r["botsort_ms"])
    lo, hi = min(akkf_ms), max(akkf_ms)
    if hi > lo:
        print(f"growth {lo} -> {hi} targets: akkf {akkf_ms[hi][0] / akkf_ms[lo][0]:.2f}x, "
              f"botsort {akkf_ms[hi][1] / akkf_ms[lo][1]:.2f}x")


def print_row(n: int, r: dict) -> None:
    print(f"{n:>7} {r['akkf_ms']:>9.3f} {r['botsort_ms']:>10.3f} {r['ratio']:>6.3f} "
          f"{r['akkf_rows']:>9.1f} {r['botsort_rows']:>12.1f}", flush=True)


if __name__ == "__main__":
    main()
