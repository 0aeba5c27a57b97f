"""``akkf tune`` on Optuna and the job backends: seeded, resumable, prunable; Ray equals serial; missing extras."""

from __future__ import annotations

import csv
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("YOLO_OFFLINE", "1")
optuna = pytest.importorskip("optuna", reason="the tune extra: pip install 'akkf-plugin[tune]'")

from akkf_plugin.eval import tune as tune_mod  # noqa: E402
from akkf_plugin.eval.backends import MissingExtraError, make_backend, require  # noqa: E402
from akkf_plugin.eval.evaluate import TrackerSetting, evaluate  # noqa: E402
from akkf_plugin.eval.tune import SEARCH_KEYS, TuneInterrupted, search_space, tune  # noqa: E402

OPTUNA_VERSION = tuple(int(v) for v in optuna.__version__.split(".")[:2])
needs_gp = pytest.mark.skipif(OPTUNA_VERSION < tune_mod.GP_OPTUNA,
                              reason=f"the gp sampler needs optuna>=4.4; installed {optuna.__version__}")


def params_of(result):
    return [r["params"] for r in sorted(result.rows, key=lambda r: r["trial"])]


def test_search_space_comes_from_the_boxmot_yaml():
    import yaml

    from akkf_plugin.packaged import CONFIG_DIR

    spec = yaml.safe_load((Path(CONFIG_DIR) / "boxmot" / "akkf.yaml").read_text())
    flat = {**spec, **spec["aamd"]["activates"], **spec["pavb"]["activates"], **spec["dmne"]["activates"]}
    space = search_space()
    assert tuple(space) == SEARCH_KEYS
    for key, entry in space.items():
        src = flat[key]
        if entry[0] == "choice":
            assert list(entry[1]) == src["options"], key
        else:
            assert entry == (src["type"], *map(float, src["range"])), key


def test_search_range_outside_the_allowed_values_is_an_error(tmp_path, monkeypatch):
    import akkf_plugin.packaged as configs
    from akkf_plugin.packaged import CONFIG_DIR

    (tmp_path / "boxmot").mkdir()
    text = (Path(CONFIG_DIR) / "boxmot" / "akkf.yaml").read_text().replace("range: [0.005, 0.3]", "range: [0.0, 2.0]")
    (tmp_path / "boxmot" / "akkf.yaml").write_text(text)
    monkeypatch.setattr(configs, "CONFIG_DIR", tmp_path)
    with pytest.raises(ValueError, match="range of 'alpha'"):
        search_space()


def test_trial_zero_is_the_base_and_trials_are_seeded(tiny_scenes):
    a = tune(tiny_scenes, "akkf.yaml", 4, seed=5, workers=1, progress=False, n_boot=0)
    b = tune(tiny_scenes, "akkf.yaml", 4, seed=5, workers=1, progress=False, n_boot=0)
    c = tune(tiny_scenes, "akkf.yaml", 4, seed=6, workers=1, progress=False, n_boot=0)
    assert params_of(a) == params_of(b) and params_of(a)[1:] != params_of(c)[1:]
    assert [r["HOTA"] for r in a.rows] == [r["HOTA"] for r in b.rows]
    from akkf_plugin.config import AKKFConfig

    shipped = AKKFConfig()
    assert params_of(a)[0] == {k: getattr(shipped, k) for k in SEARCH_KEYS}  # trial 0: the base unchanged
    space = search_space()
    for p in params_of(a)[1:]:
        for key, (kind, *bounds) in space.items():
            if kind == "choice":
                assert p[key] in bounds[0]
            else:
                assert bounds[0] <= p[key] <= bounds[1], (key, p[key])


def interrupt_at(monkeypatch, call: int) -> None:
    """Make the ``call``-th objective call of the next studies raise KeyboardInterrupt (Ctrl-C)."""
    calls = {"n": 0}
    real_call = tune_mod._Objective.__call__

    def interrupted(self, trial, params):
        calls["n"] += 1
        if calls["n"] == call:
            raise KeyboardInterrupt
        return real_call(self, trial, params)

    monkeypatch.setattr(tune_mod._Objective, "__call__", interrupted)


def test_tune_gives_the_caller_its_optuna_verbosity_back(tiny_scenes):
    previous = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.DEBUG)
    try:
        tune(tiny_scenes, "akkf.yaml", 1, seed=0, workers=1, progress=False, n_boot=0)
        assert optuna.logging.get_verbosity() == optuna.logging.DEBUG
    finally:
        optuna.logging.set_verbosity(previous)


def test_interrupted_study_resumes_to_the_same_trials(tiny_scenes, tmp_path, monkeypatch):
    uninterrupted = tune(tiny_scenes, "akkf.yaml", 5, seed=2, workers=1, progress=False, n_boot=0)
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    with monkeypatch.context() as m:
        interrupt_at(m, 3)
        with pytest.raises(TuneInterrupted) as stopped:
            tune(tiny_scenes, "akkf.yaml", 5, seed=2, workers=1, progress=False, n_boot=0, storage=storage,
                 study_name="s")
    assert len(stopped.value.result.rows) == 2  # what finished before Ctrl-C is kept
    resumed = tune(tiny_scenes, "akkf.yaml", 5, seed=2, workers=1, progress=False, n_boot=0, storage=storage,
                   study_name="s")
    assert len(resumed.rows) == 5
    assert params_of(resumed) == params_of(uninterrupted)
    assert sorted(r["HOTA"] for r in resumed.rows) == sorted(r["HOTA"] for r in uninterrupted.rows)
    states = [t.state.name for t in resumed.study.trials]
    assert states.count("FAIL") == 1 and states.count("COMPLETE") == 5  # the interrupted trial is marked failed


def test_tpe_sampler_starts_as_random_search_then_models(tiny_scenes):
    tpe = tune(tiny_scenes, "akkf.yaml", 10, seed=3, workers=1, progress=False, n_boot=0)
    rnd = tune(tiny_scenes, "akkf.yaml", 10, seed=3, workers=1, progress=False, n_boot=0, sampler="random")
    sampler = tpe.study.sampler
    assert type(sampler).__name__ == "TPESampler" and sampler._multivariate and sampler._n_ei_candidates == 128
    # its 8 startup trials (trial 0 the base) are random search's; from the 9th on the Parzen estimators propose
    assert params_of(tpe)[:8] == params_of(rnd)[:8]
    assert all(a != b for a, b in zip(params_of(tpe)[8:], params_of(rnd)[8:], strict=True))


@needs_gp
def test_gp_sampler_starts_as_random_search_then_models_and_resumes(tiny_scenes, tmp_path, monkeypatch):
    gp = tune(tiny_scenes, "akkf.yaml", 10, seed=3, workers=1, progress=False, n_boot=0, sampler="gp")
    rnd = tune(tiny_scenes, "akkf.yaml", 10, seed=3, workers=1, progress=False, n_boot=0, sampler="random")
    assert type(gp.study.sampler).__name__ == "GPSampler"
    assert gp.study.sampler._deterministic  # HOTA alone is deterministic: no noise term
    # its 8 startup trials (trial 0 the base) are random search's; from the 9th on the Gaussian process proposes
    assert params_of(gp)[:8] == params_of(rnd)[:8]
    assert all(a != b for a, b in zip(params_of(gp)[8:], params_of(rnd)[8:], strict=True))
    storage = f"sqlite:///{tmp_path / 'gp.db'}"
    with monkeypatch.context() as m:
        interrupt_at(m, 10)  # Ctrl-C in trial 9: trials 0-8 (one of them modelled) are kept
        with pytest.raises(TuneInterrupted):
            tune(tiny_scenes, "akkf.yaml", 10, seed=3, workers=1, progress=False, n_boot=0, sampler="gp",
                 storage=storage, study_name="gp")
    resumed = tune(tiny_scenes, "akkf.yaml", 10, seed=3, workers=1, progress=False, n_boot=0, sampler="gp",
                   storage=storage, study_name="gp")
    assert params_of(resumed) == params_of(gp)


@needs_gp
def test_gp_sampler_searches_two_objectives(tiny_scenes):
    result = tune(tiny_scenes, "akkf.yaml", 9, seed=1, workers=1, progress=False, n_boot=0, sampler="gp",
                  objectives=("HOTA", "fps"))
    assert len(result.rows) == 9 and result.pareto
    assert not result.study.sampler._deterministic  # fps is measured, so it is noisy
    assert max(result.rows, key=lambda r: r["HOTA"])["trial"] in result.pareto


def test_pruned_trial_reports_its_partial_hota(tiny_scenes):
    class Trial:
        number, reports = 7, []

        def report(self, value, step):
            self.reports.append((step, value))

        def should_prune(self):
            return True

    with make_backend("serial") as backend:
        objective = tune_mod._Objective("akkf.yaml", sorted(p for p in tiny_scenes.iterdir()), backend, prune=True)
        out = objective(Trial(), {})
    first = sorted(p.name for p in tiny_scenes.iterdir())[0]
    alone = evaluate(tiny_scenes, [TrackerSetting.of("akkf.yaml")], workers=1, progress=False)["akkf.yaml"]
    assert out["pruned"] and Trial.reports == [(1, pytest.approx(alone["per_sequence"][first]["HOTA"]))]


def test_pruning_run_ends_with_complete_or_pruned_trials(tiny_scenes):
    result = tune(tiny_scenes, "akkf.yaml", 8, seed=0, workers=1, progress=False, n_boot=0, prune=True)
    assert len(result.rows) == 8
    complete = [t for t in result.study.trials if t.state.name == "COMPLETE"]
    assert complete and all(t.intermediate_values == {1: t.intermediate_values[1]} for t in complete)


def test_multi_objective_reports_a_pareto_front(tiny_scenes):
    result = tune(tiny_scenes, "akkf.yaml", 4, seed=1, workers=1, progress=False, n_boot=0,
                  objectives=("HOTA", "fps"))
    assert result.pareto and set(result.pareto) <= {r["trial"] for r in result.rows}
    best_hota = max(result.rows, key=lambda r: r["HOTA"])
    assert best_hota["trial"] in result.pareto  # the best HOTA is never dominated
    with pytest.raises(ValueError, match="single objective"):
        tune(tiny_scenes, "akkf.yaml", 2, objectives=("HOTA", "fps"), prune=True, progress=False)


def test_tune_command_writes_a_valid_best_yaml_csv_and_plots(tiny_scenes, tmp_path, capsys):
    from akkf_plugin.cli import main
    from akkf_plugin.config import AKKFConfig
    from akkf_plugin.runner import build_tracker, load_tracker_config

    out = tmp_path / "t"
    assert main(["tune", str(tiny_scenes), "--trials", "4", "--workers", "1", "--no-progress", "--bootstrap", "100",
                 "--out", str(out)]) == 0
    saved = json.loads((out / "tune.json").read_text())
    best = saved["trials"][0]
    cfg = dict(load_tracker_config(out / "best.yaml"))
    AKKFConfig.from_mapping(cfg)  # every key valid
    assert {k: cfg[k] for k in SEARCH_KEYS} == best["params"]
    assert type(build_tracker(out / "best.yaml", gmc_method="none")).__name__ == "AKKF"
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert [int(r["number"]) for r in rows] == [0, 1, 2, 3] and {r["state"] for r in rows} == {"COMPLETE"}
    assert float(rows[0]["HOTA"]) == pytest.approx(next(t for t in saved["trials"] if t["trial"] == 0)["HOTA"])
    for png in ("history.png", "importance.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def test_add_keys_searches_the_detection_thresholds_too(tiny_scenes, tmp_path, capsys):
    from akkf_plugin.cli import main
    from akkf_plugin.runner import load_tracker_config

    out = tmp_path / "t"
    assert main(["tune", str(tiny_scenes), "--trials", "3", "--workers", "1", "--no-progress", "--bootstrap", "0",
                 "--add-keys", "track_high_thresh", "new_track_thresh", "--out", str(out)]) == 0
    trials = json.loads((out / "tune.json").read_text())["trials"]
    ranges = search_space(("track_high_thresh", "new_track_thresh"))
    assert ranges == {"track_high_thresh": ("uniform", 0.2, 0.7), "new_track_thresh": ("uniform", 0.1, 0.8)}
    for t in trials:
        assert set(t["params"]) == {*SEARCH_KEYS, "track_high_thresh", "new_track_thresh"}
        if t["trial"] == 0:
            assert (t["params"]["track_high_thresh"], t["params"]["new_track_thresh"]) == (0.25, 0.25)
        else:
            assert 0.2 <= t["params"]["track_high_thresh"] <= 0.7 and 0.1 <= t["params"]["new_track_thresh"] <= 0.8
    best = next(t for t in trials if not t["pruned"])
    cfg = dict(load_tracker_config(out / "best.yaml"))
    assert cfg["track_high_thresh"] == best["params"]["track_high_thresh"]
    assert "track_high_thresh" in capsys.readouterr().out.splitlines()[0]  # a column of the printed table


def test_keys_replace_the_searched_keys(tiny_scenes):
    result = tune(tiny_scenes, "akkf.yaml", 2, workers=1, progress=False, n_boot=0, keys=("alpha", "match_thresh"))
    assert all(set(r["params"]) == {"alpha", "match_thresh"} for r in result.rows)


@pytest.mark.parametrize(("installed", "ok"), [("3.5.0", False), ("4.3.9", False), ("4.4.0", True), ("5.1.0", True)])
def test_gp_sampler_needs_a_recent_optuna_and_says_so(monkeypatch, installed, ok):
    """boxmot[evolve] 25 pins optuna 3.5.0: tpe and random run there, gp names the version it needs."""
    monkeypatch.setattr(optuna, "__version__", installed)
    assert type(tune_mod._sampler("tpe", 0, 0, 1)).__name__ == "TPESampler"
    if ok and hasattr(optuna.samplers, "GPSampler"):
        assert type(tune_mod._sampler("gp", 0, 0, 1)).__name__ == "GPSampler"
    elif not ok:
        with pytest.raises(ValueError, match=rf"'gp' needs optuna>=4\.4 \(installed: {installed}"):
            tune_mod._sampler("gp", 0, 0, 1)


@pytest.mark.parametrize("key", ["asso_func_typo", "use_cmc", "tracker_type"])
def test_a_key_without_a_search_range_is_named(tiny_scenes, key, capsys):
    from akkf_plugin.cli import main

    with pytest.raises(ValueError, match=f"no search range for '{key}'"):
        search_space((key,))
    assert main(["tune", str(tiny_scenes), "--trials", "2", "--workers", "1", "--no-progress",
                 "--add-keys", key]) != 0
    assert f"'{key}'" in capsys.readouterr().err


@pytest.mark.parametrize(("module", "extra", "call"), [
    ("optuna", "tune", lambda d: tune(d, "akkf.yaml", 2, progress=False)),
    ("ray", "ray", lambda d: make_backend("ray", 2)),
])
def test_missing_extra_names_it(tiny_scenes, monkeypatch, module, extra, call):
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    with pytest.raises(MissingExtraError, match=rf'pip install "akkf-plugin\[{extra}\]"'):
        call(tiny_scenes)


def test_missing_ray_is_a_one_line_cli_error(tiny_scenes, tmp_path, monkeypatch, capsys):
    from akkf_plugin.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)
    assert main(["eval", str(tiny_scenes), "--backend", "ray", "--out", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'akkf-plugin[ray]' in err[0] and err[0].startswith("akkf eval: error:")


def test_require_returns_the_module():
    assert require("json", "x", "y") is json


@pytest.mark.slow
def test_ray_backend_equals_serial(tiny_scenes):
    pytest.importorskip("ray", reason="the ray extra: pip install 'akkf-plugin[ray]'")
    settings = [TrackerSetting.of("akkf.yaml"), TrackerSetting.of("bytetrack.yaml")]
    serial = evaluate(tiny_scenes, settings, workers=1, progress=False)
    with make_backend("ray", 2) as backend:
        assert backend.name == "ray"
        remote = evaluate(tiny_scenes, settings, progress=False, backend=backend)
        # the backend is reusable: a second call on the same Ray gives the same again
        again = evaluate(tiny_scenes, settings[:1], progress=False, backend=backend)
    for label in serial:
        for key in ("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN", "per_sequence"):
            assert remote[label][key] == serial[label][key], (label, key)
        for seq, tracks in serial[label]["tracks"].items():
            np.testing.assert_array_equal(remote[label]["tracks"][seq], tracks)
    assert again["akkf.yaml"]["HOTA"] == serial["akkf.yaml"]["HOTA"]
