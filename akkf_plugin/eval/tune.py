"""``akkf tune`` on Optuna: seeded TPE (or random, or GP) search of the AKKF parameters, persisted, resumable, prunable.

- **Search space**, from one source: the ``range`` / ``options`` of each searched key in the packaged BoxMOT config
  ``trackers_cfg/boxmot/akkf.yaml`` (the space ``boxmot tune`` searches too), checked against the key's allowed range
  in :mod:`akkf_plugin.config` (:func:`search_space`).
- **Trial 0** is the base config unchanged (its values of the searched keys are enqueued), so every study contains
  the starting point and every trial can be compared with it.
- **Seeded and resumable**: the sampler of the k-th finished trial is seeded with ``(seed, k)``, so a study
  interrupted after k trials and resumed (``storage`` + ``study_name``) draws the same trials as an uninterrupted one.
  Ctrl-C marks the running trial failed and keeps every finished one.
- **Objectives**: ``("HOTA",)`` or ``("HOTA", "fps")`` (multi-objective; the Pareto front is reported).
- **Pruning** (single objective): sequences are run in chunks of the backend's workers; after each chunk the combined
  HOTA of the sequences so far is reported and Optuna's median pruner stops trials that are clearly worse.

Evaluation is deterministic (the same trial gives the same HOTA), so the search is reproducible apart from ``fps``.
Run it on **train** scenes; report on val scenes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..console import add_counts
from .backends import Backend, make_backend, require
from .evaluate import TrackerSetting, _job, evaluate, find_sequences, load_sequence

__all__ = ("SEARCH_KEYS", "SEARCH_SPACE", "SAMPLERS", "TuneInterrupted", "TuneResult", "search_space", "tune")

# the searched keys: the AKKF filter, association and coasting (the booleans aamd / pavb / dmne stay as in the base)
SEARCH_KEYS = ("alpha", "beta", "gamma", "kappa", "eps", "size_noise", "coast_frames", "coast_min_hit_rate",
               "aamd_mode", "match_metric", "iou_buffer", "iou_buffer_lost", "gate_thresh", "lost_cascade",
               "lost_buffer_reach")
SAMPLERS = ("tpe", "random", "gp")
GP_OPTUNA = (4, 4)  # GPSampler with two objectives and a deterministic objective; tpe and random run on 3.5+
OBJECTIVES = ("HOTA", "fps")
_KINDS = ("uniform", "loguniform", "randint", "choice")


def _flatten(spec: dict) -> dict[str, dict]:
    """Every key of a BoxMOT tracker YAML, ``activates`` children included."""
    out = {}
    for key, entry in spec.items():
        if isinstance(entry, dict):
            out[key] = entry
            out.update(_flatten(entry.get("activates") or {}))
    return out


def search_space(keys: Sequence[str] = SEARCH_KEYS) -> dict[str, tuple]:
    """``{key: (kind, low, high)}`` or ``{key: ("choice", options)}`` from the packaged BoxMOT ``akkf.yaml``.

    ``randint`` is ``[low, high)`` as in BoxMOT / Ray Tune. Each range must lie inside the key's allowed range in
    :class:`akkf_plugin.config.AKKFConfig` (and each option be an allowed value), else ``ValueError``.
    """
    import yaml

    from ..config import AKKFConfig
    from ..packaged import CONFIG_DIR

    spec = _flatten(yaml.safe_load((Path(CONFIG_DIR) / "boxmot" / "akkf.yaml").read_text()))
    meta = {f.name: f.metadata for f in fields(AKKFConfig)}
    space: dict[str, tuple] = {}
    for key in keys:
        entry = spec.get(key)
        if entry is None or entry.get("type") not in _KINDS or key not in meta:
            raise ValueError(f"boxmot/akkf.yaml has no search range for '{key}' (type one of {_KINDS}) that is also a "
                             "key of the Ultralytics akkf.yaml")
        m = meta[key]
        if entry["type"] == "choice":
            options = tuple(entry["options"])
            if m["choices"] is not None and not set(options) <= set(m["choices"]):
                raise ValueError(f"boxmot/akkf.yaml: options of '{key}' {options} not all allowed: {m['choices']}")
            space[key] = ("choice", options)
            continue
        low, high = (float(v) for v in entry["range"])
        top = high - 1 if entry["type"] == "randint" else high
        if (m["low"] is not None and low < m["low"]) or (m["high"] is not None and top > m["high"]) or low >= high:
            raise ValueError(f"boxmot/akkf.yaml: range of '{key}' [{low}, {high}] is outside the allowed values")
        space[key] = (entry["type"], low, high)
    return space


SEARCH_SPACE = search_space()


def _suggest(trial: Any, space: dict[str, tuple]) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for key, (kind, *bounds) in space.items():
        if kind == "choice":
            params[key] = trial.suggest_categorical(key, list(bounds[0]))
        elif kind == "randint":
            params[key] = trial.suggest_int(key, int(bounds[0]), int(bounds[1]) - 1)
        else:
            params[key] = trial.suggest_float(key, bounds[0], bounds[1], log=kind == "loguniform")
    return params


def _sampler(kind: str, seed: int, index: int, n_objectives: int) -> Any:
    """The sampler of the ``index``-th finished trial: seeded by ``(seed, index)`` so resuming draws the same."""
    optuna = require("optuna", "tune", "akkf tune")
    trial_seed = int(np.random.SeedSequence([seed, index]).generate_state(1)[0])
    if kind == "random":
        return optuna.samplers.RandomSampler(seed=trial_seed)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # multivariate TPE, GP's flag
        if kind == "tpe":
            # 128 candidates for the expected improvement (Optuna: 24): measured to reach random search's 60-trial
            # best within 30 trials on more seeds (docs/tune_samplers.md)
            return optuna.samplers.TPESampler(seed=trial_seed, n_startup_trials=8, multivariate=True,
                                              n_ei_candidates=128)
        if kind == "gp":
            if tuple(int(v) for v in re.findall(r"\d+", optuna.__version__)[:2]) < GP_OPTUNA:
                raise ValueError(f"sampler 'gp' needs optuna>={'.'.join(map(str, GP_OPTUNA))} (installed: "
                                 f"{optuna.__version__}; boxmot[evolve] 25 pins 3.5.0): use 'tpe' or 'random'")
            # HOTA is deterministic (the same trial gives the same value): no noise term then; fps is measured
            return optuna.samplers.GPSampler(seed=trial_seed, n_startup_trials=8,
                                             deterministic_objective=n_objectives == 1)
    raise ValueError(f"unknown sampler {kind!r}; expected one of {SAMPLERS}")


@dataclass
class TuneResult:
    """The outcome of :func:`tune`.

    Attributes:
        rows: One dict per finished trial, best HOTA first: ``trial, overrides, HOTA, HOTA0, MOTA, IDF1, fps`` and,
            when compared, ``vs_baseline``; pruned trials have ``pruned: True`` and their partial HOTA.
        study: The Optuna study (with its storage, if one was given).
        pareto: For two objectives, the trial numbers of the Pareto front (HOTA and fps); else empty.
        interrupted: True when Ctrl-C stopped the search (the rows hold what finished).
    """

    rows: list[dict[str, Any]]
    study: Any
    pareto: list[int] = field(default_factory=list)
    interrupted: bool = False


class TuneInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`tune`; ``.result`` holds the finished trials."""

    def __init__(self, result: TuneResult) -> None:
        super().__init__("tuning interrupted")
        self.result = result


def _base_values(base: str, space: dict[str, tuple]) -> dict[str, Any]:
    """The base config's values of the searched keys (AKKF defaults for keys its type lacks): trial 0."""
    from ..config import AKKFConfig
    from ..runner import load_tracker_config

    cfg, defaults = dict(load_tracker_config(base)), AKKFConfig()
    return {k: cfg.get(k, getattr(defaults, k)) for k in space}


class _Objective:
    """Runs one trial's configuration on every sequence, with pruning on the partial HOTA."""

    def __init__(self, base: str, seq_dirs: list[Path], backend: Backend, prune: bool) -> None:
        from .metrics import score

        self.base, self.seq_dirs, self.backend, self.prune = base, seq_dirs, backend, prune
        self.gt = {p.name: load_sequence(p).gt for p in seq_dirs}
        self.score = score

    def __call__(self, trial: Any, params: dict[str, Any]) -> dict[str, Any]:
        from .metrics import combine_hota

        setting = TrackerSetting.of(self.base, label=f"trial{trial.number}", **params)
        step = self.backend.workers if self.prune else len(self.seq_dirs)
        res, frames, seconds, parts = {}, 0, 0.0, {}
        for start in range(0, len(self.seq_dirs), step):
            chunk = self.seq_dirs[start:start + step]
            outs = self.backend.map(_job, [(setting, str(p)) for p in chunk])
            for p, o in zip(chunk, outs, strict=True):
                res[p.name] = o["res"]
                frames += len(o["update_s"])
                seconds += float(o["update_s"].sum())
                add_counts(o["warnings"])  # counted per-frame warnings, for the running akkf command's summary
            if self.prune and start + step < len(self.seq_dirs):
                partial = self.score({p.name: self.gt[p.name] for p in chunk}, {p.name: res[p.name] for p in chunk})
                parts.update(partial["hota_parts"])
                trial.report(float(combine_hota(sum(parts.values()))), step=len(parts))
                if trial.should_prune():
                    return {"pruned": True, "HOTA": float(combine_hota(sum(parts.values())))}
        metrics = self.score(self.gt, res)
        return {**{k: metrics[k] for k in ("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW")},
                "fps": frames / seconds if seconds > 0 else math.inf,
                "hota_parts": {k: v.tolist() for k, v in metrics["hota_parts"].items()}}


def _check_options(objectives: tuple[str, ...], prune: bool, sampler: str) -> None:
    if not objectives or any(o not in OBJECTIVES for o in objectives) or objectives[0] != "HOTA":
        raise ValueError(f"objectives must be ('HOTA',) or ('HOTA', 'fps'); got {objectives}")
    if prune and len(objectives) > 1:
        raise ValueError("pruning needs a single objective (Optuna cannot prune multi-objective trials)")
    if sampler not in SAMPLERS:
        raise ValueError(f"unknown sampler {sampler!r}; expected one of {SAMPLERS}")


def _tell(study: Any, trial: Any, out: dict[str, Any], objectives: tuple[str, ...]) -> None:
    """Record a finished trial: its metrics as user attributes, then its values (or PRUNED)."""
    from optuna.trial import TrialState

    for k, v in out.items():
        if k != "pruned":
            trial.set_user_attr(k, v)
    if out.get("pruned"):
        study.tell(trial, state=TrialState.PRUNED)
    else:
        study.tell(trial, [out[o] for o in objectives])


def tune(data_dir: str | Path, base: str = "akkf.yaml", n_trials: int = 30, seed: int = 0, workers: int = 2,
         progress: bool = True, baseline: str | None = None, n_boot: int = 2000, boot_seed: int = 0,
         sampler: str = "tpe", storage: str | None = None, study_name: str | None = None,
         objectives: Sequence[str] = ("HOTA",), prune: bool = False, backend: Backend | None = None,
         keys: Sequence[str] = SEARCH_KEYS) -> TuneResult:
    """Search the AKKF parameters for the best combined HOTA on ``data_dir`` (Optuna; see the module docstring).

    Args:
        data_dir: Folder of MOTChallenge sequences with detections (train scenes).
        base: Tracker config the trials override; trial 0 is it unchanged.
        n_trials: Trials in the study in all (finished ones of a resumed study count), trial 0 included.
        seed: Search seed.
        workers: Parallel jobs when no ``backend`` is given (a process pool; 1: serial).
        progress: Show a progress bar over the trials.
        baseline: A tracker config run on the same data as the reference of the comparison; None: trial 0.
        n_boot: Resamples of the paired bootstrap of each trial's HOTA difference to the baseline; 0: none.
        boot_seed: Seed of the resampling.
        sampler: ``"tpe"`` (default), ``"random"`` or ``"gp"`` (Optuna's ``GPSampler``).
        storage: Optuna storage URL (``sqlite:///study.db``) to persist the study; None keeps it in memory.
        study_name: Name of the study in ``storage`` (default ``akkf-tune``); an existing one is resumed.
        objectives: ``("HOTA",)`` or ``("HOTA", "fps")``, all maximized.
        prune: Stop hopeless trials early on their partial HOTA (single objective only).
        backend: Where the jobs run (:func:`akkf_plugin.eval.backends.make_backend`).
        keys: The searched keys (default :data:`SEARCH_KEYS`); any key with a ``range`` or ``options`` in the
            packaged BoxMOT ``akkf.yaml``, e.g. ``track_high_thresh`` and ``new_track_thresh`` (:func:`search_space`).

    Raises:
        ValueError: A key without a search range, or one out of its allowed values.
        TuneInterrupted: On Ctrl-C, carrying the :class:`TuneResult` of the finished trials.
    """
    optuna = require("optuna", "tune", "akkf tune")
    from optuna.trial import TrialState

    objectives = tuple(objectives)
    _check_options(objectives, prune, sampler)
    previous = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # the caller's verbosity comes back afterwards
    try:
        space = SEARCH_SPACE if tuple(keys) == SEARCH_KEYS else search_space(tuple(dict.fromkeys(keys)))
        seq_dirs = find_sequences(data_dir)
        study = optuna.create_study(
            storage=storage, study_name=study_name or "akkf-tune", load_if_exists=True,
            directions=["maximize"] * len(objectives), sampler=_sampler(sampler, seed, 0, len(objectives)),
            pruner=optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=0) if prune else None,
        )
        if len(study.directions) != len(objectives):
            raise ValueError(f"study '{study.study_name}' in {storage} has {len(study.directions)} objective(s), "
                             f"not {len(objectives)}; use another --study-name")
        if not study.trials:
            study.enqueue_trial(_base_values(base, space))
        done_states = (TrialState.COMPLETE, TrialState.PRUNED)
        own = backend is None
        backend = backend or make_backend(None, workers)
        objective = _Objective(base, seq_dirs, backend, prune)
        from tqdm.auto import tqdm

        finished = len(study.get_trials(deepcopy=False, states=done_states))
        bar = tqdm(total=n_trials, initial=min(finished, n_trials), desc="tune", unit="trial", disable=not progress)
        interrupted = False
        try:
            while finished < n_trials:
                study.sampler = _sampler(sampler, seed, finished, len(objectives))
                trial = study.ask()
                try:
                    params = _suggest(trial, space)
                    out = objective(trial, params)
                except BaseException:
                    study.tell(trial, state=TrialState.FAIL)
                    raise
                _tell(study, trial, out, objectives)
                finished += 1
                bar.update()
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
            if own:
                backend.close()
        result = _result(study, base, data_dir, baseline, n_boot, boot_seed, workers, objectives, interrupted)
        if interrupted:
            raise TuneInterrupted(result)
        return result
    finally:
        optuna.logging.set_verbosity(previous)


def _result(study: Any, base: str, data_dir: str | Path, baseline: str | None, n_boot: int, boot_seed: int,
            workers: int, objectives: tuple[str, ...], interrupted: bool) -> TuneResult:
    """Rows of the finished trials, best HOTA first, with the bootstrap comparison against the baseline."""
    from optuna.trial import TrialState

    from .compare import paired_bootstrap

    trials = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))
    first = min((t.number for t in trials), default=None)
    rows = []
    for t in trials:
        a = t.user_attrs
        row = {"trial": t.number, "overrides": {} if t.number == first else dict(t.params),
               "params": dict(t.params), "pruned": t.state == TrialState.PRUNED,
               **{k: a.get(k) for k in ("HOTA", "HOTA0", "MOTA", "IDF1", "fps")}}
        rows.append(row)
    ref = None
    if n_boot > 0 and not interrupted and rows:
        if baseline is not None:
            ref = evaluate(data_dir, [TrackerSetting.of(baseline)], workers=workers, progress=False)[baseline]
        else:
            ref = next((_as_result(t) for t in trials if t.number == first and "hota_parts" in t.user_attrs), None)
    if ref is not None:
        for t, row in zip(trials, rows, strict=True):
            if row["pruned"] or (baseline is None and t.number == first):
                continue
            diff = paired_bootstrap(_as_result(t), ref, n_boot, boot_seed)
            row["vs_baseline"] = {"baseline": baseline or "trial 0", **diff.as_dict(), "text": str(diff)}
    rows.sort(key=lambda r: (r["pruned"], -(r["HOTA"] or 0.0), r["trial"]))
    pareto = [t.number for t in study.best_trials] if len(objectives) > 1 and rows else []
    return TuneResult(rows, study, pareto, interrupted)


def _as_result(trial: Any) -> dict[str, Any]:
    """A trial as an :func:`evaluate`-style result for :func:`~akkf_plugin.eval.compare.paired_bootstrap`."""
    return {"hota_parts": {k: np.asarray(v) for k, v in trial.user_attrs["hota_parts"].items()}}
