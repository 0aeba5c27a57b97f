"""``akkf.yaml``'s camera motion (``gmc_method: phase``): the swarm over a clear sky does not drag the tracks, a pan
over a textured scene moves them with it, and ``reset`` forgets the previous frame."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ultralytics")

import cv2  # noqa: E402

from akkf_plugin.runner import build_tracker, run_tracker  # noqa: E402

H, W = 256, 320


def formation(n_frames: int, rng: np.random.Generator, texture: np.ndarray | None = None, offsets=None):
    """Frames and detections of four warm 8x7 px drones flying together at (2, 0.5) px a frame; the camera at
    ``offsets[t]`` (px) over ``texture`` (a flat, noisy sky when None) moves the scene by minus that; every 5th frame
    has no detections. Returns the frames, the detections and the drones' true boxes."""
    offsets = np.zeros((n_frames, 2)) if offsets is None else np.asarray(offsets, float)
    frames, dets, truth = [], [], []
    for t in range(n_frames):
        ox, oy = offsets[t]
        if texture is None:
            img = rng.normal(60, 2, (H, W)).astype(np.float32)
        else:
            m = np.float32([[1, 0, -ox], [0, 1, -oy]])
            img = cv2.warpAffine(texture, m, (W, H), borderMode=cv2.BORDER_REFLECT) + rng.normal(0, 1, (H, W))
        boxes = []
        for k in range(4):
            x, y = 60 + 50 * k + 2.0 * t - ox, 80 + 20 * k + 0.5 * t - oy
            xi, yi = int(round(x)), int(round(y))
            img[yi: yi + 7, xi: xi + 8] += 120
            boxes.append((xi, yi, xi + 8, yi + 7, 0.9, 0))
        frames.append(cv2.cvtColor(np.clip(img, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR))
        truth.append(np.array(boxes)[:, :4])
        dets.append(np.array(boxes if t % 5 != 4 else np.zeros((0, 6))))
    return frames, dets, truth


def run(name: str, frames, dets, **overrides) -> list[np.ndarray]:
    return list(run_tracker(build_tracker(name, **overrides), dets, orig_shape=(H, W), images=frames))


def test_a_formation_over_clear_sky_does_not_drag_the_tracks():
    """The only texture is the drones: ``phase`` reads no camera motion, so its rows are those of GMC off; Ultralytics'
    sparse optical flow takes the formation's motion for the camera's and its rows differ."""
    frames, dets, _ = formation(30, np.random.default_rng(0))
    phase = run("akkf.yaml", frames, dets)
    off = run("akkf.yaml", frames, dets, gmc_method="none")
    flow = run("akkf.yaml", frames, dets, gmc_method="sparseOptFlow")
    assert all(np.array_equal(a, b) for a, b in zip(phase, off, strict=True))
    assert sum(len(a) for a in phase) >= 4 * 25  # the four drones are output
    assert not all(np.array_equal(a, b) for a, b in zip(flow, off, strict=True))


def test_a_shaking_camera_over_a_textured_scene_moves_the_tracks_with_it():
    """The camera shakes by up to 4 px a frame over a textured scene: at the frames without detections the coasted
    boxes (``det_idx`` -1) of ``phase`` are on the drones, within 1.5 px (the boxes are whole pixels); with GMC off
    they are a shake away, more than 3 px."""
    texture = cv2.GaussianBlur(np.random.default_rng(1).normal(100, 40, (H, W)).astype(np.float32), (0, 0), 3)
    shake = np.random.default_rng(4).uniform(-4, 4, (20, 2))
    frames, dets, truth = formation(20, np.random.default_rng(2), texture, shake)
    phase = run("akkf.yaml", frames, dets)
    off = run("akkf.yaml", frames, dets, gmc_method="none")
    for k in (9, 14, 19):  # frames without detections: the coasted predictions
        for rows, near in ((phase[k], True), (off[k], False)):
            assert len(rows) == 4 and (rows[:, 7] == -1).all()
            err = np.abs(rows[np.argsort(rows[:, 0]), :4] - truth[k][np.argsort(truth[k][:, 0])]).max()
            assert err < 1.5 if near else err > 3.0


class ShiftAt:
    """A stand-in for the camera-motion estimate: ``shift`` at frame ``frame`` (1-based), no motion on the others."""

    def __init__(self, frame, shift):
        self.frame, self.shift, self.frames = frame, shift, 0

    def __call__(self, gray):
        self.frames += 1
        return self.shift if self.frames == self.frame else (0.0, 0.0)

    def reset(self):
        self.frames = 0


@pytest.mark.parametrize("shift", [(3.0, 0.0), (0.0, -2.0), (1.5, 2.5)])
def test_the_estimate_moves_the_tracks_by_exactly_it_also_along_one_axis(shift):
    """The tracker applies the estimate as a translation of every state: a shift read at the missed 5th frame puts
    its coasted boxes at those of GMC off plus the shift; with no motion on the other frames they are the same."""
    frames, dets, _ = formation(5, np.random.default_rng(5))
    moved = build_tracker("akkf.yaml")
    moved.camera_motion = ShiftAt(5, shift)
    got = list(run_tracker(moved, dets, orig_shape=(H, W), images=frames))
    off = run("akkf.yaml", frames, dets, gmc_method="none")
    assert all(np.array_equal(a, b) for a, b in zip(got[:4], off[:4], strict=True))
    a, b = (rows[np.argsort(rows[:, 4])] for rows in (got[4], off[4]))
    assert len(a) == len(b) == 4 and (a[:, 7] == -1).all()
    np.testing.assert_allclose(a[:, :4] - b[:, :4], np.tile(shift, 2)[None].repeat(4, 0), atol=1e-3)


def test_reset_forgets_the_previous_frame():
    frames, dets, _ = formation(3, np.random.default_rng(3))
    tracker = build_tracker("akkf.yaml")
    assert tracker.gmc.method is None and tracker.args.gmc_method == "phase"  # Ultralytics' GMC runs none
    list(run_tracker(tracker, dets, orig_shape=(H, W), images=frames))
    assert tracker.camera_motion._prev is not None
    tracker.reset()
    assert tracker.camera_motion._prev is None and tracker.frame_id == 0
