"""``akkf tune DATA_DIR``: Optuna search (TPE by default) of the AKKF, association and coasting parameters for HOTA.

Writes to ``--out``: ``tune.json`` (every finished trial), ``trials.csv``, ``best.yaml`` (a ready tracker config: the
base config with the best trial's values, validated by building the tracker), ``history.png`` and
``importance.png`` (Optuna's optimization history and parameter importances). With ``--storage`` the study is
persisted and a second run with the same ``--storage`` and ``--study-name`` resumes it (``--trials`` is the total).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

from . import CommandError
from ._data import (
    add_backend_args,
    add_comparison_args,
    add_sequence_args,
    backend_of,
    check_trackers,
    sequences_dir,
)

__all__ = ("add_parser", "run", "write_best_yaml")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``tune`` subcommand."""
    p = subparsers.add_parser(
        "tune", help="search AKKF parameters maximizing HOTA on (train) scenes: Optuna TPE, resumable",
        description="Optuna search (seeded TPE, or random) over alpha, beta, gamma, kappa, eps, size_noise, "
                    "aamd_mode, coast_frames, coast_min_hit_rate and the association keys (match_metric, iou_buffer, "
                    "iou_buffer_lost, gate_thresh, lost_cascade, lost_buffer_reach), "
                    "ranges from the packaged BoxMOT akkf.yaml; trial 0 is the base config unchanged; every trial "
                    "runs on the same detections of DATA_DIR. Use train scenes.")
    add_sequence_args(p, "folder with one sub-folder per sequence (train scenes)")
    add_backend_args(p)
    p.add_argument("--base", default="akkf.yaml", help="tracker config the trials override (default: %(default)s)")
    p.add_argument("--trials", type=int, default=30,
                   help="trials in the study in all, incl. trial 0 and those of a resumed study (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="search seed (default: %(default)s)")
    p.add_argument("--sampler", choices=("tpe", "random", "gp"), default="tpe",
                   help="Optuna sampler: tpe, random, or gp (Gaussian process) (default: %(default)s)")
    p.add_argument("--storage", default=None,
                   help="Optuna storage URL, e.g. sqlite:///study.db: persists the study; an existing study resumes")
    p.add_argument("--study-name", default="akkf-tune", help="study name in --storage (default: %(default)s)")
    p.add_argument("--objectives", nargs="+", choices=("HOTA", "fps"), default=["HOTA"],
                   help="HOTA, or HOTA fps for a multi-objective search with a Pareto front (default: HOTA)")
    p.add_argument("--prune", action="store_true",
                   help="stop hopeless trials early on their partial HOTA over the first sequences (median pruner)")
    p.add_argument("--keys", nargs="+", default=None, metavar="KEY",
                   help="searched keys instead of the default ones (any key with a range in the BoxMOT akkf.yaml)")
    p.add_argument("--add-keys", nargs="+", default=[], metavar="KEY",
                   help="also search these keys, e.g. track_high_thresh new_track_thresh for another detector")
    p.add_argument("--top", type=int, default=10, help="rows to print (default: %(default)s)")
    p.add_argument("--out", type=Path, default=Path("runs/akkf_tune"), help="output folder (default: %(default)s)")
    add_comparison_args(p, "tracker config run on the same data that every trial is compared with (HOTA difference, "
                           "paired bootstrap 95%% interval over sequences; default: trial 0, the base config)")
    p.set_defaults(func=run)
    return p


def write_best_yaml(base: str, params: dict[str, Any], path: Path) -> Path:
    """The base tracker YAML with ``params`` set, validated by building the tracker from the written file."""
    import yaml
    from ultralytics.utils import YAML
    from ultralytics.utils.checks import check_yaml

    from ..integrations.ultralytics_callbacks import resolve_tracker
    from ..runner import build_tracker

    cfg = YAML.load(check_yaml(resolve_tracker(base)))
    cfg.update(params)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = f"# best trial of akkf tune over {base}: {', '.join(f'{k}={v}' for k, v in params.items())}\n"
    path.write_text(header + yaml.safe_dump(cfg, sort_keys=False))
    build_tracker(path, gmc_method="none")  # raises ConfigError naming the key if anything is invalid
    return path


def _write_trials_csv(study: Any, path: Path) -> None:
    keys = sorted({k for t in study.trials for k in t.params})
    attrs = ("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "fps")
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["number", "state", *attrs, *keys])
        for t in study.trials:
            w.writerow([t.number, t.state.name, *(t.user_attrs.get(a, "") for a in attrs),
                        *(t.params.get(k, "") for k in keys)])


def _write_plots(study: Any, out: Path, multi: bool) -> list[Path]:
    """Optimization history and parameter importances (of HOTA) as PNG; skipped with a note if not computable."""
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna.visualization import matplotlib as ovm

    written = []
    target = {"target": lambda t: t.values[0], "target_name": "HOTA"} if multi else {}
    for name, plot in (("history.png", ovm.plot_optimization_history), ("importance.png", ovm.plot_param_importances)):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # Optuna marks its matplotlib plots experimental
                ax = plot(study, **target)
        except (ValueError, RuntimeError, ZeroDivisionError) as e:
            print(f"{name} not written: {e}", file=sys.stderr)
            continue
        fig = ax.figure if hasattr(ax, "figure") else ax.flat[0].figure
        fig.set_size_inches(8, 5)
        fig.tight_layout()
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        written.append(out / name)
    return written


def _print_table(rows: list[dict], keys: list[str], top: int, ref: str | None, objectives: list[str]) -> None:
    compared = ref is not None
    print("| trial | " + " | ".join(keys) + " | HOTA | HOTA0 | MOTA | IDF1 | fps |"
          + (f" ΔHOTA vs {ref} [95% CI] |" if compared else ""))
    print("|---|" + "---:|" * (len(keys) + 5) + ("---|" if compared else ""))
    for r in rows[:top]:
        vals = [f"{r['params'][k]:.4g}" if isinstance(r["params"].get(k), float) else str(r["params"].get(k, "-"))
                for k in keys]
        if r["pruned"]:
            metrics = [f"pruned ({100 * r['HOTA']:.2f} partial)", "-", "-", "-", "-"]
        else:
            metrics = [f"{100 * r[k]:.2f}" for k in ("HOTA", "HOTA0", "MOTA", "IDF1")] + [f"{r['fps']:.0f}"]
        if compared:
            metrics.append(r["vs_baseline"]["text"] if "vs_baseline" in r else "baseline" if not r["pruned"] else "-")
        print(f"| {r['trial']} | " + " | ".join(vals + metrics) + " |")


def run(args: argparse.Namespace) -> int:
    """Run the search, print the best trials, write the files; returns the exit code (130 after Ctrl-C)."""
    from ..eval.backends import MissingExtraError
    from ..eval.tune import SEARCH_KEYS, TuneInterrupted, tune

    if args.prune and len(args.objectives) > 1:
        raise CommandError("--prune needs a single objective (Optuna cannot prune multi-objective trials)")
    if args.trials < 1:
        raise CommandError(f"--trials must be at least 1; got {args.trials}")
    check_trackers([args.base], "--base")
    if args.baseline is not None:
        check_trackers([args.baseline], "--baseline")
    keys = list(dict.fromkeys([*(args.keys or SEARCH_KEYS), *args.add_keys]))
    code = 0
    try:
        with backend_of(args) as backend:
            data = sequences_dir(args, backend)
            result = tune(data, args.base, args.trials, args.seed, args.workers, progress=not args.no_progress,
                          baseline=args.baseline, n_boot=args.bootstrap, boot_seed=args.bootstrap_seed,
                          sampler=args.sampler, storage=args.storage, study_name=args.study_name,
                          objectives=args.objectives, prune=args.prune, backend=backend, keys=keys)
    except TuneInterrupted as e:
        result, code = e.result, 130
        print(f"interrupted: {len(result.rows)} finished trials kept"
              + (f" in {args.storage} (study '{args.study_name}'): rerun the same command to resume"
                 if args.storage else ""), file=sys.stderr)
    except (MissingExtraError, ValueError) as e:
        raise CommandError(str(e)) from None
    rows = result.rows
    if not rows:
        return code or 1
    ref = None if args.bootstrap <= 0 or code else (args.baseline or "trial 0")
    _print_table(rows, keys, args.top, ref, args.objectives)
    best = next(r for r in rows if not r["pruned"])
    print(f"best: trial {best['trial']} {best['overrides'] or '(base config)'} HOTA {100 * best['HOTA']:.2f}"
          + (f", vs {ref}: {best['vs_baseline']['text']}" if "vs_baseline" in best else ""))
    if result.pareto:
        front = sorted((r for r in rows if r["trial"] in result.pareto), key=lambda r: -r["HOTA"])
        print("Pareto front (HOTA, fps): " + ", ".join(f"trial {r['trial']} ({100 * r['HOTA']:.2f}, {r['fps']:.0f})"
                                                       for r in front))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "tune.json"
    path.write_text(json.dumps({"base": args.base, "seed": args.seed, "sampler": args.sampler,
                                "objectives": args.objectives, "pareto": result.pareto, "trials": rows}, indent=1))
    _write_trials_csv(result.study, args.out / "trials.csv")
    yaml_path = write_best_yaml(args.base, best["params"], args.out / "best.yaml")
    plots = _write_plots(result.study, args.out, len(args.objectives) > 1)
    print(f"wrote {path}, {args.out / 'trials.csv'}, {yaml_path}" + "".join(f", {p}" for p in plots))
    return code
