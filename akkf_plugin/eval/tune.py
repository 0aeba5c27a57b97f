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
         progress: bool = True) -> list[dict[str, Any]]:
    """Evaluate every trial on ``data_dir``.

    Returns:
        One dict per trial, best HOTA first: ``{"trial", "overrides", "HOTA", "HOTA0", "MOTA", "IDF1"}``.
    """
    trials = draw_trials(n_trials, seed)
    settings = [TrackerSetting.of(base, label=f"trial{i:03d}", **t) for i, t in enumerate(trials)]
    results = evaluate(data_dir, settings, workers=workers, progress=progress)
    rows = [{"trial": i, "overrides": t, **{k: results[f"trial{i:03d}"][k] for k in ("HOTA", "HOTA0", "MOTA", "IDF1")}}
            for i, t in enumerate(trials)]
    return sorted(rows, key=lambda r: (-r["HOTA"], r["trial"]))
