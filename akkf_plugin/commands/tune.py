"""``akkf tune DATA_DIR``: seeded random search of the AKKF, association and coasting parameters for HOTA."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ._data import add_comparison_args, add_sequence_args, sequences_dir

__all__ = ("add_parser", "run")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``tune`` subcommand."""
    p = subparsers.add_parser(
        "tune", help="random-search AKKF parameters maximizing HOTA on (train) scenes",
        description="Seeded random search (trial 0 = the base config unchanged) over alpha, beta, gamma, kappa, "
                    "eps, aamd_mode, coast_frames and the association keys (match_metric, iou_buffer, "
                    "iou_buffer_lost, gate_thresh); every trial runs on the same detections of DATA_DIR. "
                    "Use train scenes.")
    add_sequence_args(p, "folder with one sub-folder per sequence (train scenes)")
    p.add_argument("--base", default="akkf.yaml", help="tracker config the trials override (default: %(default)s)")
    p.add_argument("--trials", type=int, default=30, help="number of trials incl. the base (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="search seed (default: %(default)s)")
    p.add_argument("--top", type=int, default=10, help="rows to print (default: %(default)s)")
    p.add_argument("--out", type=Path, default=Path("runs/akkf_tune"), help="output folder (default: %(default)s)")
    add_comparison_args(p, "tracker config run on the same data that every trial is compared with (HOTA difference, "
                           "paired bootstrap 95%% interval over sequences; default: trial 0, the base config)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the search, print the best trials, write ``tune.json``; returns the exit code."""
    from ..eval.tune import SEARCH_SPACE, tune

    data = sequences_dir(args)
    rows = tune(data, args.base, args.trials, args.seed, args.workers, progress=not args.no_progress,
                baseline=args.baseline, n_boot=args.bootstrap, boot_seed=args.bootstrap_seed)
    keys = list(SEARCH_SPACE)
    ref = args.baseline or "trial 0"
    compared = args.bootstrap > 0
    print("| trial | " + " | ".join(keys) + " | HOTA | HOTA0 | MOTA | IDF1 |"
          + (f" ΔHOTA vs {ref} [95% CI] |" if compared else ""))
    print("|---|" + "---:|" * (len(keys) + 4) + ("---|" if compared else ""))
    for r in rows[: args.top]:
        vals = [format(r["overrides"][k], "g" if not isinstance(r["overrides"][k], str) else "")
                if k in r["overrides"] else "base" for k in keys]
        metrics = [f"{100 * r[k]:.2f}" for k in ("HOTA", "HOTA0", "MOTA", "IDF1")]
        if compared:
            metrics.append(r["vs_baseline"]["text"] if "vs_baseline" in r else "baseline")
        print(f"| {r['trial']} | " + " | ".join(vals + metrics) + " |")
    best = rows[0]
    print(f"best: trial {best['trial']} {best['overrides'] or '(base config)'} HOTA {100 * best['HOTA']:.2f}"
          + (f", vs {ref}: {best['vs_baseline']['text']}" if "vs_baseline" in best else ""))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "tune.json"
    path.write_text(json.dumps({"base": args.base, "seed": args.seed, "trials": rows}, indent=1))
    print(f"wrote {path}")
    return 0
