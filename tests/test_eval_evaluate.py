"""The evaluation runner and the eval / scenes / ablate / tune subcommands, on tiny generated scenes."""

from __future__ import annotations

import argparse
import csv
import json
import os
import re

import numpy as np
import pytest
from conftest import make_split

os.environ.setdefault("YOLO_OFFLINE", "1")
pytest.importorskip("trackeval")

from akkf_plugin.commands import ablate, scenes, tune  # noqa: E402
from akkf_plugin.commands import eval as eval_cmd  # noqa: E402
from akkf_plugin.eval.evaluate import TrackerSetting, evaluate, load_sequence, run_sequence  # noqa: E402


@pytest.fixture
def data_dir(tiny_scenes):
    return tiny_scenes


def parser():
    p = argparse.ArgumentParser(prog="akkf")
    sub = p.add_subparsers(dest="command", required=True)
    for mod in (eval_cmd, scenes, ablate, tune):
        mod.add_parser(sub)
    return p


def test_load_sequence_converts_to_xyxy(data_dir):
    seq = load_sequence(data_dir / "train-easy-000")
    raw = np.loadtxt(data_dir / "train-easy-000" / "det" / "det.txt", delimiter=",")
    assert len(seq.frames) == 40 and sum(len(f) for f in seq.frames) == len(raw)
    first = raw[raw[:, 0] == 1]
    assert np.allclose(seq.frames[0][:, :4], np.column_stack([first[:, 2:4], first[:, 2:4] + first[:, 4:6]]))
    assert np.allclose(seq.frames[0][:, 4], first[:, 6]) and (seq.frames[0][:, 5] == 0).all()


def test_perfect_detections_score_near_one(tmp_path, data_dir):
    # det.txt = the ground truth itself, confident: a tracker with TFPS misses only each track's first frame.
    src = data_dir / "train-easy-000"
    seq = tmp_path / "perfect"
    (seq / "det").mkdir(parents=True)
    (seq / "gt").mkdir()
    (seq / "seqinfo.ini").write_text((src / "seqinfo.ini").read_text())
    gt = np.loadtxt(src / "gt" / "gt.txt", delimiter=",")
    (seq / "gt" / "gt.txt").write_text((src / "gt" / "gt.txt").read_text())
    dets = np.column_stack([gt[:, 0], -np.ones(len(gt)), gt[:, 2:6], np.full(len(gt), 0.9), -np.ones((len(gt), 3))])
    np.savetxt(seq / "det" / "det.txt", dets, delimiter=",", fmt="%.3f")
    r = evaluate(tmp_path, [TrackerSetting.of("akkf.yaml")], workers=1, progress=False)["akkf.yaml"]
    assert r["HOTA"] > 0.85 and r["IDSW"] == 0 and r["FP"] == 0
    assert r["fps"] > 0 and r["ms_per_frame"] > 0
    assert r["frames"] == len(load_sequence(seq).frames) > 0  # the sequence's seqLength, for per-frame rates


def test_parallel_equals_serial(data_dir):
    settings = [TrackerSetting.of("akkf.yaml"), TrackerSetting.of("ocsort.yaml"), TrackerSetting.of("bm:bytetrack")]
    serial = evaluate(data_dir, settings, workers=1, progress=False)
    parallel = evaluate(data_dir, settings, workers=2, progress=False)
    assert list(serial) == list(parallel) == ["akkf.yaml", "ocsort.yaml", "bm:bytetrack"]
    for label in serial:
        s, p = serial[label], parallel[label]
        for seq in s["tracks"]:
            assert np.array_equal(s["tracks"][seq], p["tracks"][seq]), (label, seq)
        for k in ("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN", "per_sequence"):
            assert s[k] == p[k], (label, k)
    assert serial["akkf.yaml"]["tracks"]["train-easy-000"].shape[1] == 7
    assert serial["akkf.yaml"]["HOTA"] > 0.3  # the trackers actually track


def test_overrides_reach_the_tracker(data_dir):
    seq = load_sequence(data_dir / "train-easy-001")
    no_tfps = run_sequence(TrackerSetting.of("akkf.yaml", tfps=False, coast_frames=0), seq)["res"]
    tfps = run_sequence(TrackerSetting.of("akkf.yaml", tfps=True, coast_frames=0), seq)["res"]
    assert len(no_tfps) > len(tfps)  # without TFPS, tracks born from one-frame FPs are output too


def test_duplicate_labels_are_an_error(data_dir):
    with pytest.raises(ValueError, match="unique"):
        evaluate(data_dir, [TrackerSetting.of("akkf.yaml"), TrackerSetting.of("akkf.yaml")], progress=False)


def test_eval_command_writes_table_json_csv(data_dir, tmp_path, capsys):
    args = parser().parse_args(["eval", str(data_dir), "--trackers", "akkf.yaml", "bytetrack.yaml",
                                "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"])
    assert args.func is eval_cmd.run
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "| akkf.yaml |" in out and "| bytetrack.yaml |" in out and "HOTA0" in out
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    assert set(data) == {"akkf.yaml", "bytetrack.yaml"} and 0 < data["akkf.yaml"]["HOTA"] <= 1
    rows = list(csv.DictReader((tmp_path / "out" / "results.csv").open()))
    assert {r["sequence"] for r in rows} == {"COMBINED", "train-easy-000", "train-easy-001"}


def test_scenes_command(tmp_path):
    make_split(tmp_path / "au")
    args = parser().parse_args(["scenes", str(tmp_path / "out"), "--split", "train", "--profile", "easy",
                                "--n-scenes", "2", "--frames", "30", "--data", str(tmp_path / "au")])
    assert args.func(args) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["train-easy-000", "train-easy-001"]
    args = parser().parse_args(["scenes", str(tmp_path / "o2"), "--split", "val", "--data", str(tmp_path / "au")])
    from akkf_plugin.commands import CommandError

    with pytest.raises(CommandError, match="not found"):
        args.func(args)


def test_eval_command_compares_with_the_baseline(data_dir, tmp_path, capsys):
    args = parser().parse_args(["eval", str(data_dir), "--trackers", "bytetrack.yaml", "akkf.yaml",
                                "--baseline", "akkf.yaml", "--bootstrap", "300", "--out", str(tmp_path / "out"),
                                "--workers", "1", "--no-progress"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "ΔHOTA vs akkf.yaml [95% CI]" in out
    row = next(line for line in out.splitlines() if line.startswith("| bytetrack.yaml |"))
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    vs = data["bytetrack.yaml"]["vs_baseline"]
    assert vs["baseline"] == "akkf.yaml" and "vs_baseline" not in data["akkf.yaml"]
    assert vs["dHOTA"] == pytest.approx(data["bytetrack.yaml"]["HOTA"] - data["akkf.yaml"]["HOTA"])
    assert vs["dHOTA_low"] <= vs["dHOTA"] <= vs["dHOTA_high"] and vs["n_sequences"] == 2
    assert f"{100 * vs['dHOTA']:+.2f} [{100 * vs['dHOTA_low']:+.2f}, {100 * vs['dHOTA_high']:+.2f}]" in row
    assert ("~0" in row) == (not vs["significant"])
    combined = [r for r in csv.DictReader((tmp_path / "out" / "results.csv").open()) if r["sequence"] == "COMBINED"]
    assert {r["tracker"]: r["dHOTA"] != "" for r in combined} == {"bytetrack.yaml": True, "akkf.yaml": False}


def test_eval_command_rejects_an_unknown_baseline(data_dir, tmp_path):
    from akkf_plugin.commands import CommandError

    args = parser().parse_args(["eval", str(data_dir), "--trackers", "akkf.yaml", "--baseline", "sort.yaml",
                                "--out", str(tmp_path), "--no-progress"])
    with pytest.raises(CommandError, match="--baseline 'sort.yaml' is not one of --trackers: akkf.yaml"):
        args.func(args)


def test_ablate_end_to_end_writes_every_group(data_dir, tmp_path, capsys):
    from akkf_plugin.eval.ablation import ablation_settings

    out_dir = tmp_path / "ablate"
    args = parser().parse_args(["ablate", str(data_dir), "--compare", "akkf.yaml", "botsort.yaml", "--bootstrap",
                                "200", "--workers", "1", "--no-progress", "--out", str(out_dir)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    groups = ablation_settings(("akkf.yaml", "botsort.yaml"))
    for group, settings in groups.items():
        assert f"## {group}" in out
        data = json.loads((out_dir / f"ablate_{group}.json").read_text())
        assert list(data) == [s.label for s in settings]  # every row, in order
        first = settings[0].label
        assert "vs_baseline" not in data[first]
        assert all(data[s.label]["vs_baseline"]["baseline"] == first for s in settings[1:])
        assert all(0 <= data[s.label]["HOTA"] <= 1 for s in settings)
        rows = list(csv.DictReader((out_dir / f"ablate_{group}.csv").open()))
        assert len(rows) == 3 * len(settings)  # COMBINED + 2 sequences per row
    comps = json.loads((out_dir / "ablate_components.json").read_text())
    # the same setting reached through two groups is run once and reported identically
    tfps = json.loads((out_dir / "ablate_tfps.json").read_text())
    assert comps["AKKF[AAMD+PAVB] tau=0"]["overrides"] == {"aamd": True, "pavb": True, "dmne": False,
                                                          "coast_frames": 0}
    assert tfps["AKKF tfps=True"]["HOTA"] == json.loads((out_dir / "ablate_comparison.json").read_text())[
        "akkf.yaml"]["HOTA"]
    for png in ("hota_vs_coasting.png", "fps_hota_bubble.png"):
        assert (out_dir / png).read_bytes()[:4] == b"\x89PNG"


def test_tune_end_to_end(data_dir, tmp_path, capsys):
    out_dir = tmp_path / "tune"
    args = parser().parse_args(["tune", str(data_dir), "--trials", "4", "--seed", "3", "--bootstrap", "200",
                                "--workers", "1", "--no-progress", "--out", str(out_dir)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    saved = json.loads((out_dir / "tune.json").read_text())
    rows = saved["trials"]
    assert saved["base"] == "akkf.yaml" and saved["seed"] == 3
    assert sorted(r["trial"] for r in rows) == [0, 1, 2, 3]
    assert [r["HOTA"] for r in rows] == sorted((r["HOTA"] for r in rows), reverse=True)
    assert all(r["overrides"] == r["params"] for r in rows if r["trial"])
    base = next(r for r in rows if r["trial"] == 0)
    plain = evaluate(data_dir, [TrackerSetting.of("akkf.yaml")], workers=1, progress=False)["akkf.yaml"]
    assert base["HOTA"] == plain["HOTA"] and "vs_baseline" not in base  # trial 0 is the base config, unchanged
    for r in rows:
        if r["trial"]:
            assert r["vs_baseline"]["dHOTA"] == pytest.approx(r["HOTA"] - base["HOTA"])
    best = rows[0]
    assert f"best: trial {best['trial']}" in out and f"HOTA {100 * best['HOTA']:.2f}" in out
    table = [line for line in out.splitlines() if line.startswith("| ")]
    assert len(table) == 5 and table[0].startswith("| trial | alpha |")  # header + 4 trials, best first
    assert [int(line.split("|")[1]) for line in table[1:]] == [r["trial"] for r in rows]


def test_combined_hota_from_counts_equals_trackeval(data_dir):
    from akkf_plugin.eval.metrics import combine_hota

    r = evaluate(data_dir, [TrackerSetting.of("botsort.yaml")], workers=1, progress=False)["botsort.yaml"]
    parts = r["hota_parts"]
    assert combine_hota(sum(parts.values())) == pytest.approx(r["HOTA"], abs=1e-12)
    for seq, p in parts.items():
        assert combine_hota(p) == pytest.approx(r["per_sequence"][seq]["HOTA"], abs=1e-12)
    doubled = 2 * parts["train-easy-000"] + parts["train-easy-001"]  # a resample drawing one sequence twice
    assert combine_hota(doubled) != pytest.approx(r["HOTA"], abs=1e-6)


def test_ablation_groups_match_the_paper():
    from akkf_plugin.eval.ablation import ablation_settings

    groups = ablation_settings()
    combos = [dict(s.overrides) for s in groups["components"] if s.name == "akkf.yaml"]
    assert len(combos) == 8
    assert {(c["aamd"], c["pavb"], c["dmne"]) for c in combos} == {(a, p, d) for a in (0, 1) for p in (0, 1)
                                                                   for d in (0, 1)}
    assert all(c["coast_frames"] == 0 for c in combos)
    taus = {(s.name, dict(s.overrides)["coast_frames"]) for s in groups["coasting"]}
    assert taus == {(n, t) for n in ("botsort_tfps.yaml", "akkf.yaml") for t in range(6)}
    assert {dict(s.overrides)["tfps"] for s in groups["tfps"]} == {True, False}
    labels = [s.label for g in groups.values() for s in g]
    assert len(labels) == len(set(labels))


def test_plots_write_png(tmp_path):
    from akkf_plugin.eval.plots import plot_bubble, plot_coasting

    fake = {f"{f} tau={t}": {"HOTA": 0.5 + 0.01 * t, "fps": 300.0, "state_kib": 10.0 * t}
            for f in ("AKKF", "stock") for t in range(3)}
    import matplotlib
    import matplotlib.pyplot as plt

    before = matplotlib.get_backend()
    matplotlib.use("svg")  # a caller's own backend (a notebook's) and open figures are left as they are
    try:
        figures = plt.get_fignums()
        for path in (plot_coasting(fake, tmp_path / "c.png"), plot_bubble(fake, tmp_path / "b.png")):
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
        assert matplotlib.get_backend() == "svg" and plt.get_fignums() == figures
    finally:
        matplotlib.use(before)


def test_building_a_tracker_leaves_the_environment_alone(monkeypatch):
    """make_tracker once set YOLO_OFFLINE=1 for the whole process (and its children): RF-DETR then refused downloads."""
    from akkf_plugin.detectors.rfdetr import _offline
    from akkf_plugin.eval.trackers import make_tracker

    for name in ("YOLO_OFFLINE", "AKKF_OFFLINE", "HF_HUB_OFFLINE"):
        monkeypatch.delenv(name, raising=False)
    tracker = make_tracker("akkf.yaml", {"gmc_method": "none"})
    assert tracker.update(tracker.prepare(np.zeros((0, 6)))).shape == (0, 8)
    assert not _offline() and "YOLO_OFFLINE" not in os.environ


@pytest.mark.parametrize(("argv", "needle"), [
    (["eval", "--trackers", "akkf.yaml", "akkf.yaml"], "--trackers names akkf.yaml more than once"),
    (["eval", "--trackers", "akkf.yaml", "nope.yaml"], "unknown tracker config 'nope.yaml'"),
    (["eval", "--trackers", "bm:nosuch"], "--trackers bm:nosuch: Unknown tracker type: 'nosuch'"),
    (["ablate", "--compare", "akkf.yaml", "nope.yaml"], "unknown tracker config 'nope.yaml'"),
    (["tune", "--base", "nope.yaml"], "unknown tracker config 'nope.yaml'"),
    (["tune", "--baseline", "nope.yaml"], "unknown tracker config 'nope.yaml'"),
])
def test_tracker_names_are_checked_before_any_job_runs(argv, needle, data_dir, tmp_path, monkeypatch):
    """A typo fails at once, not after the detection pass over labelled videos (sequences_dir runs it)."""
    from akkf_plugin.commands import CommandError, _data

    if "bm:" in needle:
        pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")

    def no_jobs(*args, **kwargs):
        raise AssertionError("the jobs started before the tracker names were checked")

    for module in (_data, eval_cmd, ablate, tune):
        monkeypatch.setattr(module, "sequences_dir", no_jobs, raising=False)
    args = parser().parse_args([argv[0], str(data_dir), *argv[1:], "--out", str(tmp_path), "--no-progress"])
    with pytest.raises(CommandError, match=re.escape(needle)):
        args.func(args)
