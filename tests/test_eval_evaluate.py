"""The evaluation runner and the eval / scenes / ablate / tune subcommands, on tiny generated scenes."""

from __future__ import annotations

import argparse
import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("YOLO_OFFLINE", "1")
pytest.importorskip("trackeval")

from akkf_plugin.commands import ablate, scenes, tune  # noqa: E402
from akkf_plugin.commands import eval as eval_cmd  # noqa: E402
from akkf_plugin.eval.evaluate import TrackerSetting, evaluate, load_sequence, run_sequence  # noqa: E402
from akkf_plugin.eval.scenes import generate_scenes  # noqa: E402
from akkf_plugin.eval.tune import draw_trials  # noqa: E402


def make_split(root: Path, n: int = 5, length: int = 80) -> Path:
    """A tiny fake Anti-UAV410 split of smooth 30x24 px trajectories."""
    split = root / "train"
    split.mkdir(parents=True)
    t = np.arange(length)
    for i in range(n):
        rows = np.column_stack([200 + 40 * np.sin(t / 20 + i), 200 + 30 * np.cos(t / 25 + i),
                                np.full(length, 30.0), np.full(length, 24.0)])
        np.savetxt(split / f"seq{i}.txt", rows, fmt="%.2f", delimiter=",")
    return split


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("scenes")
    split = make_split(root)
    generate_scenes(root / "data", split, "easy", 2, seed=0, n_frames=40)
    return root / "data"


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


def test_ablate_and_tune_parse():
    a = parser().parse_args(["ablate", "d", "--workers", "1"])
    assert a.func is ablate.run and a.workers == 1
    t = parser().parse_args(["tune", "d", "--trials", "3", "--seed", "4"])
    assert t.func is tune.run and (t.trials, t.seed) == (3, 4)


def test_tune_trials_are_seeded():
    assert draw_trials(5, seed=1) == draw_trials(5, seed=1)
    assert draw_trials(5, seed=1) != draw_trials(5, seed=2)
    trials = draw_trials(20, seed=0)
    assert trials[0] == {} and all(0 <= t["coast_frames"] <= 5 and 0.005 <= t["alpha"] <= 0.3 for t in trials[1:])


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
    for path in (plot_coasting(fake, tmp_path / "c.png"), plot_bubble(fake, tmp_path / "b.png")):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
