"""``akkf eval DATA_DIR --trackers ...``: run trackers on the same detections of every sequence and score them."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._data import add_sequence_args, require_sequences

__all__ = ("add_parser", "run")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``eval`` subcommand."""
    p = subparsers.add_parser(
        "eval", help="evaluate trackers on MOTChallenge sequences (det.txt detections, gt.txt ground truth)",
        description="Run each tracker on the det/det.txt detections of every sequence folder in DATA_DIR, score it "
                    "with TrackEval (HOTA, HOTA0, MOTA, IDF1, ...), print a table and write JSON and CSV. "
                    "Trackers: Ultralytics config names or YAML paths (akkf.yaml, botsort.yaml, bytetrack.yaml, "
                    "ocsort.yaml, ...) and BoxMOT trackers as bm:<name> (bm:botsort, bm:bytetrack, ...).")
    add_sequence_args(p, "folder with one sub-folder per sequence")
    p.add_argument("--trackers", nargs="+", default=["akkf.yaml", "botsort.yaml", "bytetrack.yaml"],
                   help="tracker names (default: %(default)s)")
    p.add_argument("--out", type=Path, default=Path("runs/akkf_eval"), help="output folder (default: %(default)s)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Evaluate, print the table, write ``results.json`` and ``results.csv``; returns the exit code."""
    from ..eval.evaluate import TrackerSetting, evaluate
    from ..eval.report import format_table, write_results

    require_sequences(args.data_dir)
    results = evaluate(args.data_dir, [TrackerSetting.of(t) for t in args.trackers], workers=args.workers,
                       progress=not args.no_progress)
    print(format_table(results))
    jpath, cpath = write_results(results, args.out)
    print(f"wrote {jpath} and {cpath}")
    return 0
