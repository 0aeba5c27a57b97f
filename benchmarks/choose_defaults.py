"""Choose the defaults of ``trackers_cfg/akkf.yaml``: tune on train scenes, check every choice on val scenes.

1. Builds Anti-UAV410 **train** swarm scenes (easy + hard profiles) and runs ``akkf tune``'s seeded random search
   over the filter (alpha, beta, gamma, kappa, eps, aamd_mode), association (match_metric, iou_buffer,
   iou_buffer_lost, gate_thresh) and coast_frames, starting from the paper's pipeline (``akkf_paper.yaml``).
2. On **val** scenes (both profiles, other seed) evaluates the best trial against variants that remove one choice
   at a time: each AKKF component off, the other AAMD mode, plain IoU association, the Mahalanobis gate; plus the
   paper's pipeline and stock trackers. A component earns its place only if removing it lowers val HOTA.
3. Greedy rounds on val: the variant that raises the mean val HOTA of the two profiles most is applied, and the
   variants of the new configuration are evaluated again, until no variant helps (at most ``--rounds``); the result
   is printed as the YAML defaults.
4. Writes the tables to ``docs/defaults.md`` (nothing there is typed by hand).

    python benchmarks/choose_defaults.py [--trials 60] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")

from akkf_plugin.eval.evaluate import TrackerSetting, evaluate  # noqa: E402
from akkf_plugin.eval.scenes import generate_scenes  # noqa: E402
from akkf_plugin.eval.tune import SEARCH_SPACE, tune  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PROFILES = ("easy", "hard")


def scenes(root: Path, data: Path, split: str, n: int, frames: int, seed: int) -> Path:
    """Both profiles' scenes of one split under ``root/split``."""
    out = root / split
    for profile in PROFILES:
        generate_scenes(out, data / split, profile, n_scenes=n, seed=seed, n_frames=frames)
    return out


def variants(best: dict, name: str = "tuned", stock: bool = True) -> list[TrackerSetting]:
    """The tuned config and the one-choice-removed variants evaluated on val."""
    tuned = dict(best)
    rows = [(name, tuned)]
    for comp in ("aamd", "pavb", "dmne"):
        rows.append((f"tuned, {comp} off", {**tuned, comp: False}))
    rows.append(("tuned, AKKF off (stock-equivalent filter)", {**tuned, "aamd": False, "pavb": False, "dmne": False}))
    other = "always" if tuned.get("aamd_mode", "always") == "unobserved" else "unobserved"
    rows.append((f"tuned, aamd_mode {other}", {**tuned, "aamd_mode": other}))
    rows.append(("tuned, plain IoU association", {**tuned, "match_metric": "iou", "iou_buffer": 0.0,
                                                  "iou_buffer_lost": 0.0}))
    rows.append(("tuned, maha gate (gate_thresh 50)", {**tuned, "match_metric": "maha", "gate_thresh": 50.0}))
    settings = [TrackerSetting.of("akkf_paper.yaml", label=label.replace("tuned", name, 1), **ov) for label, ov in rows]
    if stock:
        settings += [TrackerSetting.of(n, label=n) for n in ("akkf_paper.yaml", "botsort_tfps_coast.yaml",
                                                              "botsort.yaml", "bytetrack.yaml")]
    return settings


def decide(current: dict, results: dict, name: str) -> tuple[dict | None, list[str]]:
    """The variant with the largest mean val HOTA gain over ``current`` (None if none), and a note per variant."""
    mean = {label: sum(results[p][label]["HOTA"] for p in PROFILES) / len(PROFILES) for label in results[PROFILES[0]]}
    best_gain, best_overrides, notes = 0.0, None, []
    for s in variants(current, name, stock=False)[1:]:
        gain = mean[s.label] - mean[name]
        notes.append(f"- `{s.label}`: mean val HOTA {100 * gain:+.2f}")
        if gain > best_gain:
            best_gain, best_overrides = gain, dict(s.overrides)
    return best_overrides, notes


def table(results: dict, keys=("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW")) -> str:
    """Markdown table, metrics in percent."""
    lines = ["| tracker | " + " | ".join(keys) + " |", "|---|" + "---:|" * len(keys)]
    for label, r in results.items():
        vals = [f"{r[k]:.0f}" if k == "IDSW" else f"{100 * r[k]:.2f}" for k in keys]
        lines.append(f"| {label} | " + " | ".join(vals) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO / ".." / "shared" / "data" / "antiuav410")
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train-scenes", type=int, default=6, help="per profile")
    ap.add_argument("--val-scenes", type=int, default=8, help="per profile")
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=4, help="greedy val rounds at most")
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "defaults.md")
    args = ap.parse_args()
    t0 = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        train = scenes(Path(tmp), args.data, "train", args.train_scenes, args.frames, args.seed)
        rows = tune(train, "akkf_paper.yaml", args.trials, args.seed, args.workers, progress=False)
        best = rows[0]["overrides"]
        base = next(r for r in rows if r["trial"] == 0)
        for profile in PROFILES:
            generate_scenes(Path(tmp) / f"val-{profile}", args.data / "val", profile, n_scenes=args.val_scenes,
                            seed=args.seed + 1, n_frames=args.frames)
        current, rounds = dict(best), []
        for r in range(1, args.rounds + 1):
            name = "tuned" if r == 1 else f"round {r}"
            results = {p: evaluate(Path(tmp) / f"val-{p}", variants(current, name, stock=r == 1),
                                   workers=args.workers, progress=False) for p in PROFILES}
            change, notes = decide(current, results, name)
            rounds.append((name, dict(current), results, notes, change))
            if change is None:
                break
            current = change
    lines = [
        "# How the defaults of `akkf.yaml` were chosen",
        "",
        f"Generated by `python benchmarks/choose_defaults.py --trials {args.trials} --seed {args.seed}` "
        f"({platform.machine()}, {os.cpu_count()} cores, {time.time() - t0:.0f} s). Do not edit by hand.",
        "",
        f"Train: {args.train_scenes} easy + {args.train_scenes} hard Anti-UAV410 train scenes x {args.frames} frames; "
        f"random search of {args.trials} trials (trial 0 = `akkf_paper.yaml`) over {', '.join(SEARCH_SPACE)}.",
        "",
        f"- trial 0 (paper pipeline): train HOTA {100 * base['HOTA']:.2f}",
        f"- best trial {rows[0]['trial']}: train HOTA {100 * rows[0]['HOTA']:.2f}, overrides:",
        "",
        "```yaml",
        *[f"{k}: {v}" for k, v in best.items()],
        "```",
        "",
        "Top 5 trials (train HOTA): " + ", ".join(f"#{r['trial']} {100 * r['HOTA']:.2f}" for r in rows[:5]),
    ]
    for name, config, results, notes, change in rounds:
        lines += ["", f"## Val, {name}: {args.val_scenes} scenes x {args.frames} frames per profile, seed "
                  f"{args.seed + 1}", ""]
        if name != "tuned":
            lines += ["Configuration: " + ", ".join(f"`{k}: {v}`" for k, v in config.items() if best.get(k) != v)
                      + " changed from the tuned trial.", ""]
        for profile in PROFILES:
            lines += [f"{profile} profile:", "", table(results[profile]), ""]
        lines += [f"Variants against `{name}` (mean of the two profiles):", "", *notes, "",
                  "Applied: " + (", ".join(f"`{k}: {v}`" for k, v in change.items() if config.get(k) != v)
                                 if change else "nothing (no variant helps): final."), ""]
    lines += ["## Final defaults", "", "Written to `akkf_plugin/config.py` (and by `tools/write_configs.py` to "
              "`akkf.yaml`):", "", "```yaml", *[f"{k}: {v}" for k, v in current.items()], "```"]
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
