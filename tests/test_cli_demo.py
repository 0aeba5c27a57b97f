"""``akkf demo``: the weight-free pipeline on the synthetic clip prints HOTA / MOTA / IDF1 per tracker."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

pytest.importorskip("trackeval")


@pytest.mark.slow
def test_demo_prints_metrics_for_akkf_and_botsort():
    env = dict(os.environ, YOLO_OFFLINE="1")
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "demo"], capture_output=True, text=True,
                       timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    header = next(line for line in r.stdout.splitlines() if line.startswith("tracker"))
    assert header.split() == ["tracker", "HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN"]
    for name in ("akkf.yaml", "botsort.yaml"):
        row = next(line for line in r.stdout.splitlines() if line.startswith(name))
        hota, hota0, mota, idf1 = map(float, row.split()[1:5])
        assert 20 < hota <= 100 and 20 < idf1 <= 100 and 0 < mota <= 100  # the pipeline actually tracks
    assert re.search(r"\(\d+\.\d s\)", r.stdout)


def test_demo_claims_akkf_against_stock_botsort():
    """The README's demo claims, same detector: on the synthetic swarm AKKF wins by more than 2 HOTA points; on the
    shipped real clip it keeps MOTA and IDF1 at least at BoT-SORT's and its HOTA within 1 point (62.2 against 62.9:
    the labelled box shrinks by a quarter within two frames at frame 130, which the smoothed box size follows more
    slowly)."""
    from akkf_plugin.commands.demo import run_demo, run_real_demo

    synthetic = run_demo(["akkf.yaml", "botsort.yaml"])
    assert synthetic["akkf.yaml"]["HOTA"] > synthetic["botsort.yaml"]["HOTA"] + 0.02, synthetic
    real = run_real_demo(["akkf.yaml", "botsort.yaml"])
    ours, stock = real["akkf.yaml"], real["botsort.yaml"]
    assert ours["MOTA"] >= stock["MOTA"] and ours["IDF1"] >= stock["IDF1"]
    assert abs(ours["HOTA"] - stock["HOTA"]) < 0.01, {k: v["HOTA"] for k, v in real.items()}


def test_demo_is_deterministic_and_saves_files(tmp_path):
    from akkf_plugin.commands.demo import run_demo

    a = run_demo(["akkf.yaml"], n_frames=30, n_targets=3, seed=1, save=tmp_path)
    b = run_demo(["akkf.yaml"], n_frames=30, n_targets=3, seed=1)
    assert a["akkf.yaml"]["HOTA"] == b["akkf.yaml"]["HOTA"] > 0.2
    assert {"clip.mp4", "gt.txt", "akkf.txt", "akkf.mp4"} <= {p.name for p in tmp_path.iterdir()}


def test_demo_unknown_tracker_is_a_one_line_error(capsys):
    from akkf_plugin.cli import main

    assert main(["demo", "--trackers", "akkf.yaml", "sorted.yaml", "--frames", "5"]) == 2
    assert "unknown tracker config 'sorted.yaml'" in capsys.readouterr().err


def test_demo_swarm_clip_is_scored():
    """The shipped swarm clip (rendered from the real MultiUAV-054 layout, 34 drones a frame, 60 frames): the default
    detector and each tracker are scored against its boxes (akkf.yaml HOTA 52.1, HOTA0 66.7 when written)."""
    from akkf_plugin.commands.demo import SWARM_CLIPS, run_swarm_demo
    from akkf_plugin.eval.video import find_labelled_videos, read_gt

    (seq,) = find_labelled_videos(SWARM_CLIPS)
    gt = read_gt(seq)
    assert len(gt) / len(set(gt[:, 0])) > 30  # a dense swarm
    assert (SWARM_CLIPS / "PROVENANCE.md").read_text().count("MultiUAV-054") >= 2
    res = run_swarm_demo(["akkf.yaml"])["akkf.yaml"]
    assert res["frames"] == 60
    assert res["HOTA"] > 0.45 and res["HOTA0"] > 0.6
