"""``akkf ablate DATA_DIR``: the paper's ablations (Table 3, coasting sweep, TFPS on/off) with plots."""

from __future__ import annotations

import argparse
from pathlib import Path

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

__all__ = ("add_parser", "run")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``ablate`` subcommand."""
    p = subparsers.add_parser(
        "ablate", help="ablations: AAMD/PAVB/DMNE combos, coasting sweep, TFPS on/off, FPS-HOTA chart",
        description="Run all 8 AAMD/PAVB/DMNE combinations on BoT-SORT + TFPS without coasting (paper Table 3), "
                    "the coasting sweep tau = 0..5 for the stock filter and AKKF, TFPS on/off, and a comparison "
                    "with stock trackers; print tables, write JSON/CSV and PNG plots.")
    add_sequence_args(p, "folder with one sub-folder per sequence")
    add_backend_args(p)
    p.add_argument("--out", type=Path, default=Path("runs/akkf_ablate"), help="output folder (default: %(default)s)")
    p.add_argument("--compare", nargs="+", default=None,
                   help="trackers of the FPS-HOTA comparison (default: akkf.yaml and stock Ultralytics/BoxMOT)")
    add_comparison_args(p, "row label every other row of its group is compared with (HOTA difference, paired "
                           "bootstrap 95%% interval over sequences); groups without it use their first row")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the ablation groups, print and write them, draw the plots; returns the exit code."""
    from ..eval.ablation import COMPARISON, ablation_settings, run_ablation
    from ..eval.plots import plot_bubble, plot_coasting
    from ..eval.report import format_table, write_results

    if args.compare:
        check_trackers(args.compare, "--compare")
    labels = [s.label for group in ablation_settings(tuple(args.compare or COMPARISON)).values() for s in group]
    if args.baseline is not None and args.baseline not in labels:
        raise CommandError(f"--baseline {args.baseline!r} is not a row of the ablation; rows: {', '.join(labels)}")
    with backend_of(args) as backend:
        data = sequences_dir(args, backend)
        groups = run_ablation(data, workers=args.workers, progress=not args.no_progress,
                              comparison=tuple(args.compare or COMPARISON), backend=backend)
    for group, results in groups.items():
        print(f"\n## {group}\n")
        diffs, base = compare(results, args.baseline if args.baseline in results else None, args)
        print(format_table(results, differences=diffs, baseline=base))
        write_results(results, args.out, stem=f"ablate_{group}", differences=diffs, baseline=base)
    plot_coasting(groups["coasting"], args.out / "hota_vs_coasting.png")
    plot_bubble(groups["comparison"], args.out / "fps_hota_bubble.png")
    print(f"\nwrote tables (JSON/CSV) and plots to {args.out}")
    return 0
