"""``akkf eval DATA_DIR --trackers ...``: run trackers on the same detections of every sequence and score them.

DATA_DIR holds MOTChallenge sequences with detections (``akkf scenes``) or labelled videos (``svanstrom_ir/val``,
your own footage): then ``--detector`` (default ``hotspot``) runs once over the frames and every tracker sees its
detections. ``--results DIR`` instead scores existing ``akkf track`` output (``DIR/<seq>.txt``) against the labels.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from . import CommandError
from ._data import (
    add_backend_args,
    add_comparison_args,
    add_sequence_args,
    backend_of,
    check_trackers,
    compare,
    sequences_dir,
)

__all__ = ("add_parser", "run", "score_results_dir")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``eval`` subcommand."""
    p = subparsers.add_parser(
        "eval", help="evaluate detector + trackers on labelled videos or det.txt sequences (HOTA, MOTA, IDF1)",
        description="Run each tracker on the detections of every sequence in DATA_DIR (det/det.txt, or a "
                    "detector's output on labelled videos), score it with TrackEval (HOTA, HOTA0, MOTA, IDF1, ...), "
                    "print a table and write JSON and CSV. Trackers: Ultralytics config names or YAML paths "
                    "(akkf.yaml, botsort.yaml, bytetrack.yaml, ...) and BoxMOT trackers as bm:<name>.")
    add_sequence_args(p, "folder with one sub-folder per sequence")
    add_backend_args(p)
    p.add_argument("--trackers", nargs="+", default=["akkf.yaml", "botsort.yaml", "bytetrack.yaml"],
                   help="tracker names (default: %(default)s)")
    p.add_argument("--results", type=Path, default=None,
                   help="score existing tracker output instead: a folder of <seq>.txt MOT files (akkf track --out)")
    p.add_argument("--per-sequence", action="store_true", help="also print a per-sequence table")
    add_comparison_args(p, "tracker every other is compared with: HOTA difference and its paired bootstrap 95%% "
                           "interval over sequences (default: the first of --trackers)")
    p.add_argument("--out", type=Path, default=Path("runs/akkf_eval"), help="output folder (default: %(default)s)")
    p.add_argument("--report", type=Path, default=None, metavar="DIR",
                   help="also write DIR/report.html (opens offline, images embedded) and its PNGs: summary table, "
                        "per-sequence ΔHOTA against --baseline with 95%% intervals, HOTA/DetA/AssA against alpha, "
                        "and frames with ground truth and tracker boxes for video data")
    p.add_argument("--report-frames", type=int, default=4, metavar="N",
                   help="frames drawn in the report (default: %(default)s; 0: none)")
    p.set_defaults(func=run)
    return p


def score_results_dir(data_dir: Path, results_dir: Path, classes: list[int] | None) -> dict:
    """Metrics of the ``<seq>.txt`` MOT files in ``results_dir`` against the labels of ``data_dir``'s sequences.

    The result holds the rows read as ``tracks`` (``{sequence: (M, >=6) array}``), as :func:`evaluate`'s do.

    A sequence without a result file scores as empty output (every label missed); a result file without a
    sequence is an error.
    """
    from ..eval.metrics import score
    from ..eval.video import read_gt

    if not results_dir.is_dir():
        raise CommandError(f"results folder not found: {results_dir}")
    seqs = sorted(p for p in data_dir.iterdir() if (p / "gt" / "gt.txt").is_file())
    if not seqs:
        raise CommandError(f"no labelled sequences (<seq>/gt/gt.txt) in {data_dir}")
    gt = {p.name: read_gt(p, classes) for p in seqs}
    files = sorted(results_dir.glob("*.txt"))
    unknown = [f.name for f in files if f.stem not in gt]
    if unknown:
        raise CommandError(f"result files with no labelled sequence in {data_dir}: {', '.join(unknown)}")
    res = {}
    for f in files:
        rows = np.loadtxt(f, delimiter=",", ndmin=2) if f.stat().st_size else np.zeros((0, 10))
        if rows.size and rows.shape[1] < 6:
            raise CommandError(f"{f}: rows must be frame,id,x,y,w,h,...; got {rows.shape[1]} columns")
        res[f.stem] = rows.reshape(-1, rows.shape[1] if rows.size else 10)
    try:
        return {**score(gt, res), "tracks": res}
    except ValueError as e:
        raise CommandError(f"{results_dir}: {e}") from None


def _per_sequence_table(results: dict) -> str:
    from ..eval.report import _fmt

    keys = ("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN")
    lines = ["| tracker | sequence | " + " | ".join(keys) + " |", "|---|---|" + "---:|" * len(keys)]
    for label, r in results.items():
        for seq, m in r["per_sequence"].items():
            lines.append(f"| {label} | {seq} | " + " | ".join(_fmt(k, m[k]) for k in keys) + " |")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Evaluate, print the table, write ``results.json`` and ``results.csv``; returns the exit code."""
    from ..eval.evaluate import TrackerSetting, evaluate
    from ..eval.report import format_table, write_results

    diffs = base = None
    data = args.data_dir
    if args.results is not None:
        metrics = score_results_dir(args.data_dir, args.results, None if args.classes == [0] else args.classes)
        results = {str(args.results): {**metrics, "fps": None, "ms_per_frame": None, "state_kib": None}}
        print(format_table(results, keys=("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN")))
    else:
        if args.baseline is not None and args.baseline not in args.trackers:
            raise CommandError(f"--baseline {args.baseline!r} is not one of --trackers: {', '.join(args.trackers)}")
        check_trackers(args.trackers)
        with backend_of(args) as backend:
            data = sequences_dir(args, backend)
            results = evaluate(data, [TrackerSetting.of(t) for t in args.trackers], workers=args.workers,
                               progress=not args.no_progress, backend=backend)
        diffs, base = compare(results, args.baseline, args)
        print(format_table(results, differences=diffs, baseline=base))
        if diffs:
            print("ΔHOTA: points of HOTA against the baseline, 95% paired bootstrap interval over the "
                  f"{len(next(iter(results.values()))['per_sequence'])} sequences; ~0: the interval contains 0")
    if args.per_sequence:
        print()
        print(_per_sequence_table(results))
    jpath, cpath = write_results(results, args.out, differences=diffs, baseline=base)
    print(f"wrote {jpath} and {cpath}")
    if args.report is not None:
        from ..eval.report import write_report

        source = f"--results {args.results}" if args.results is not None else f"trackers {', '.join(results)}"
        html = write_report(results, args.report, data, differences=diffs, baseline=base,
                            title=f"akkf eval: {args.data_dir}", n_frames=args.report_frames,
                            classes=None if args.classes == [0] else tuple(args.classes),
                            notes=(f"data: {args.data_dir} ({len(next(iter(results.values()))['per_sequence'])} "
                                   f"sequences); {source}",))
        print(f"wrote {html} (and its PNGs)")
    return 0
