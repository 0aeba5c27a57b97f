"""ms per ``update()`` of AKKF on both hosts beside the peers a user would compare it with, in one run, one table.

Columns: Ultralytics ``akkf.yaml`` and stock ``botsort.yaml``; BoxMOT ``akkf`` and ``botsort`` (Python); BoxMOT's
native C++ ``botsort`` and ``bytetrack`` (``TrackerSpec(name, backend="cpp")``; BoxMOT builds them on first use with
cmake, OpenCV and Eigen: ``apt-get install cmake libopencv-dev libeigen3-dev``; without them those columns are
skipped with a note). Every tracker gets the same seeded swarm detections (``bench_tracker.swarm_scene``: a fixed
density of 90 targets per 640 x 512 on a frame that grows with the swarm, 6-16 px boxes, 10 % misses), GMC/CMC and
ReID off. Each tracker runs each scene alone, once per pass (the order rotating pass by pass); each pass gives the
median of its timed frames (after 10 untimed ones), and the best pass is reported: a shared machine's speed changes
within minutes (on the 2-core VM by up to 40 %), and a slow spell then lands on whichever tracker ran in it.

``--profile N [N ...]``: for those sizes, where the time of one Ultralytics and one BoxMOT ``akkf`` update goes
(cProfile, the top functions by own time), to see what per-track Python work remains on the hot path, and how much
of BoxMOT ``akkf``'s ``update()`` is BoxMOT's own ``BaseTracker.update`` around the tracker's kernel.

``--stages N [N ...]``: for those sizes, the wall time of each stage of one ``update()`` on both sides (us per frame,
without the profiler): the methods each side's frame calls in its order (:data:`STAGES`), timed by a wrapper on the
tracker instance (a few tenths of a microsecond each), and the rest of ``update()`` around them; the mean over the
timed frames of the pass (of ``--passes``) whose ``update()`` total was least, for the same reason as above.

The run's output is written into docs/speed.md between its ``<!-- peers -->`` markers (not with ``--no-docs``), and
the README's small table of the compiled peers is cut from it.

Run: ``python benchmarks/bench_peers.py [--sizes 5 20 50 90 300 1000] [--frames 60] [--passes 5] [--profile 5 50]
[--stages 5 50 1000] [--no-docs]``.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import io
import logging
import os
import pstats
import sys
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from _report import provenance, record_run, sync_readme
from bench_tracker import swarm_scene

from akkf_plugin.runner import build_tracker, to_boxes

WARMUP = 10
COLUMNS = ("UL akkf.yaml", "UL botsort", "BoxMOT akkf", "BoxMOT botsort", "BoxMOT C++ botsort", "BoxMOT C++ bytetrack")
# The stages of one update(), in the order each side's frame calls them: akkf_plugin's AKKF.update (Ultralytics) and
# AKKFBotSort._track_detections (BoxMOT's kernel; BoxMOT's BaseTracker.update around it is the rest of its update()).
STAGES = {
    "UL akkf.yaml": ("_frame_detections", "_split_tracked", "multi_predict", "_pre_first_associate",
                     "_first_association", "_post_first_association", "_second_association",
                     "_unconfirmed_association", "_init_new_tracks", "_remove_stale_lost", "_merge_pools",
                     "_format_output"),
    "BoxMOT akkf": ("_split_rows", "_create_detections", "_separate_tracks", "_first_association",
                    "_second_association", "_handle_unconfirmed_tracks", "_initialize_new_tracks",
                    "_update_track_states", "_prepare_output"),
}


def _boxmot(name: str, backend: str = "python"):
    from boxmot.trackers import TrackerSpec, create_tracker
    from boxmot.trackers.config import load_tracker_defaults

    options = {"use_cmc": False} if "use_cmc" in load_tracker_defaults(name) else {}
    if "use_embeddings" in load_tracker_defaults(name):
        options["use_embeddings"] = False
    return create_tracker(TrackerSpec(name, backend=backend, options=tuple(sorted(options.items()))))


def makers() -> tuple[dict, list[str]]:
    """Column -> (factory, input converter); and notes on skipped columns."""
    logging.disable(logging.INFO)  # BoxMOT logs its parameters at construction
    cols = {
        "UL akkf.yaml": (lambda: build_tracker("akkf.yaml", gmc_method="none"), "ultralytics"),
        "UL botsort": (lambda: build_tracker("botsort.yaml", gmc_method="none"), "ultralytics"),
        "BoxMOT akkf": (lambda: _boxmot("akkf"), "rows"),
        "BoxMOT botsort": (lambda: _boxmot("botsort"), "rows"),
    }
    notes = []
    for name in ("botsort", "bytetrack"):
        try:
            _boxmot(name, "cpp").update(np.zeros((0, 6), np.float32), np.zeros((64, 64, 3), np.uint8))
            cols[f"BoxMOT C++ {name}"] = (lambda n=name: _boxmot(n, "cpp"), "rows")
        except Exception as e:  # noqa: BLE001  (reported: the column is skipped with the reason)
            notes.append(f"BoxMOT C++ {name} skipped: {type(e).__name__}: {str(e).splitlines()[0][:160]}")
    return cols, notes


def _inputs(kind: str, frames: list[np.ndarray], shape: tuple[int, int]) -> list[tuple]:
    """Each frame's ``update()`` arguments for a tracker of ``kind``: Ultralytics ``(Boxes,)``; BoxMOT ``(rows, img)``.

    The image is one blank frame, shared.
    """
    if kind == "ultralytics":
        return [(to_boxes(f, shape),) for f in frames]
    img = np.zeros((*shape, 3), np.uint8)
    return [(f, img) for f in frames]


def run_one(factory, kind: str, frames: list[np.ndarray], shape: tuple[int, int]) -> list[float]:
    """Seconds per update of a fresh tracker over ``frames`` (the first WARMUP untimed)."""
    tracker = factory()
    inputs = _inputs(kind, frames, shape)
    gc.collect()
    out = []
    for k, x in enumerate(inputs):
        t0 = time.perf_counter()
        tracker.update(*x)
        if k >= WARMUP:
            out.append(time.perf_counter() - t0)
    return out


def profile(factory, kind: str, frames, shape, top: int = 12) -> str:
    """cProfile of the timed frames of one tracker: the ``top`` functions by own time."""
    tracker = factory()
    inputs = _inputs(kind, frames, shape)
    for x in inputs[:WARMUP]:
        tracker.update(*x)
    prof = cProfile.Profile()
    prof.enable()
    for x in inputs[WARMUP:]:
        tracker.update(*x)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    return "\n".join(ln for ln in buf.getvalue().splitlines() if ln.strip())


def boxmot_split(factory, frames, shape) -> tuple[float, float]:
    """Median ms per frame of a BoxMOT tracker's whole ``update()`` and of its kernel ``_track_detections`` alone.

    The difference is BoxMOT's own ``BaseTracker.update`` around the kernel (input parsing and validation, class-id
    encoding, output checks and packing), which every Python tracker in BoxMOT pays.
    """
    tracker = factory()
    kernel, inner = tracker._track_detections, []

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        out = kernel(*args, **kwargs)
        inner.append(time.perf_counter() - t0)
        return out

    tracker._track_detections = timed
    outer = run_one(lambda: tracker, "rows", frames, shape)
    return 1e3 * float(np.median(outer)), 1e3 * float(np.median(inner[WARMUP:]))


def stage_times(column: str, factory, kind: str, frames, shape) -> dict[str, float]:
    """Mean us per timed frame of each of ``STAGES[column]`` in one tracker's run, and of the whole ``update()``.

    Each stage is wrapped on the tracker instance (its class is untouched); ``"rest"`` is ``update()`` less the
    stages: the frame's own lines, and for BoxMOT its ``BaseTracker.update`` around the kernel.
    """
    tracker, spent = factory(), {}

    def timed(name: str, method):
        def run(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0
        return run

    inputs = _inputs(kind, frames, shape)
    for k, x in enumerate(inputs):
        if k == WARMUP:
            for name in STAGES[column]:  # wrapped after the untimed frames: they are not counted
                setattr(tracker, name, timed(name, getattr(tracker, name)))
        t0 = time.perf_counter()
        tracker.update(*x)
        if k >= WARMUP:
            spent["update()"] = spent.get("update()", 0.0) + time.perf_counter() - t0
    frames_timed = len(inputs) - WARMUP
    out = {name: 1e6 * spent.get(name, 0.0) / frames_timed for name in (*STAGES[column], "update()")}
    out["rest"] = out["update()"] - sum(out[name] for name in STAGES[column])
    return out


def stage_table(n: int, cols: dict, frames, shape, passes: int) -> str:
    """The stages of both sides at ``n`` targets as a Markdown table: us per frame and share of ``update()``.

    Each side's stages are those of its quickest of ``passes`` passes (the least ``update()`` total).
    """
    lines = [f"stages at {n} targets: us per frame, the mean of {len(frames) - WARMUP} frames of the quickest of "
             f"{passes} passes (share of update())",
             "| UL akkf.yaml stage | us | share | BoxMOT akkf stage | us | share |", "|---|---:|---:|---|---:|---:|"]
    sides = []
    for column in STAGES:
        times = min((stage_times(column, *cols[column], frames, shape) for _ in range(passes)),
                    key=lambda t: t["update()"])
        whole = times["update()"]
        order = (*STAGES[column], "rest", "update()")
        sides.append([(f"`{name}`" if name in STAGES[column] else name, f"{times[name]:.1f}",
                       f"{100 * times[name] / whole:.0f} %") for name in order])
    for k in range(max(len(side) for side in sides)):
        cells = [cell for side in sides for cell in (side[k] if k < len(side) else ("", "", ""))]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def measure(args: argparse.Namespace) -> None:
    """Print the table (a row per size as soon as it is done), the notes, the provenance and the profiles."""
    start = time.time()
    cols, notes = makers()
    scenes = {}
    print(f"ms per update(), the best of {args.passes} passes' medians of {args.frames} frames; swarm detections "
          "(6-16 px, 10 % misses), GMC and ReID off")
    print("| targets | " + " | ".join(COLUMNS) + " | UL akkf / C++ botsort | BoxMOT akkf / UL akkf |")
    print("|---:|" + "---:|" * (len(COLUMNS) + 2), flush=True)
    for n in args.sizes:  # a row as soon as its size is done; the tracker order rotates pass by pass
        scenes[n] = frames, shape = swarm_scene(n, args.frames + WARMUP, seed=n)
        times = {c: [] for c in cols}
        for p in range(args.passes):
            names = list(cols)
            for c in names[p % len(names):] + names[: p % len(names)]:
                times[c].append(float(np.median(run_one(*cols[c], frames, shape))))
        med = {c: 1e3 * min(t) for c, t in times.items()}  # the best pass's median
        cells = [f"{med[c]:.2f}" if c in med else "-" for c in COLUMNS]
        cpp = med.get("BoxMOT C++ botsort")
        ratio_cpp = f"{med['UL akkf.yaml'] / cpp:.2f}x" if cpp else "-"
        print(f"| {n} | " + " | ".join(cells) + f" | {ratio_cpp} | {med['BoxMOT akkf'] / med['UL akkf.yaml']:.2f}x |",
              flush=True)
    for note in notes:
        print(f"note: {note}")
    print(provenance(time.time() - start))
    for n in args.profile:
        frames, shape = scenes.get(n) or swarm_scene(n, args.frames + WARMUP, seed=n)
        whole, kernel = boxmot_split(cols["BoxMOT akkf"][0], frames, shape)
        print(f"\nBoxMOT akkf at {n} targets: update() {whole:.3f} ms, of which its kernel _track_detections "
              f"{kernel:.3f} ms and BoxMOT's BaseTracker.update around it {whole - kernel:.3f} ms")
        for c in ("UL akkf.yaml", "BoxMOT akkf"):
            print(f"\nprofile: {c} at {n} targets ({args.frames} frames)\n" + profile(*cols[c], frames, shape))
    for n in args.stages:
        frames, shape = scenes.get(n) or swarm_scene(n, args.frames + WARMUP, seed=n)
        print("\n" + stage_table(n, cols, frames, shape, args.passes))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 20, 50, 90, 300, 1000])
    ap.add_argument("--frames", type=int, default=60, help="timed frames per pass (10 more run first, untimed)")
    ap.add_argument("--passes", type=int, default=5)
    ap.add_argument("--profile", type=int, nargs="*", default=[], help="sizes to profile")
    ap.add_argument("--stages", type=int, nargs="*", default=[], help="sizes to time stage by stage")
    ap.add_argument("--no-docs", action="store_true", help="only print: leave docs/speed.md and the README")
    args = ap.parse_args()
    if record_run("peers", "bench_peers.py", measure, args):
        sync_readme("peers")


if __name__ == "__main__":
    main()
