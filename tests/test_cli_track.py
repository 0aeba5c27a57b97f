"""The ``akkf`` command: discovery of subcommands, ``akkf track`` end to end, one-line errors."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from akkf_plugin.cli import build_parser, main
from akkf_plugin.commands import add_all, command_modules
from akkf_plugin.synthetic import make_swarm_clip

AKKF = [sys.executable, "-m", "akkf_plugin.cli"]


@pytest.fixture(scope="module")
def clip():
    return make_swarm_clip(n_frames=15, n_targets=4, seed=2)


@pytest.fixture(scope="module")
def video(clip, tmp_path_factory):
    return clip.write_video(tmp_path_factory.mktemp("video") / "swarm.mp4")


@pytest.fixture(scope="module")
def image_folder(clip, tmp_path_factory):
    return clip.write_images(tmp_path_factory.mktemp("images") / "seq07")


def akkf(*args, timeout=300):
    env = dict(os.environ, YOLO_OFFLINE="1")
    return subprocess.run([*AKKF, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=env)


def read_mot(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", ndmin=2)


def check_mot(rows: np.ndarray, n_frames: int) -> None:
    assert rows.shape[1] == 10
    assert rows[:, 0].min() >= 1 and rows[:, 0].max() <= n_frames  # 1-based frames
    assert np.all(rows[:, 1] >= 1) and np.all(rows[:, 4:6] > 0)  # IDs, positive w, h
    assert np.all(rows[:, 7:] == -1)
    # tracks in every frame but the first three: the targets are in view from frame 1, so they start with the
    # detector's first-frame dwell credit (dwell_start) and score below new_track_thresh until they have moved off it
    assert len(np.unique(rows[:, 0])) >= n_frames - 3


def video_frames(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def test_every_command_module_is_a_subcommand():
    names = command_modules()
    assert {"track", "demo", "bsb"} <= set(names)
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(names) <= set(sub.choices)
    for name in ("track", "demo", "bsb"):
        assert callable(parser.parse_args([name, *(["--source", "x"] if name == "track" else [])]).func)


def test_a_command_module_without_add_parser_is_an_error(monkeypatch):
    import akkf_plugin.commands as commands

    monkeypatch.setattr(commands, "command_modules", lambda: ["cli_helper_without_add_parser"])
    monkeypatch.setitem(sys.modules, "akkf_plugin.commands.cli_helper_without_add_parser", type(sys)("x"))
    with pytest.raises(TypeError, match="has no add_parser"):
        add_all(argparse.ArgumentParser().add_subparsers())


def test_a_command_that_cannot_be_imported_fails_alone(monkeypatch, capsys):
    import akkf_plugin.commands as commands

    monkeypatch.setattr(commands, "command_modules", lambda: ["demo", "needs_missing_extra"])
    assert main(["needs_missing_extra"]) == 2
    err = capsys.readouterr().err
    assert "the 'needs_missing_extra' command is unavailable" in err and "No module named" in err


@pytest.mark.slow
def test_track_video_writes_mot_and_annotated_video(video, clip, tmp_path):
    r = akkf("track", "--source", video, "--out", tmp_path, "--tracker", "akkf.yaml")
    assert r.returncode == 0, r.stderr
    rows = read_mot(tmp_path / "swarm.txt")
    check_mot(rows, len(clip))
    assert video_frames(tmp_path / "swarm.mp4") == len(clip)
    assert "swarm: 15 frames" in r.stdout
    assert "akkf track" in r.stderr  # the progress bar


@pytest.mark.parametrize("model, given, backend, expected", [
    (None, None, "process", {"overlap": False}),  # the jobs fill the cores: one thread per thermal detector
    ("hotspot", '{"dwell_hold": 90}', "ray", {"dwell_hold": 90, "overlap": False}),
    (None, '{"overlap": true}', "process", {"overlap": True}),  # the user's choice is kept
    (None, None, "serial", None),
    ("tophat", None, "process", None),
    ("nosuch-model", '{"k": 1}', "process", {"k": 1}),  # unchanged: the job reports the unknown model
])
def test_batch_track_jobs_get_the_parallel_detector_args(model, given, backend, expected):
    import argparse
    import json
    import os
    from types import SimpleNamespace

    from akkf_plugin.commands.track import _parallel_detector_args

    args = argparse.Namespace(model=model, detector_args=given)
    out = _parallel_detector_args(args, SimpleNamespace(workers=os.cpu_count(), name=backend))
    assert (None if out is None else json.loads(out)) == expected


@pytest.mark.slow
def test_batch_track_of_a_video_folder_equals_one_video_at_a_time(tmp_path):
    """--backend process: each video one job; the files equal those of tracking each video alone, in process."""
    folder = tmp_path / "videos"
    folder.mkdir()
    for seed in (3, 4):
        make_swarm_clip(n_frames=12, n_targets=3, seed=seed).write_video(folder / f"clip{seed}.mp4")
    (folder / "notes.txt").write_text("not a video")
    opts = ["--model", "tophat", "--no-video", "--no-progress"]
    assert main(["track", "--source", str(folder), "--out", str(tmp_path / "batch"), "--backend", "process",
                 "--workers", "2", *opts]) == 0
    for seed in (3, 4):
        assert main(["track", "--source", str(folder / f"clip{seed}.mp4"), "--out", str(tmp_path / "one"),
                     *opts]) == 0
        batch, one = read_mot(tmp_path / "batch" / f"clip{seed}.txt"), read_mot(tmp_path / "one" / f"clip{seed}.txt")
        assert len(one) > 10
        np.testing.assert_array_equal(batch, one)
    assert sorted(p.name for p in (tmp_path / "batch").iterdir()) == ["clip3.txt", "clip4.txt"]


@pytest.mark.slow
def test_track_image_folder_and_glob(image_folder, clip, tmp_path):
    r = akkf("track", "--source", image_folder, "--out", tmp_path / "a", "--tracker", "botsort.yaml", "--no-video")
    assert r.returncode == 0, r.stderr
    rows = read_mot(tmp_path / "a" / "seq07.txt")
    check_mot(rows, len(clip))
    assert not (tmp_path / "a" / "seq07.mp4").exists()
    r = akkf("track", "--source", f"{image_folder}/*.png", "--out", tmp_path / "b", "--no-progress")
    assert r.returncode == 0, r.stderr
    check_mot(read_mot(tmp_path / "b" / "images.txt"), len(clip))


def test_tracked_boxes_follow_the_targets(video, clip, tmp_path):
    """In process (faster): MOT boxes of the tophat pipeline (built for these synthetic clips) sit on the targets."""
    assert main(["track", "--source", str(video), "--out", str(tmp_path), "--no-progress", "--no-video",
                 "--model", "tophat"]) == 0
    rows = read_mot(tmp_path / "swarm.txt")
    g = clip.gt_in_frame(10)
    r = rows[rows[:, 0] == 10]
    rc = r[:, 2:4] + r[:, 4:6] / 2
    for c in g[:, 2:4] + g[:, 4:6] / 2:
        assert np.linalg.norm(rc - c, axis=1).min() < 6  # within ~half a box (MP4 compression blurs)


@pytest.mark.slow
def test_track_with_yolo_goes_through_model_track(video, tmp_path):
    r = akkf("track", "--source", video, "--model", "yolo26n.yaml", "--imgsz", 300, "--out", tmp_path,
             "--no-progress")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "swarm.txt").exists() and video_frames(tmp_path / "swarm.mp4") == 15
    # Ultralytics' warnings reach the user (the command once set YOLO_VERBOSE=False, which hides them)
    assert "imgsz=[300] must be multiple of max stride 32, updating to [320]" in r.stdout + r.stderr


def test_yolo_tracks_of_one_video_do_not_carry_into_the_next(tmp_path, monkeypatch):
    """Folders through model.track: the tracker is reset per video (no coasted ghost, IDs from 1), not per image."""
    import torch
    import ultralytics

    folder = tmp_path / "videos"
    folder.mkdir()
    background = np.random.default_rng(0).integers(0, 40, (128, 128, 3), dtype=np.uint8)
    for name in ("a", "b"):
        writer = cv2.VideoWriter(str(folder / f"{name}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 10, (128, 128))
        for _ in range(6):
            writer.write(background)
        writer.release()

    class InjectedYOLO(ultralytics.YOLO):
        """Random weights; each frame's detections replaced by one target: left in a.mp4, right in b.mp4."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)

            def inject(predictor):
                for r in predictor.results:
                    x = 20 if r.path.endswith("a.mp4") else 80
                    seen = not r.path.endswith("4.png")  # the images' target is missed in the last one
                    rows = torch.tensor([[x, 20, x + 20, 40, 0.9, 0]] * seen, dtype=torch.float32)
                    r.update(boxes=rows.reshape(-1, 6))

            self.add_callback("on_predict_postprocess_end", inject)

    monkeypatch.setattr(ultralytics, "YOLO", InjectedYOLO)
    out = tmp_path / "o"
    assert main(["track", "--source", str(folder), "--model", "yolo26n.yaml", "--imgsz", "64", "--out", str(out),
                 "--no-video", "--no-progress", "--tracker", "akkf.yaml"]) == 0
    a, b = read_mot(out / "a.txt"), read_mot(out / "b.txt")
    assert set(a[:, 1]) == {1} and set(a[:, 2]) == {20}
    assert set(b[:, 1]) == {1} and set(b[:, 2]) == {80}  # no box of a.mp4's target, and IDs start again
    images = tmp_path / "images"
    images.mkdir()
    for k in range(5):
        cv2.imwrite(str(images / f"{k}.png"), background)
    assert main(["track", "--source", str(images), "--model", "yolo26n.yaml", "--imgsz", "64", "--out", str(out),
                 "--no-video", "--no-progress", "--tracker", "akkf.yaml"]) == 0
    rows = read_mot(out / "images.txt")
    assert rows[:, 0].tolist() == [1, 2, 3, 4, 5] and set(rows[:, 1]) == {1}  # frame 5: the track coasted


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--source", "missing/clip.mp4"], "source not found: missing/clip.mp4"),
        (["--source", "{video}", "--tracker", "nope.yaml"], "unknown tracker config 'nope.yaml'"),
        (["--source", "{video}", "--model", "resnet50"], "unknown model 'resnet50'"),
        (["--source", "{bad}"], "cannot read the video"),
        (["--source", "{video}", "--model", "{tmp}/best.pth"], "checkpoint not found"),
        (["--source", "{tmp}/*.png"], "no files match"),
        (["--source", "{video}", "--tracker", "{tmp}/type.yaml"], "unknown tracker_type 'nosuch' in"),
        (["--source", "{video}", "--tracker", "{tmp}/value.yaml"], "invalid value 2 for key 'alpha'"),
        (["--source", "{video}", "--tracker", "{tmp}/reid.yaml"], "with_reid with model: auto needs YOLO's own"),
    ],
)
def test_user_errors_are_one_line(args, needle, video, tmp_path, capsys):
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"not a video")
    (tmp_path / "type.yaml").write_text("tracker_type: nosuch\n")
    (tmp_path / "value.yaml").write_text("tracker_type: akkf\nalpha: 2\n")
    (tmp_path / "reid.yaml").write_text("tracker_type: akkf\nwith_reid: True\n")  # the hot-spot detector has no
    args = [a.format(video=video, bad=bad, tmp=tmp_path) for a in args]
    assert main(["track", *args, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("akkf track: error: ") and needle in err[-1]


@pytest.mark.parametrize("option", ["--vid-stride", "--workers"])
def test_a_stride_or_worker_count_below_one_is_a_usage_error(option, video, tmp_path, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(["track", "--source", str(video), option, "0", "--out", str(tmp_path)])
    assert stopped.value.code == 2
    assert f"argument {option}: expected a whole number >= 1, got 0" in capsys.readouterr().err


def test_a_partial_tracker_yaml_takes_the_defaults_of_the_missing_keys(video, tmp_path):
    """Only the keys that differ: the stock tracker classes read every key, so the missing ones are filled in with
    akkf.yaml's values: the same output as the whole of akkf.yaml with that one key changed."""
    from akkf_plugin.packaged import packaged_config

    (tmp_path / "short.yaml").write_text("tracker_type: akkf\ncoast_frames: 0\nnew_track_thresh: 0.6\n")
    full_text = packaged_config("akkf.yaml").read_text()
    changed = re.sub(r"(?m)^coast_frames: .*$", "coast_frames: 0", full_text)
    changed = re.sub(r"(?m)^new_track_thresh: .*$", "new_track_thresh: 0.6", changed)
    assert "\ncoast_frames: 0\n" in changed and "\nnew_track_thresh: 0.6" in changed
    (tmp_path / "full.yaml").write_text(changed)
    rows = {}
    for name in ("short", "full"):
        assert main(["track", "--source", str(video), "--tracker", str(tmp_path / f"{name}.yaml"), "--no-video",
                     "--no-progress", "--out", str(tmp_path / name)]) == 0
        rows[name] = read_mot(tmp_path / name / "swarm.txt")
    assert main(["track", "--source", str(video), "--tracker", "akkf.yaml", "--no-video", "--no-progress",
                 "--out", str(tmp_path / "default")]) == 0
    default = read_mot(tmp_path / "default" / "swarm.txt")
    assert len(rows["short"]) > 0
    np.testing.assert_array_equal(rows["short"], rows["full"])
    assert len(rows["short"]) < len(default)  # the two keys changed something: fewer tracks born


def test_ctrl_c_writes_the_frames_tracked_so_far(video, tmp_path, monkeypatch, capsys):
    """A webcam or stream ends with Ctrl-C: its MOT rows and video up to there are kept."""
    from akkf_plugin.commands import track as track_cmd

    tracked = track_cmd.tracked_results

    def stopped_after_five(*args, **kwargs):
        for k, result in enumerate(tracked(*args, **kwargs)):
            if k == 5:
                raise KeyboardInterrupt
            yield result

    monkeypatch.setattr(track_cmd, "tracked_results", stopped_after_five)
    assert main(["track", "--source", str(video), "--out", str(tmp_path), "--no-progress"]) == 130
    captured = capsys.readouterr()
    assert "swarm: 5 frames" in captured.out and "akkf track: interrupted" in captured.err
    rows = read_mot(tmp_path / "swarm.txt")
    assert set(rows[:, 0]) <= {1, 2, 3, 4, 5} and len(rows) and video_frames(tmp_path / "swarm.mp4") == 5


@pytest.mark.slow
def test_console_script_error_exit_status(tmp_path):
    exe = Path(sys.executable).with_name("akkf")
    if not exe.exists():
        pytest.skip("console script not installed (pip install -e .)")
    r = subprocess.run([str(exe), "track", "--source", str(tmp_path / "none.mp4")], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and r.stderr.strip() == f"akkf track: error: source not found: {tmp_path / 'none.mp4'}"


def test_rfdetr_without_weights_offline_names_the_file(video, tmp_path, monkeypatch, capsys):
    pytest.importorskip("rfdetr")
    monkeypatch.setenv("RF_HOME", str(tmp_path / "rf_home"))
    monkeypatch.setenv("YOLO_OFFLINE", "1")
    assert main(["track", "--source", str(video), "--model", "rfdetr-nano", "--out", str(tmp_path / "o"),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("akkf track: error: RF-DETR weights 'rf-detr-nano.pth'") and "rf_home" in err


@pytest.mark.slow
def test_track_with_an_rfdetr_checkpoint_and_a_tracker_yaml_path(tmp_path):
    """A fine-tuned-style checkpoint (random weights, 2 classes) through the command, with a custom tracker YAML."""
    pytest.importorskip("rfdetr")
    import torch
    import yaml
    from rfdetr import RFDETRNano

    from akkf_plugin.packaged import packaged_config

    model = RFDETRNano(pretrain_weights=None, resolution=128, num_classes=2)
    args = dict(model.model_config.model_dump(), class_names=["uav", "bird"])
    ckpt = tmp_path / "tiny_uav.pth"
    torch.save({"model": model.model.model.state_dict(), "args": args, "model_name": "RFDETRNano"}, ckpt)
    cfg = yaml.safe_load(packaged_config("akkf.yaml").read_text())
    cfg.update(track_low_thresh=0.0, track_high_thresh=0.01, new_track_thresh=0.01, gmc_method="none")
    tracker = tmp_path / "low_akkf.yaml"
    tracker.write_text(yaml.safe_dump(cfg))
    small = make_swarm_clip(n_frames=3, n_targets=2, size=(96, 160), seed=4)
    video = small.write_video(tmp_path / "tiny.mp4")
    r = akkf("track", "--source", video, "--model", ckpt, "--imgsz", 96, 160, "--conf", 0.0, "--tracker", tracker,
             "--out", tmp_path / "out", "--no-progress")
    assert r.returncode == 0, r.stderr
    rows = read_mot(tmp_path / "out" / "tiny.txt")
    assert len(rows) and set(rows[:, 0]) <= {1, 2, 3} and rows[:, 0].min() == 1  # tracks confirmed in frame 1
    assert video_frames(tmp_path / "out" / "tiny.mp4") == 3


@pytest.mark.parametrize(("value", "needle"), [
    ("{bad", "--detector-args is not valid JSON"),
    ("[1, 2]", "--detector-args must be a JSON object"),
    ('{"dwell_holdd": 90}', "unknown thermal detector parameter(s) ['dwell_holdd']"),
    ('{"dwell_hold": -1}', "dwell_hold >= 0"),
])
def test_bad_detector_args_are_one_line_errors(value, needle, video, tmp_path, capsys):
    assert main(["track", "--source", str(video), "--detector-args", value, "--out", str(tmp_path),
                 "--no-progress", "--no-video"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("akkf track: error: ") and needle in err[-1]


def test_detector_args_reach_the_detector(video, tmp_path):
    """Seeds no blob can reach: no detections, so no tracks; the defaults on the same clip track the targets."""
    assert main(["track", "--source", str(video), "--out", str(tmp_path / "off"), "--no-progress", "--no-video",
                 "--detector-args", '{"k_seed": 1000, "k_grow": 1000}']) == 0
    assert main(["track", "--source", str(video), "--out", str(tmp_path / "on"), "--no-progress", "--no-video"]) == 0
    assert (tmp_path / "off" / "swarm.txt").read_text().strip() == ""
    assert len(read_mot(tmp_path / "on" / "swarm.txt")) > 10


def test_an_image_folder_of_mixed_sizes_gives_a_video_of_every_frame(tmp_path):
    """OpenCV's writer drops frames of another size than the first: they are scaled to it instead."""
    from akkf_plugin.visualize import VideoSink

    with VideoSink(tmp_path / "mixed.mp4", 10) as sink:
        for k in range(6):
            sink.write(np.full((64, 80, 3) if k % 2 else (128, 160, 3), 40 * k, np.uint8))
    assert sink.frames == 6 and video_frames(tmp_path / "mixed.mp4") == 6
    cap = cv2.VideoCapture(str(tmp_path / "mixed.mp4"))
    assert (cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (160, 128)
    cap.release()
