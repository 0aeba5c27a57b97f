"""End to end through the real entry points: ``model.track()`` and the ``yolo`` command."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from conftest import box
from ultralytics import YOLO

from akkf_plugin import AKKF, AKKFKalmanFilter

H, W = 256, 320
PATTERN = "11111011100000111"  # '0' = the detector misses target 1 in that frame


def frames(n=None):
    """A static camera: the same textured background every frame, so BoT-SORT's GMC estimates no motion."""
    n = len(PATTERN) if n is None else n
    background = np.random.default_rng(0).integers(0, 40, (H, W, 3), dtype=np.uint8)
    return [background.copy() for _ in range(n)]


def scripted_boxes(k):
    """Two targets per frame (one missed per PATTERN), as an Ultralytics (N, 6) boxes tensor."""
    rows = [box(60 + 4 * k, 80, 30, 24, 0.9, 0)] if PATTERN[k] == "1" else []
    rows.append(box(250 - 3 * k, 180, 26, 30, 0.8, 0))
    return torch.tensor(rows, dtype=torch.float32)


def inject(model, masks=False):
    """A user callback, run before the tracker's, that replaces the random-weight detections by scripted ones."""
    state = {"k": 0}

    def _inject(predictor):
        for r in predictor.results:
            b = scripted_boxes(state["k"])
            r.update(boxes=b)
            if masks:
                m = torch.zeros((len(b), *r.orig_shape))
                for i, (x1, y1, x2, y2) in enumerate(b[:, :4].int().tolist()):
                    m[i, y1:y2, x1:x2] = 1
                r.update(masks=m)
        state["k"] += 1

    model.add_callback("on_predict_postprocess_end", _inject)


def test_model_track_uses_akkf_and_returns_ids():
    model = YOLO("yolo26n.yaml")
    inject(model)
    results = [model.track(f, tracker="akkf.yaml", persist=True, verbose=False, imgsz=320)[0] for f in frames()]
    tracker = model.predictor.trackers[0]
    assert isinstance(tracker, AKKF) and isinstance(tracker.kalman_filter, AKKFKalmanFilter)
    # the bare name was resolved for building the tracker, but the user's argument is left as given (Ultralytics
    # would rebuild the predictor, and lose the tracks, if it changed between calls)
    assert model.predictor.args.tracker == "akkf.yaml"
    assert results[0].boxes.is_track and sorted(results[0].boxes.id.int().tolist()) == [1, 2]
    # frame 6 (index 5): target 1 missed -> coasted, still output with its ID, marked in Results.coasted
    r = results[5]
    ids = r.boxes.id.int().tolist()
    assert sorted(ids) == [1, 2]
    assert r.coasted.tolist() == [i == 1 for i in ids]
    assert not results[4].coasted.any()
    # indices 9-13: five misses -> coasted for coast_frames of them (the shipped default is 4; the track's hit rate,
    # 8 of 13 frames at index 12, is above coast_min_hit_rate), then not output
    coast = tracker.config.coast_frames
    assert 1 <= coast < 5 and tracker.config.coast_min_hit_rate <= 8 / 13
    for j in range(9, 14):
        r = results[j]
        if j - 9 < coast:
            assert sorted(r.boxes.id.int().tolist()) == [1, 2] and r.coasted.tolist().count(True) == 1
        else:
            assert r.boxes.id.int().tolist() == [2] and not r.coasted.any()
    assert 1 in results[14].boxes.id.int().tolist() and not results[14].coasted.any()  # re-found, same ID


def test_segmentation_coasted_box_has_empty_mask():
    model = YOLO("yolo26n-seg.yaml")
    inject(model, masks=True)
    results = [model.track(f, tracker="akkf.yaml", persist=True, verbose=False, imgsz=320)[0] for f in frames(7)]
    r = results[5]
    assert r.masks is not None and len(r.masks) == len(r.boxes) == 2
    coasted = r.coasted
    assert coasted.sum() == 1
    assert r.masks.data[torch.as_tensor(coasted)].sum() == 0
    assert r.masks.data[torch.as_tensor(~coasted)].sum() > 0
    r.plot()  # a Results with a coasted row still renders
    for copy in (r.cpu(), r.to("cpu"), r.numpy()):  # copies keep the coasted flags (Ultralytics copies its own fields)
        assert copy.coasted.tolist() == coasted.tolist() and len(copy.masks) == 2
    part = r[torch.as_tensor(coasted)]
    assert part.coasted.tolist() == [True] and part.masks.data.sum() == 0
    assert r[1:].coasted.tolist() == coasted[1:].tolist() and r[0].coasted.tolist() == coasted[:1].tolist()


def test_stock_trackers_unchanged():
    model = YOLO("yolo26n.yaml")
    inject(model)
    for f in frames(6):
        r = model.track(f, tracker="botsort.yaml", persist=True, verbose=False, imgsz=320)[0]
    assert type(model.predictor.trackers[0]).__name__ == "BOTSORT"
    assert not hasattr(r, "coasted")  # the stock callback built this result


def test_bad_config_fails_at_build_naming_the_key(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text((Path(__import__("akkf_plugin").packaged.CONFIG_DIR) / "akkf.yaml").read_text() + "alpha: 3\n")
    with pytest.raises(ValueError, match="alpha"):
        YOLO("yolo26n.yaml").track(frames(1)[0], tracker=str(cfg), verbose=False, imgsz=320)


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("AKKF_")}
    env.update(YOLO_OFFLINE="1", **extra)
    return env


def _yolo():
    exe = Path(sys.executable).with_name("yolo")
    if exe.exists():
        return [str(exe)]
    return [sys.executable, "-c", "from ultralytics.cfg import entrypoint; entrypoint()"]


@pytest.fixture
def image_dir(tmp_path):
    src = tmp_path / "images"
    src.mkdir()
    for i, f in enumerate(frames(4)):
        cv2.imwrite(str(src / f"{i:04d}.png"), f)
    return src


@pytest.mark.slow
def test_yolo_cli_finds_packaged_config_without_import(tmp_path, image_dir):
    """`yolo track tracker=akkf.yaml` in a fresh interpreter, from a directory without that file."""
    work = tmp_path / "cwd"
    work.mkdir()
    # low thresholds so the random-weight model yields tracks whose IDs reach the label files
    cfg = (Path(__import__("akkf_plugin").packaged.CONFIG_DIR) / "akkf.yaml").read_text()
    low = cfg.replace("track_high_thresh: 0.25", "track_high_thresh: 0.0").replace(
        "new_track_thresh: 0.25", "new_track_thresh: 0.0").replace("track_low_thresh: 0.1", "track_low_thresh: 0.0")
    (work / "akkf_low.yaml").write_text(low)
    common = ["track", "model=yolo26n.yaml", f"source={image_dir}", "imgsz=160", "conf=0.0", "save=False"]
    run = subprocess.run(
        [*_yolo(), *common, "tracker=akkf.yaml", f"project={work / 'runs'}", "name=a"],
        cwd=work, env=_env(), capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    run = subprocess.run(
        [*_yolo(), *common, "tracker=akkf_low.yaml", "save_txt=True", f"project={work / 'runs'}", "name=b"],
        cwd=work, env=_env(), capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    labels = sorted((work / "runs" / "b" / "labels").glob("*.txt"))
    assert labels, run.stdout[-2000:] + run.stderr[-2000:]
    assert all(len(line.split()) == 6 for line in labels[-1].read_text().splitlines())  # cls xywh id
    # a config error from our validation proves our tracker class was built by the plain `yolo` command
    (work / "akkf_bad.yaml").write_text(re.sub(r"coast_frames: \d+", "coast_frames: -2", cfg))
    run = subprocess.run(
        [*_yolo(), *common, "tracker=akkf_bad.yaml"], cwd=work, env=_env(), capture_output=True, text=True, timeout=300
    )
    assert run.returncode != 0 and "coast_frames" in run.stderr + run.stdout


@pytest.mark.slow  # fresh interpreters: out of the mutation runs' reach
def test_startup_hook_registers_lazily_and_can_be_switched_off():
    probe = (
        "import sys; assert 'torch' not in sys.modules and 'numpy' not in sys.modules and "
        "'ultralytics' not in sys.modules and 'akkf_plugin' not in sys.modules;"
        "hooked = '_akkf_plugin_startup' in sys.modules;"
        "from ultralytics.trackers.track import TRACKER_MAP; print(hooked, 'akkf' in TRACKER_MAP)"
    )
    on = subprocess.run([sys.executable, "-c", probe], env=_env(), capture_output=True, text=True, timeout=120)
    assert on.stdout.split() == ["True", "True"], on.stderr
    off = subprocess.run(
        [sys.executable, "-c", probe], env=_env(AKKF_PLUGIN_AUTOLOAD="0"), capture_output=True, text=True, timeout=120
    )
    assert off.stdout.split() == ["True", "False"], off.stderr  # module imported (tiny), hook not installed


def test_import_registers_and_twice_is_harmless():
    import ultralytics.trackers.track as track

    import akkf_plugin

    akkf_plugin.register()
    akkf_plugin.register_ultralytics()
    assert track.TRACKER_MAP["akkf"] is AKKF
    assert track.on_predict_start.__module__ == "akkf_plugin.integrations.ultralytics_callbacks"
    assert track._akkf_original_on_predict_start.__module__ == "ultralytics.trackers.track"


def test_local_file_wins_over_packaged(tmp_path, monkeypatch):
    from akkf_plugin.integrations.ultralytics_callbacks import resolve_tracker

    monkeypatch.chdir(tmp_path)
    assert Path(resolve_tracker("akkf.yaml")).parent.name == "trackers_cfg"
    (tmp_path / "akkf.yaml").write_text("tracker_type: akkf\n")
    assert resolve_tracker("akkf.yaml") == "akkf.yaml"
    assert resolve_tracker("botsort.yaml") == "botsort.yaml"  # stock names are left to Ultralytics


@pytest.mark.parametrize(("name", "cls"), [("akkf.yaml", "AKKF"), ("botsort_tfps_coast.yaml", "BoTSORTHooks")])
def test_with_reid_uses_detector_features(tmp_path, name, cls):
    cfg = tmp_path / "reid.yaml"
    text = (Path(__import__("akkf_plugin").packaged.CONFIG_DIR) / name).read_text()
    for key in ("track_high_thresh", "track_low_thresh", "new_track_thresh"):  # random weights: low scores
        text = re.sub(rf"{key}: [0-9.]+", f"{key}: 0.0", text)
    cfg.write_text(text.replace("with_reid: False", "with_reid: True"))
    model = YOLO("yolo11n.yaml")  # a non-end-to-end Detect head, whose input features are reused
    for f in frames(3):
        model.track(f, tracker=str(cfg), persist=True, verbose=False, imgsz=320, conf=0.0001)
    tracker = model.predictor.trackers[0]
    assert type(tracker).__name__ == cls and tracker.encoder is not None
    assert model.predictor._feats is not None
    tracks = tracker.tracked_stracks + tracker.lost_stracks
    assert tracks and all(t.smooth_feat is not None for t in tracks)


def test_a_path_names_a_packaged_config_as_a_string_does():
    model = YOLO("yolo26n.yaml")
    inject(model)
    for f in frames(3):
        result = model.track(f, tracker=Path("akkf.yaml"), persist=True, verbose=False, imgsz=320)[0]
    assert isinstance(model.predictor.trackers[0], AKKF) and sorted(result.boxes.id.int().tolist()) == [1, 2]


def test_appearance_features_follow_the_tracked_boxes():
    """``result.feats`` (ReID with the detector's features) gets one row per tracked box; coasted rows are zero."""
    from ultralytics.engine.results import Results

    from akkf_plugin.integrations.ultralytics_callbacks import tracked_results

    result = Results(np.zeros((H, W, 3), np.uint8), path="f.jpg", names={0: "uav"},
                     boxes=torch.tensor([box(10, 10, 8, 8), box(50, 50, 8, 8), box(90, 90, 8, 8)]))
    result.feats = torch.arange(12, dtype=torch.float32).reshape(3, 4)
    tracks = np.array([[90, 90, 98, 98, 1, 0.9, 0, 2], [40, 40, 48, 48, 2, 0.9, 0, -1],
                       [10, 10, 18, 18, 3, 0.9, 0, 0]], np.float32)
    new = tracked_results(result, tracks, False, "cpu")
    assert new.feats.tolist() == [[8, 9, 10, 11], [0, 0, 0, 0], [0, 1, 2, 3]] and new.coasted.tolist() == [
        False, True, False]


def _reid_auto_config(tmp_path, name):
    """A copy of packaged config ``name`` with ``with_reid: True`` and ``model: auto`` (the detector's own features)."""
    cfg = tmp_path / f"reid_{name}"
    text = (Path(__import__("akkf_plugin").packaged.CONFIG_DIR) / name).read_text()
    assert "model: auto" in text
    cfg.write_text(text.replace("with_reid: False", "with_reid: True"))
    return cfg


@pytest.mark.parametrize("name", ["akkf.yaml", "botsort_tfps_coast.yaml"])
def test_reid_auto_frame_without_detections_tracks_on(tmp_path, name):
    """Ultralytics sets ``result.feats = []`` on a frame without boxes; that frame is tracked like any other."""
    cfg = _reid_auto_config(tmp_path, name)
    model = YOLO("yolo11n.yaml")  # a Detect head whose input features are captured
    for f in frames(3):
        result = model.track(f, tracker=str(cfg), persist=True, verbose=False, imgsz=320, conf=1.0)[0]
        assert len(result.boxes) == 0 and len(result.feats) == 0
    tracker = model.predictor.trackers[0]
    assert tracker.encoder is not None and tracker.frame_id == 3 and not tracker.tracked_stracks


@pytest.mark.slow
@pytest.mark.parametrize("name", ["akkf.yaml", "botsort_tfps_coast.yaml"])
def test_yolo_track_reid_auto_frames_without_detections(tmp_path, image_dir, name):
    cfg = _reid_auto_config(tmp_path, name)
    proc = subprocess.run([*_yolo(), "track", "model=yolo11n.yaml", f"source={image_dir}", f"tracker={cfg}",
                           "conf=1.0", "imgsz=160", f"project={tmp_path}", "name=run", "save=False"],
                          capture_output=True, text=True, env=_env(), cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.count("(no detections)") + proc.stderr.count("(no detections)") == 4


def test_every_tracker_map_key_names_a_config_model_track_finds(tmp_path):
    """User code (and Ultralytics' own stream test) runs ``tracker=f"{key}.yaml"`` for every key of ``TRACKER_MAP``."""
    from ultralytics.trackers.track import TRACKER_MAP

    from akkf_plugin.registry import ULTRALYTICS_TRACKERS

    video = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10, (W, H))
    for f in frames(4):
        writer.write(f)
    writer.release()
    assert set(ULTRALYTICS_TRACKERS) <= set(TRACKER_MAP)
    model = YOLO("yolo26n.yaml")
    used = {}
    for key in TRACKER_MAP:
        results = model.track(str(video), imgsz=160, tracker=f"{key}.yaml", verbose=False, conf=0.0001)
        assert len(results) == 4
        used[key] = type(model.predictor.trackers[0])
    assert {key: used[key] for key in ULTRALYTICS_TRACKERS} == {key: TRACKER_MAP[key] for key in ULTRALYTICS_TRACKERS}
