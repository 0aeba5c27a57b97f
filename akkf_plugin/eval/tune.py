"""Seeded random search of the AKKF filter, association and coasting parameters, maximizing combined HOTA.

Trial 0 is the base config unchanged (the package defaults); trials 1..n-1 draw every parameter independently from
:data:`SEARCH_SPACE` with ``numpy.random.default_rng(seed)``, so the same seed gives the same trials and, as the
evaluation is deterministic, the same ranking. Run it on **train** scenes; report on val scenes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .evaluate import TrackerSetting, evaluate

__all__ = ("SEARCH_SPACE", "draw_trials", "tune")

# name: (kind, low, high) or ("choice", options). "log" draws log-uniformly, "uniform" uniformly, "int" an integer
# in [low, high], "choice" one of the options. The association keys are the tiny-target options (README).
SEARCH_SPACE: dict[str, tuple] = {
    "alpha": ("log", 0.005, 0.3),
    "beta": ("log", 10.0, 1000.0),
    "gamma": ("uniform", 0.0, 1.5),
    "kappa": ("uniform", 0.0, 8.0),
    "eps": ("uniform", 0.5, 3.0),
    "coast_frames": ("int", 0, 5),
    "aamd_mode": ("choice", ("always", "unobserved")),
    "match_metric": ("choice", ("iou", "centre")),
    "iou_buffer": ("uniform", 0.0, 0.6),
    "iou_buffer_lost": ("uniform", 0.0, 1.2),
    "gate_thresh": ("uniform", 0.5, 3.0),
}


def draw_trials(n_trials: int, seed: int) -> list[dict[str, Any]]:
    """``n_trials`` override dicts: an empty one (the base config) followed by ``n_trials - 1`` random draws."""
    rng = np.random.default_rng(seed)
    trials: list[dict[str, Any]] = [{}]
    for _ in range(n_trials - 1):
        t: dict[str, Any] = {}
        for name, (kind, *bounds) in SEARCH_SPACE.items():
            if kind == "choice":
                t[name] = str(bounds[0][int(rng.integers(len(bounds[0])))])
                continue
            lo, hi = bounds
            if kind == "log":
                t[name] = float(round(np.exp(rng.uniform(np.log(lo), np.log(hi))), 4))
            elif kind == "int":
                t[name] = int(rng.integers(int(lo), int(hi) + 1))
            else:
                t[name] = float(round(rng.uniform(lo, hi), 4))
        trials.append(t)
    return trials


def tune(data_dir: str | Path, base: str = "akkf.yaml", n_trials: int = 30, seed: int = 0, workers: int = 2,
         progress: bool = True, baseline: str | None = None, n_boot: int = 2000,
         boot_seed: int = 0) -> list[dict[str, Any]]:
    """Evaluate every trial on ``data_dir``.

    Args:
        baseline: A tracker config name run on the same data as the reference of the comparison; None: trial 0.
        n_boot: Resamples of the paired bootstrap of each trial's HOTA difference to the baseline; 0: none.
        boot_seed: Seed of the resampling.

    Returns:
        One dict per trial, best HOTA first: ``{"trial", "overrides", "HOTA", "HOTA0", "MOTA", "IDF1"}``, plus
        ``"vs_baseline"`` (:meth:`~akkf_plugin.eval.compare.Difference.as_dict` with the baseline's name, absent for
        the baseline itself) when ``n_boot > 0``.
    """
    from .compare import paired_bootstrap

    trials = draw_trials(n_trials, seed)
    settings = [TrackerSetting.of(base, label=f"trial{i:03d}", **t) for i, t in enumerate(trials)]
    if baseline is not None:
        settings.append(TrackerSetting.of(baseline, label=f"baseline:{baseline}"))
    results = evaluate(data_dir, settings, workers=workers, progress=progress)
    ref_label = "trial000" if baseline is None else f"baseline:{baseline}"
    rows = []
    for i, t in enumerate(trials):
        label = f"trial{i:03d}"
        row = {"trial": i, "overrides": t, **{k: results[label][k] for k in ("HOTA", "HOTA0", "MOTA", "IDF1")}}
        if n_boot > 0 and label != ref_label:
            diff = paired_bootstrap(results[label], results[ref_label], n_boot, boot_seed)
            row["vs_baseline"] = {"baseline": baseline or "trial 0", **diff.as_dict(), "text": str(diff)}
        rows.append(row)
    return sorted(rows, key=lambda r: (-r["HOTA"], r["trial"]))
