"""Thermal swarm videos rendered from layouts (``akkf scenes --video``), through ``akkf eval``; ``akkf calibrate``."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from akkf_plugin.cli import main
from akkf_plugin.detectors.thermal import ThermalDetector
from akkf_plugin.detectors.thermal.presets import detector_config, preset_names
from akkf_plugin.eval.render import VideoModel, render_frames, write_video_sequence
from akkf_plugin.eval.video import find_labelled_videos, read_frames

LAYOUTS = Path(__file__).resolve().parents[2] / "shared" / "data" / "multiuav_layouts"
W, H = 320, 256


def layout(n_frames: int = 30, seed: int = 0) -> np.ndarray:
    """A hand-made layout: a 6-drone formation sharing one velocity and two drones crossing it, boxes 6-14 px."""
    rng = np.random.default_rng(seed)
    rows = []
    start = np.array([(60 + 30 * (k % 3), 60 + 28 * (k // 3)) for k in range(6)], float)
    size = rng.uniform(6, 14, (8, 2))
    for t in range(n_frames):
        centres = list(start + (2.0 * t, 0.5 * t)) + [(40 + 6 * t, 200 - 4 * t), (280 - 5 * t, 40 + 4 * t)]
        for k, (cx, cy) in enumerate(centres):
            w, h = size[k]
            rows.append((t + 1, k + 1, cx - w / 2, cy - h / 2, w, h, 1, 1, 1))
    return np.array(rows, float)


def test_render_is_seeded_16_bit_and_follows_the_boxes():
    gt = layout(3)
    model = VideoModel(background="clouds", pan=(0.7, 0.2), jitter=0.3)
    a = list(render_frames(gt, 3, W, H, model, np.random.default_rng([1, 0, 2])))
    b = list(render_frames(gt, 3, W, H, model, np.random.default_rng([1, 0, 2])))
    c = list(render_frames(gt, 3, W, H, model, np.random.default_rng([2, 0, 2])))
    assert a[0].dtype == np.uint16 and a[0].shape == (H, W)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True)) and not np.array_equal(a[1], c[1])
    # each drone is warmer than the sky around it, the sky between them is not
    f = a[2].astype(float)
    for _, _, x, y, w, h, *_ in gt[gt[:, 0] == 3]:
        cx, cy = int(x + w / 2), int(y + h / 2)
        assert f[cy, cx] > np.median(f[max(cy - 20, 0):cy + 20, max(cx - 20, 0):cx + 20])
    with pytest.raises(ValueError, match="background"):
        VideoModel(background="fog")
    with pytest.raises(ValueError, match="8-bit"):
        write_video_sequence("unused", gt, 3, W, H, model, np.random.default_rng(0), video="mp4")


def test_the_camera_moves_the_drones_and_the_ground_truth_with_the_scene(tmp_path):
    """A drone that hovers in the layout, seen by a camera panning 3 px a frame to the right: in the frames and in
    gt.txt it moves 3 px a frame to the left, as the background does; a box partly out of view is clipped, and the
    row goes when its centre leaves the frame."""
    model = VideoModel(background="sky", pan=(3.0, 0.0), jitter=0.0, contrast=(30, 30))
    hover = np.array([[t, 1, 20.0, 100.0, 8.0, 6.0, 1, 1, 1] for t in range(1, 11)])
    frames = list(render_frames(hover, 10, W, H, model, np.random.default_rng(0)))
    peaks = [np.unravel_index(np.argmax(cv2.GaussianBlur(f.astype(np.float32), (0, 0), 1.5)), f.shape)[1]
             for f in frames]
    assert np.allclose(np.diff(peaks[:7]), -3, atol=1)  # while in view
    write_video_sequence(tmp_path / "pan", hover, 10, W, H, model, np.random.default_rng(0))
    gt = np.loadtxt(tmp_path / "pan" / "gt" / "gt.txt", delimiter=",", ndmin=2)
    assert gt[:, 0].tolist() == list(range(1, 10))  # its centre, 24 - 3 (t - 1), is left of the frame from t = 10
    np.testing.assert_allclose(gt[:7, 2], 20 - 3 * np.arange(7))  # x moves with the scene
    np.testing.assert_allclose(gt[:, 2] + gt[:, 4], 28 - 3 * np.arange(9))  # the right edge too
    assert gt[7, 2] == 0 and gt[7, 4] == pytest.approx(28 - 21)  # then clipped at the frame's left edge


def test_a_16_bit_rendered_sequence_through_akkf_eval(tmp_path):
    """16-bit PNG frames of a formation and two crossings, sky with fixed-pattern noise, the camera panning and
    shaking: ``akkf eval`` runs the thermal detector on them and tracks the drones (TrackEval against the layout)."""
    model = VideoModel(background="sky", pan=(0.6, 0.1), jitter=0.2, contrast=(15, 40))
    write_video_sequence(tmp_path / "data" / "swarm16", layout(40), 40, W, H, model, np.random.default_rng(3))
    assert find_labelled_videos(tmp_path / "data")[0].name == "swarm16"
    frame = next(read_frames(tmp_path / "data" / "swarm16"))
    assert frame.dtype == np.uint16 and frame.ndim == 2  # read unchanged
    out = tmp_path / "eval"
    assert main(["eval", str(tmp_path / "data"), "--trackers", "akkf.yaml", "--workers", "1", "--no-progress",
                 "--out", str(out)]) == 0
    r = json.loads((out / "results.json").read_text())["akkf.yaml"]
    assert r["frames"] == 40
    assert r["HOTA0"] > 0.7 and r["MOTA"] > 0.4  # the drones are found and kept (82.1 and 51.6 when written)


def small_labelled_set(root: Path, extent: float, n_seq: int = 2, n_frames: int = 25) -> None:
    """Labelled 8-bit sequences whose warm blobs span ``extent`` times their label box."""
    model = VideoModel(extent=extent, contrast=(25, 40), bit_depth=8)
    for i in range(n_seq):
        write_video_sequence(root / f"seq{i}", layout(n_frames, seed=i), n_frames, W, H, model,
                             np.random.default_rng([7, i]))


def test_akkf_calibrate_recovers_a_known_box_scale(tmp_path, capsys):
    """Blobs rendered at half their labels' extent: the fitted calibration doubles the blob boxes (label / blob side
    about 2) and its boxes match the labels; ``--detector-args FILE`` and ``from_config`` read the file it writes."""
    small_labelled_set(tmp_path / "data", extent=0.5)
    cal = tmp_path / "cal.json"
    assert main(["calibrate", str(tmp_path / "data"), "--out", str(cal), "--workers", "1"]) == 0
    saved = json.loads(cal.read_text())
    about, args = saved["about"], saved["args"]
    assert about["pairs"] >= 200
    assert about["median_label_over_blob"] == pytest.approx([2.0, 2.0], rel=0.2)
    assert about["median_label_over_box"] == pytest.approx([1.0, 1.0], abs=0.1)
    # the same blobs, calibrated by the default (svanstrom) or the identity, are off the labels
    det = ThermalDetector.from_config(cal)
    assert {k: getattr(det.params, k) for k in args} == args
    assert detector_config(str(cal)) == args == detector_config(saved)
    for t, frame in enumerate(read_frames(tmp_path / "data" / "seq0"), 1):  # noqa: B007 (t: the last frame)
        out = det(frame, conf=0.5)
    g = layout(25)[layout(25)[:, 0] == t]
    wide = out[:, 2] - out[:, 0]
    assert np.median(wide) == pytest.approx(np.median(g[:, 4]), rel=0.15)
    assert "written to" in capsys.readouterr().out


def test_detector_configs_presets_and_errors(tmp_path):
    assert "svanstrom_ir" in preset_names()
    svan = ThermalDetector.from_config("svanstrom_ir")
    assert (svan.params.a_w, svan.params.b_w) == (1.0178, 9.0582)
    assert ThermalDetector.from_config("svanstrom_ir", b_w=0.0).params.b_w == 0.0
    with pytest.raises(ValueError, match="neither a JSON object, a preset"):
        detector_config("no_such_preset")
    bad = tmp_path / "bad.json"
    bad.write_text("{oops")
    with pytest.raises(ValueError, match="not valid JSON"):
        detector_config(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(ValueError, match="JSON object"):
        detector_config(bad)


def test_akkf_calibrate_errors_are_one_line(tmp_path, capsys):
    assert main(["calibrate", str(tmp_path / "missing"), "--out", str(tmp_path / "c.json")]) == 2
    assert "data folder not found" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["calibrate", str(tmp_path / "empty"), "--out", str(tmp_path / "c.json")]) == 2
    assert "no labelled videos" in capsys.readouterr().err


@pytest.mark.skipif(not (LAYOUTS / "val").is_dir(), reason=f"multiuav_layouts not found at {LAYOUTS}")
def test_akkf_scenes_video_renders_real_dense_layouts(tmp_path, capsys):
    """``akkf scenes --video --layouts``: a real layout of 30+ drones a frame as 16-bit PNGs with its boxes."""
    assert main(["scenes", str(tmp_path), "--video", "png", "--layouts", str(LAYOUTS), "--split", "val",
                 "--n-scenes", "1", "--frames", "3", "--min-targets", "30", "--background", "sky"]) == 0
    (seq,) = find_labelled_videos(tmp_path)
    gt = np.loadtxt(seq / "gt" / "gt.txt", delimiter=",", ndmin=2)
    assert set(gt[:, 0]) == {1, 2, 3} and (gt[:, 0] == 1).sum() >= 30
    img = cv2.imread(str(seq / "img1" / "000001.png"), cv2.IMREAD_UNCHANGED)
    assert img.dtype == np.uint16 and img.shape == (512, 640)
    meta = json.loads((seq / "scene.json").read_text())
    assert meta["source"] == "multiuav_layouts" and meta["render"]["bit_depth"] == 16
    assert "wrote 1 thermal video sequences" in capsys.readouterr().out


def test_fit_overlap_recovers_a_known_scale_and_overlaps_more_than_least_squares():
    """Labels twice the blob: the overlap fit finds a = 2, b = 0. With a tenth of the blobs merged with a neighbour
    (three times too wide) it still does, and overlaps the labels more than least squares on the same pairs."""
    from akkf_plugin.detectors.thermal import fit_box_calibration
    from akkf_plugin.eval.calibrate import fit_overlap

    rng = np.random.default_rng(0)
    true = rng.uniform(3, 12, (2000, 2))
    centre = rng.uniform(50, 200, (2000, 2))
    label = np.column_stack([centre - true, centre + true])  # sides 2 * true
    exact = fit_overlap(np.column_stack([centre - true / 2, centre + true / 2]), label)
    assert (exact.a_w, exact.b_w, exact.a_h, exact.b_h) == pytest.approx((2.0, 0.0, 2.0, 0.0), abs=0.03)
    blob_wh = true * np.where(rng.random((2000, 1)) < 0.1, 3.0, 1.0)
    blob = np.column_stack([centre - blob_wh / 2, centre + blob_wh / 2])
    robust = fit_overlap(blob, label)
    assert (robust.a_w, robust.b_w) == pytest.approx((2.0, 0.0), abs=0.1)

    def overlap(cal):
        side = cal(blob)[:, 2:] - cal(blob)[:, :2]
        return np.mean(np.minimum(side, 2 * true) / np.maximum(side, 2 * true))

    assert overlap(robust) > overlap(fit_box_calibration(blob, label)) + 0.05
