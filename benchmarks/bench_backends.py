"""``akkf eval`` wall time on the process pool, a local Ray and serially: same jobs, identical metrics required.

Builds ``--n-scenes`` Anti-UAV410 val scenes, then runs ``akkf eval`` (the real command, in this process) on them
with four trackers once per backend, ``--workers`` workers each (Ray: a local Ray with that many CPUs, started by the
command and counted in its time), and prints each wall time, the ratio to the process pool and whether every metric
is identical; the table goes into ``docs/evaluation.md`` between the ``<!-- backends -->`` markers.

    python benchmarks/bench_backends.py [--n-scenes 8] [--frames 400] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")

from _report import DOCS, provenance, write_block  # noqa: E402

from akkf_plugin.cli import main as akkf  # noqa: E402
from akkf_plugin.eval.scenes import generate_scenes  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TRACKERS = ("akkf.yaml", "botsort.yaml", "bytetrack.yaml", "akkf_paper.yaml")
KEYS = ("HOTA", "HOTA0", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "FP", "FN", "per_sequence")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO / ".." / "shared" / "data" / "antiuav410")
    ap.add_argument("--n-scenes", type=int, default=8)
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--backends", nargs="+", default=["process", "ray", "serial"])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "scenes"
        generate_scenes(data, args.data / "val", "hard", n_scenes=args.n_scenes, seed=0, n_frames=args.frames)
        times, metrics = {}, {}
        for backend in args.backends:
            out = Path(tmp) / backend
            t0 = time.perf_counter()
            code = akkf(["eval", str(data), "--trackers", *TRACKERS, "--backend", backend, "--workers",
                         str(args.workers), "--no-progress", "--bootstrap", "0", "--out", str(out)])
            times[backend] = time.perf_counter() - t0
            assert code == 0, f"akkf eval --backend {backend} failed"
            data_json = json.loads((out / "results.json").read_text())
            metrics[backend] = {t: {k: data_json[t][k] for k in KEYS} for t in TRACKERS}
    ref = args.backends[0]
    lines = [f"`python benchmarks/bench_backends.py --n-scenes {args.n_scenes} --frames {args.frames} --workers "
             f"{args.workers}`: `akkf eval` of {len(TRACKERS)} trackers on {args.n_scenes} hard val scenes x "
             f"{args.frames} frames, {args.workers} workers ({provenance(sum(times.values()))}; Ray's start-up "
             "included).", "",
             f"| backend | wall s | vs {ref} | metrics identical to {ref} |", "|---|---:|---:|---|"]
    for b in args.backends:
        lines.append(f"| {b} | {times[b]:.1f} | {times[b] / times[ref]:.2f}x | {metrics[b] == metrics[ref]} |")
    text = "\n".join(lines)
    print(text)
    write_block("backends", text, DOCS / "evaluation.md")


if __name__ == "__main__":
    main()
