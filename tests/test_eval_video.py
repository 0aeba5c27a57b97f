"""``akkf eval`` on labelled videos: detector + tracker end to end, ``--results`` scoring, class filter."""

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from akkf_plugin.eval.video import find_labelled_videos, read_gt

SHARED_VAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "svanstrom_ir" / "val"
ENV = {**os.environ, "YOLO_OFFLINE": "1"}


def make_labelled_video(root: Path, name: str = "clip01", n: int = 40) -> Path:
    """A 160x128 grey video: one warm 8x6 target moving right over a noisy sky, a static warm post; labels class 1
    for the target and class 2 for a 'bird' row that the default class filter drops."""
    seq = root / name
    (seq / "gt").mkdir(parents=True)
    rng = np.random.default_rng(0)
    writer = cv2.VideoWriter(str(seq / f"{name}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 30, (160, 128))
    rows = []
    for t in range(n):
        f = rng.normal(60, 1.5, (128, 160)).astype(np.float32)
        f[100:128, 70:74] += 80  # static warm post (clutter)
        x, y = 20 + 2 * t, 40
        f[y:y + 6, x:x + 8] += 70
        writer.write(cv2.cvtColor(f.clip(0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR))
        rows.append(f"{t + 1},1,{x - 2},{y - 2},12,10,1,1,1")
        rows.append(f"{t + 1},2,130,10,5,5,1,2,1")
    writer.release()
    (seq / "gt" / "gt.txt").write_text("\n".join(rows) + "\n")
    (seq / "seqinfo.ini").write_text(f"[Sequence]\nname={name}\nframeRate=30\nseqLength={n}\nimWidth=160\n"
                                     "imHeight=128\n")
    return seq


def test_read_gt_class_filter(tmp_path):
    seq = make_labelled_video(tmp_path)
    assert set(read_gt(seq)[:, 7]) == {1}
    assert set(read_gt(seq, None)[:, 7]) == {1, 2}
    assert find_labelled_videos(tmp_path) == [seq]


def test_eval_labelled_video_and_results_dir(tmp_path):
    make_labelled_video(tmp_path / "data")
    # this clip labels its 8x6 target with a 2 px margin each side: the box calibration of that labelling
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "eval", str(tmp_path / "data"), "--trackers",
                        "akkf.yaml", "--workers", "1", "--no-progress", "--per-sequence", "--out",
                        str(tmp_path / "ev"), "--detector-args", '{"b_w": 4, "b_h": 4}'], capture_output=True,
                       text=True, timeout=300, env=ENV)
    assert r.returncode == 0, r.stderr
    assert "| akkf.yaml | clip01 |" in r.stdout  # the per-sequence table
    res = json.loads((tmp_path / "ev" / "results.json").read_text())["akkf.yaml"]
    assert res["HOTA"] > 0.3  # the target is tracked
    assert (tmp_path / "ev" / "detections" / "clip01" / "det" / "det.txt").stat().st_size > 0

    # the same pipeline through akkf track, then scored with --results
    video = tmp_path / "data" / "clip01" / "clip01.mp4"
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "track", "--source", str(video), "--out",
                        str(tmp_path / "tr"), "--no-video", "--no-progress", "--detector-args", '{"b_w": 4, "b_h": 4}'],
                       capture_output=True, text=True, timeout=300, env=ENV)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "eval", str(tmp_path / "data"), "--results",
                        str(tmp_path / "tr"), "--out", str(tmp_path / "ev2")], capture_output=True, text=True,
                       timeout=300, env=ENV)
    assert r.returncode == 0, r.stderr
    scored = json.loads((tmp_path / "ev2" / "results.json").read_text())
    (label, tracked), = scored.items()
    assert tracked["HOTA"] == pytest.approx(res["HOTA"], abs=0.02)


def test_eval_detector_args_reach_the_detector(tmp_path, capsys):
    from akkf_plugin.cli import main

    make_labelled_video(tmp_path / "data")
    common = ["eval", str(tmp_path / "data"), "--trackers", "akkf.yaml", "--workers", "1", "--no-progress",
              "--bootstrap", "0"]
    assert main([*common, "--out", str(tmp_path / "off"), "--detector-args", '{"k_seed": 1000, "k_grow": 1000}']) == 0
    assert (tmp_path / "off" / "detections" / "clip01" / "det" / "det.txt").read_text().strip() == ""
    assert json.loads((tmp_path / "off" / "results.json").read_text())["akkf.yaml"]["HOTA"] == 0
    assert main([*common, "--out", str(tmp_path / "bad"), "--detector-args", '{"kseed": 1}']) == 2
    assert "unknown thermal detector parameter(s) ['kseed']" in capsys.readouterr().err


@pytest.mark.parametrize("model, given, workers, backend, overlap", [
    (None, {}, os.cpu_count(), "process", False),  # a pool that fills the cores: one thread per detector
    ("hotspot", {"dwell_hold": 90}, os.cpu_count(), "process", False),
    (None, {}, 1, "ray", False),  # Ray schedules a task per CPU
    (None, {"overlap": True}, os.cpu_count(), "process", True),  # the user's choice is kept
    (None, {}, 1, "serial", None),  # one stream: the second thread pays
    (None, {}, os.cpu_count() + 1, "serial", None),
    (None, {}, 1, "process", None),
    ("tophat", {}, os.cpu_count(), "process", None),  # other detectors have no such parameter
])
def test_parallel_detection_jobs_turn_the_thermal_overlap_thread_off(model, given, workers, backend, overlap):
    from akkf_plugin.eval.video import parallel_detector_kwargs

    kwargs = parallel_detector_kwargs(model, given, workers, backend)
    assert kwargs.get("overlap") == overlap and {k: v for k, v in kwargs.items() if k != "overlap"} == {
        k: v for k, v in given.items() if k != "overlap"}


def test_prepare_detections_passes_the_parallel_kwargs_to_every_job(tmp_path, monkeypatch):
    import akkf_plugin.eval.backends as backends_mod
    from akkf_plugin.eval.video import prepare_detections

    make_labelled_video(tmp_path / "data", "a", n=3)
    make_labelled_video(tmp_path / "data", "b", n=3)
    seen = []
    monkeypatch.setattr(backends_mod, "run_jobs", lambda fn, jobs, *a, **k: seen.extend(jobs))
    prepare_detections(tmp_path / "data", tmp_path / "out", detector_kwargs={"dwell_hold": 60},
                       workers=max(2, os.cpu_count()), progress=False)
    assert [job[3] for job in seen] == [{"dwell_hold": 60, "overlap": False}] * 2
    seen.clear()
    prepare_detections(tmp_path / "data", tmp_path / "out", detector_kwargs={"dwell_hold": 60}, workers=1,
                       progress=False)
    assert [job[3] for job in seen] == [{"dwell_hold": 60}] * 2


def test_eval_results_dir_unknown_sequence_is_named(tmp_path):
    make_labelled_video(tmp_path / "data")
    (tmp_path / "res").mkdir()
    (tmp_path / "res" / "nosuch.txt").write_text("1,1,0,0,5,5,1,-1,-1,-1\n")
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "eval", str(tmp_path / "data"), "--results",
                        str(tmp_path / "res")], capture_output=True, text=True, timeout=120, env=ENV)
    assert r.returncode == 2 and "nosuch.txt" in r.stderr


@pytest.mark.skipif(not SHARED_VAL.is_dir(), reason=f"real thermal videos not found at {SHARED_VAL}")
def test_eval_on_real_val_video(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    (data / "IR_DRONE_004").symlink_to(SHARED_VAL / "IR_DRONE_004", target_is_directory=True)  # read in place
    # the svanstrom_ir labels are loose: the preset calibration fitted on its train split
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "eval", str(data), "--trackers", "akkf.yaml",
                        "--workers", "1", "--no-progress", "--out", str(tmp_path / "ev"),
                        "--detector-args", "svanstrom_ir"], capture_output=True, text=True, timeout=300, env=ENV)
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "ev" / "results.json").read_text())["akkf.yaml"]
    assert res["HOTA"] > 0.4 and res["MOTA"] > 0.5
