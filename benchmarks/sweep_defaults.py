"""Provisional AKKF filter defaults: a one-at-a-time sweep of alpha, beta, gamma, kappa, eps on train scenes.

The paper gives no values for these five parameters. This script builds a few Anti-UAV410 **train** scenes of the
``hard`` and ``easy`` profiles, runs ``akkf.yaml`` (full pipeline: BoT-SORT + AAMD + PAVB + DMNE + TFPS + coasting)
with each parameter varied over a small grid while the others stay at the base, and ranks settings by the mean of
the two profiles' HOTA. With ``--rounds 2`` the per-parameter winners form a new base and the sweep repeats around
it (coordinate search). Prints one table row per setting and the best values.

    python benchmarks/sweep_defaults.py [--data ../shared/data/antiuav410] [--n-hard 6] [--n-easy 4] [--frames 300]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")

from akkf_plugin.eval.evaluate import TrackerSetting, evaluate  # noqa: E402
from akkf_plugin.eval.scenes import generate_scenes  # noqa: E402

GRID = {
    "alpha": (0.02, 0.05, 0.1, 0.2),
    "beta": (25.0, 100.0, 400.0),
    "gamma": (0.0, 0.25, 0.5, 1.0),
    "kappa": (0.0, 1.0, 4.0),
    "eps": (1.0, 2.0),
}
BASE = {"alpha": 0.05, "beta": 100.0, "gamma": 0.5, "kappa": 1.0, "eps": 1.0}  # the current package defaults


def _label(p: dict) -> str:
    return " ".join(f"{k}={p[k]:g}" for k in GRID)


def sweep_round(base: dict, dirs: dict[str, Path], workers: int, cache: dict) -> list[tuple[dict, dict]]:
    """Evaluate every one-at-a-time neighbour of ``base`` (cached across rounds); returns (params, HOTA by profile)."""
    points = [dict(base)] + [{**base, k: v} for k, vals in GRID.items() for v in vals if v != base[k]]
    todo = [p for p in points if _label(p) not in cache]
    settings = [TrackerSetting.of("akkf.yaml", label=_label(p), **p) for p in todo]
    if settings:
        for prof, d in dirs.items():
            res = evaluate(d, settings, workers=workers, progress=True)
            for p in todo:
                cache.setdefault(_label(p), {})[prof] = res[_label(p)]["HOTA"]
    return [(p, cache[_label(p)]) for p in points]


def main(argv: list[str] | None = None) -> int:
    """Build scenes, run the sweep, print the table and the best values."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[1] / ".." / "shared/data/antiuav410"))
    ap.add_argument("--n-hard", type=int, default=6)
    ap.add_argument("--n-easy", type=int, default=4)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--scenes", default=None, help="folder for the generated scenes (default: a temporary folder)")
    args = ap.parse_args(argv)
    train = Path(args.data) / "train"
    if not train.is_dir():
        print(f"Anti-UAV410 train split not found at {train}", file=sys.stderr)
        return 2
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="akkf_sweep_") as tmp:
        root = Path(args.scenes or tmp)
        dirs = {"hard": root / "hard", "easy": root / "easy"}
        for prof, n in (("hard", args.n_hard), ("easy", args.n_easy)):
            generate_scenes(dirs[prof], train, prof, n, seed=args.seed, n_frames=args.frames)
        cache: dict = {}
        base = dict(BASE)
        for r in range(args.rounds):
            rows = sweep_round(base, dirs, args.workers, cache)
            best_per = {k: max((p for p, _ in rows if all(p[j] == base[j] for j in GRID if j != k)),
                               key=lambda p: _mean(cache[_label(p)]))[k] for k in GRID}
            print(f"\n## round {r + 1}: one-at-a-time around {_label(base)}")
            _print_table(rows)
            base = best_per
        everything = [(dict(zip(GRID, map(float, (kv.split('=')[1] for kv in lab.split())), strict=True)), h)
                      for lab, h in cache.items()]
        best = max(everything, key=lambda ph: _mean(ph[1]))
        refs = [TrackerSetting.of("botsort_tfps_coast.yaml", label="stock KF + TFPS + coast 1"),
                TrackerSetting.of("akkf.yaml", label="AKKF, AAMD/PAVB/DMNE off", aamd=False, pavb=False, dmne=False)]
        ref_hota = {s.label: {p: evaluate(d, [s], workers=1, progress=False)[s.label]["HOTA"] for p, d in dirs.items()}
                    for s in refs}
        print(f"\nall {len(everything)} settings evaluated, best first:")
        _print_table(sorted(everything, key=lambda ph: -_mean(ph[1]))[:10])
        print(f"\nbest: {_label(best[0])}  mean HOTA {_mean(best[1]):.4f}  (base {_mean(cache[_label(BASE)]):.4f})")
        for lab, h in ref_hota.items():
            print(f"reference {lab}: HOTA hard {h['hard']:.4f} easy {h['easy']:.4f} mean {_mean(h):.4f}")
        print(f"scenes: {args.n_hard} hard + {args.n_easy} easy train scenes x {args.frames} frames, seed {args.seed}; "
              f"{time.time() - t0:.0f} s")
    return 0


def _mean(h: dict) -> float:
    return sum(h.values()) / len(h)


def _print_table(rows: list[tuple[dict, dict]]) -> None:
    print("| " + " | ".join(GRID) + " | HOTA hard | HOTA easy | mean |")
    print("|" + "---|" * (len(GRID) + 3))
    for p, h in rows:
        print("| " + " | ".join(f"{p[k]:g}" for k in GRID) + f" | {h['hard']:.4f} | {h['easy']:.4f} | {_mean(h):.4f} |")


if __name__ == "__main__":
    sys.exit(main())
