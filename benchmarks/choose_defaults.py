"""Choose the defaults of ``trackers_cfg/akkf.yaml``: tune on train scenes, decide on val with confidence intervals.

1. Builds Anti-UAV410 **train** swarm scenes (easy, hard and dense profiles; the dense ones at their own 300-frame
   length) and runs ``akkf tune``'s seeded search (Optuna TPE) over the filter (alpha, beta, gamma, kappa, eps,
   aamd_mode, size_noise), association (match_metric, iou_buffer, iou_buffer_lost, gate_thresh, lost_cascade,
   lost_buffer_reach) and coasting (coast_frames, coast_min_hit_rate), starting from the paper's pipeline
   (``akkf_paper.yaml``).
2. On **val** scenes (every profile, other seed) evaluates the shipped configuration against candidates that change
   one choice: the best train trial, each AKKF component flipped, the other AAMD mode, coasting one frame shorter or
   longer, the measurement noise of the box size (``size_noise`` 0.05, 0.1, 0.2, 0.4), plain IoU association, the
   Mahalanobis gate, the dense-swarm association (``lost_cascade``, a spacing
   bound ``lost_buffer_reach``), coasting gated by the track's hit rate (``coast_min_hit_rate`` 0, 0.4, 0.5, 0.6;
   from ungated coasting with two more coasted frames); plus the paper's pipeline and stock trackers.
3. Each candidate's HOTA difference to the current configuration gets a paired bootstrap 95 % interval over the val
   scenes (resampled within each profile; the statistic is the mean over the profiles,
   :func:`akkf_plugin.eval.compare.paired_bootstrap`). **A choice changes only on an interval that excludes 0**: the
   candidate with the largest significant gain is applied and the candidates of the new configuration are evaluated
   again (at most ``--rounds``). A candidate whose interval contains 0 changes nothing: the shipped value stays,
   because a default changes only on evidence; one whose interval is below 0 shows the current choice earns its place.
   The coasting rows (``coast_frames``, ``coast_min_hit_rate``) are shown but never applied, and the best train
   trial keeps the current coasting: the simulated detections here and real pixels disagree on how long to coast,
   and real pixels decide it (``benchmarks/coasting_check.py``, docs/coasting.md).
4. Writes every table, interval and decision to ``docs/defaults.md`` (nothing there is typed by hand).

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

from akkf_plugin.config import AKKFConfig  # noqa: E402
from akkf_plugin.eval.compare import paired_bootstrap  # noqa: E402
from akkf_plugin.eval.evaluate import TrackerSetting, evaluate  # noqa: E402
from akkf_plugin.eval.scenes import generate_scenes  # noqa: E402
from akkf_plugin.eval.tune import SEARCH_SPACE, tune  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PROFILES = ("easy", "hard", "dense")
# decided on real pixels by coasting_check.py, not on these simulated scenes
COASTING = ("coast_frames", "coast_min_hit_rate")


def scenes(root: Path, data: Path, split: str, n: int, frames: int, seed: int, n_dense: int) -> Path:
    """Every profile's scenes of one split under ``root/split`` (dense: ``n_dense`` at the profile's length)."""
    out = root / split
    for profile in PROFILES:
        dense = profile == "dense"
        generate_scenes(out, data / split, profile, n_scenes=n_dense if dense else n, seed=seed,
                        n_frames=None if dense else frames)
    return out


def val_scenes(root: Path, data: Path, n: int, frames: int, seed: int, n_dense: int) -> dict[str, Path]:
    """Each profile's val scenes in its own folder ``root/val-<profile>`` (dense: ``n_dense`` at its length)."""
    out = {}
    for profile in PROFILES:
        dense = profile == "dense"
        out[profile] = root / f"val-{profile}"
        generate_scenes(out[profile], data / "val", profile, n_scenes=n_dense if dense else n, seed=seed,
                        n_frames=None if dense else frames)
    return out


def candidates(current: dict, train_best: dict | None, name: str, stock: bool) -> list[tuple[str, dict]]:
    """``(label, full config)`` of the current configuration, then the candidates that change one choice."""
    rows = [(name, dict(current))]
    if train_best is not None:
        rows.append(("best train trial", {**current, **{k: v for k, v in train_best.items() if k not in COASTING}}))
    for comp in ("aamd", "pavb", "dmne"):
        rows.append((f"{comp} {'off' if current[comp] else 'on'}", {**current, comp: not current[comp]}))
    other = "always" if current["aamd_mode"] == "unobserved" else "unobserved"
    rows.append((f"aamd_mode {other}", {**current, "aamd_mode": other}))
    for tau in (current["coast_frames"] - 1, current["coast_frames"] + 1):
        if tau >= 0:
            rows.append((f"coast_frames {tau}", {**current, "coast_frames": tau}))
    if (current["match_metric"], current["iou_buffer"], current["iou_buffer_lost"]) != ("iou", 0.0, 0.0):
        rows.append(("plain IoU association", {**current, "match_metric": "iou", "iou_buffer": 0.0,
                                               "iou_buffer_lost": 0.0}))
    if current["match_metric"] != "maha":
        rows.append(("maha gate (gate_thresh 50)", {**current, "match_metric": "maha", "gate_thresh": 50.0}))
    cascade = not current["lost_cascade"]
    rows.append((f"lost_cascade {cascade}", {**current, "lost_cascade": cascade}))
    for noise in (0.05, 0.1, 0.2, 0.4):  # the measurement noise of the box size (0.05: BoT-SORT's)
        if current["size_noise"] != noise:
            rows.append((f"size_noise {noise}", {**current, "size_noise": noise}))
    for reach in (1.0, 2.0):
        if current["lost_buffer_reach"] != reach:
            rows.append((f"lost_buffer_reach {reach}", {**current, "lost_buffer_reach": reach}))
    rows += gated_coasting(current)
    rows = [(label, cfg) for label, cfg in rows if label == name or cfg != current]
    return rows


def gated_coasting(current: dict) -> list[tuple[str, dict]]:
    """Candidates of coasting gated by the track's hit rate (issue 10): ``coast_min_hit_rate`` 0, 0.4, 0.5, 0.6;
    from ungated coasting with two more coasted frames."""
    rows, gated = [], current["coast_min_hit_rate"] > 0
    for rate in (0.0, 0.4, 0.5, 0.6):
        if current["coast_min_hit_rate"] != rate:
            tau = current["coast_frames"] + (2 if rate > 0 and not gated else 0)
            label = f"coast_min_hit_rate {rate}" + ("" if tau == current["coast_frames"] else f", coast_frames {tau}")
            rows.append((label, {**current, "coast_min_hit_rate": rate, "coast_frames": tau}))
    return rows


def settings_of(rows: list[tuple[str, dict]], stock: bool) -> list[TrackerSetting]:
    """Tracker settings: every row as ``akkf.yaml`` with its full config, plus the references when ``stock``."""
    out = [TrackerSetting.of("akkf.yaml", label=label, **cfg) for label, cfg in rows]
    if stock:
        out += [TrackerSetting.of(n, label=n) for n in ("akkf_paper.yaml", "botsort_tfps_coast.yaml", "botsort.yaml",
                                                         "bytetrack.yaml")]
    return out


def decide(rows: list[tuple[str, dict]], results: dict) -> tuple[dict | None, dict, list[str]]:
    """The candidate with the largest gain whose interval excludes 0 (None if none), the intervals, a note each."""
    name = rows[0][0]
    base = [results[p][name] for p in PROFILES]
    best_gain, best_cfg, diffs, notes = 0.0, None, {}, []
    for label, cfg in rows[1:]:
        d = paired_bootstrap([results[p][label] for p in PROFILES], base, seed=0)
        diffs[label] = d
        if any(key in label for key in COASTING):
            verdict = "shown only: coasting is decided on real pixels (coasting_check.py)"
        elif d.low > 0:
            verdict = "gain established"
            if d.diff > best_gain:
                best_gain, best_cfg = d.diff, cfg
        elif d.high < 0:
            verdict = "loss established: the current choice earns its place"
        else:
            verdict = "no established difference (interval contains 0): the current value stays"
        notes.append(f"- `{label}`: ΔHOTA {d} ({verdict})")
    return best_cfg, diffs, notes


def table(results: dict, name: str, keys=("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW")) -> str:
    """Markdown table, metrics in percent, with each row's HOTA difference to ``name`` and its 95 % interval."""
    lines = ["| tracker | " + " | ".join(keys) + f" | ΔHOTA vs {name} [95% CI] |",
             "|---|" + "---:|" * len(keys) + "---|"]
    for label, r in results.items():
        vals = [f"{r[k]:.0f}" if k == "IDSW" else f"{100 * r[k]:.2f}" for k in keys]
        diff = "-" if label == name else str(paired_bootstrap(r, results[name], seed=0))
        lines.append(f"| {label} | " + " | ".join(vals) + f" | {diff} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO / ".." / "shared" / "data" / "antiuav410")
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train-scenes", type=int, default=6, help="per profile (easy, hard)")
    ap.add_argument("--val-scenes", type=int, default=8, help="per profile (easy, hard)")
    ap.add_argument("--dense-train-scenes", type=int, default=3)
    ap.add_argument("--dense-val-scenes", type=int, default=6)
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=4, help="val rounds at most")
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "defaults.md")
    args = ap.parse_args()
    t0 = time.time()
    shipped = {k: getattr(AKKFConfig(), k) for k in SEARCH_SPACE} | {k: getattr(AKKFConfig(), k)
                                                                    for k in ("aamd", "pavb", "dmne")}
    with tempfile.TemporaryDirectory() as tmp:
        train = scenes(Path(tmp), args.data, "train", args.train_scenes, args.frames, args.seed,
                       args.dense_train_scenes)
        trials = tune(train, "akkf_paper.yaml", args.trials, args.seed, args.workers, progress=False).rows
        train_best = trials[0]["overrides"]
        base = next(r for r in trials if r["trial"] == 0)
        val = val_scenes(Path(tmp), args.data, args.val_scenes, args.frames, args.seed + 1, args.dense_val_scenes)
        current, rounds = dict(shipped), []
        for r in range(1, args.rounds + 1):
            name = "shipped" if r == 1 else f"round {r}"
            rows = candidates(current, train_best if r == 1 else None, name, stock=r == 1)
            results = {p: evaluate(val[p], settings_of(rows, stock=r == 1), workers=args.workers,
                                   progress=False) for p in PROFILES}
            change, _, notes = decide(rows, results)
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
        f"Train: {args.train_scenes} easy + {args.train_scenes} hard Anti-UAV410 train scenes x {args.frames} frames "
        f"+ {args.dense_train_scenes} dense x 300 frames; "
        f"Optuna TPE search of {args.trials} trials (trial 0 = `akkf_paper.yaml`) over {', '.join(SEARCH_SPACE)}.",
        "",
        f"- trial 0 (paper pipeline): train HOTA {100 * base['HOTA']:.2f}",
        f"- best trial {trials[0]['trial']}: train HOTA {100 * trials[0]['HOTA']:.2f}"
        + (f", {trials[0]['vs_baseline']['text']} against trial 0" if "vs_baseline" in trials[0] else "")
        + ", overrides:",
        "",
        "```yaml",
        *[f"{k}: {v}" for k, v in train_best.items()],
        "```",
        "",
        "Top 5 trials (train HOTA): " + ", ".join(f"#{r['trial']} {100 * r['HOTA']:.2f}" for r in trials[:5]),
        "",
        "Decision rule: on val, a candidate replaces the current configuration only if its HOTA difference (mean of "
        "the three profiles) has a paired bootstrap 95 % interval over the val scenes that excludes 0 (2000 resamples "
        "within each profile, seed 0); ~0 marks an interval containing 0. Otherwise the shipped value stays: a "
        "default changes only on evidence.",
    ]
    for name, config, results, notes, change in rounds:
        lines += ["", f"## Val, {name}: {args.val_scenes} scenes x {args.frames} frames per profile (dense: "
                  f"{args.dense_val_scenes} x 300), seed {args.seed + 1}", ""]
        if name != "shipped":
            lines += ["Configuration: " + ", ".join(f"`{k}: {v}`" for k, v in config.items() if shipped.get(k) != v)
                      + " changed from the shipped one.", ""]
        for profile in PROFILES:
            lines += [f"{profile} profile:", "", table(results[profile], name), ""]
        lines += [f"Candidates against `{name}` (mean of the three profiles, 95 % interval):", "", *notes, "",
                  "Applied: " + (", ".join(f"`{k}: {v}`" for k, v in change.items() if config.get(k) != v)
                                 if change else "nothing (no established gain): final."), ""]
    lines += ["## Final defaults", "", "In `akkf_plugin/config.py` (and by `tools/write_configs.py` in `akkf.yaml`):",
              "", "```yaml", *[f"{k}: {v}" for k, v in current.items()], "```"]
    if current != shipped:
        lines += ["", "These differ from the shipped defaults: update `akkf_plugin/config.py` and run "
                  "`python tools/write_configs.py`."]
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
