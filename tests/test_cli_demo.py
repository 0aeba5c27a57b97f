"""``akkf demo``: the weight-free pipeline on the synthetic clip prints HOTA / MOTA / IDF1 per tracker."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

pytest.importorskip("trackeval")


def _tables(stdout: str) -> list[dict[str, dict[str, float]]]:
    """The demo's tables in print order (synthetic, real, swarm): ``{tracker: {column: value}}``, percent as printed."""
    tables, columns = [], None
    for line in stdout.splitlines():
        cells = line.split()
        if cells[:1] == ["tracker"]:
            columns = cells[1:]
            tables.append({})
        elif columns and len(cells) == len(columns) + 1 and cells[0].endswith(".yaml"):
            tables[-1][cells[0]] = dict(zip(columns, map(float, cells[1:]), strict=True))
    return tables


@pytest.mark.slow
def test_demo_prints_its_three_clips_and_backs_the_readme_claims():
    """``akkf demo`` as a user runs it: one table per clip, with the README's claims, same detector per clip.

    On the synthetic swarm AKKF wins by more than 2 HOTA points; on the shipped real clip it keeps MOTA and IDF1 at
    least at BoT-SORT's and its HOTA within 1 point (62.2 against 62.9: the labelled box shrinks by a quarter within
    two frames at frame 130, which the smoothed box size follows more slowly); on the swarm clip (rendered from the
    real MultiUAV-054 layout) the default detector and akkf.yaml reach HOTA 45 and HOTA0 60 (52.1 / 66.7 written).
    """
    env = dict(os.environ, YOLO_OFFLINE="1")
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "demo"], capture_output=True, text=True,
                       timeout=240, env=env)
    assert r.returncode == 0, r.stderr
    header = next(line for line in r.stdout.splitlines() if line.startswith("tracker"))
    assert header.split() == ["tracker", "HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN"]
    synthetic, real, swarm = _tables(r.stdout)
    for table in (synthetic, real, swarm):
        assert set(table) == {"akkf.yaml", "botsort.yaml"}
        for row in table.values():
            assert 0 <= row["HOTA"] <= 100 and 0 <= row["IDF1"] <= 100 and row["MOTA"] <= 100
    assert synthetic["akkf.yaml"]["HOTA"] > synthetic["botsort.yaml"]["HOTA"] + 2, synthetic
    ours, stock = real["akkf.yaml"], real["botsort.yaml"]
    assert ours["MOTA"] >= stock["MOTA"] and ours["IDF1"] >= stock["IDF1"], real
    assert abs(ours["HOTA"] - stock["HOTA"]) < 1, real
    assert swarm["akkf.yaml"]["HOTA"] > 45 and swarm["akkf.yaml"]["HOTA0"] > 60, swarm
    assert re.search(r"\(\d+\.\d s\)", r.stdout)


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


def test_demo_swarm_clip_is_a_dense_real_layout_scored_per_frame():
    """The shipped swarm clip: 34 drones a frame over 60 frames, its provenance named; its score is checked above."""
    from akkf_plugin.commands.demo import SWARM_CLIPS
    from akkf_plugin.eval.video import find_labelled_videos, read_gt

    (seq,) = find_labelled_videos(SWARM_CLIPS)
    gt = read_gt(seq)
    assert len(set(gt[:, 0])) == 60
    assert len(gt) / len(set(gt[:, 0])) > 30  # a dense swarm
    assert (SWARM_CLIPS / "PROVENANCE.md").read_text().count("MultiUAV-054") >= 2
