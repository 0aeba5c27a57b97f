"""Swarms flying in formation: camera motion the targets cannot drag, and every drone kept through ``akkf track``.

Issue 27: over clear sky a formation of bright drones was all the phase correlation saw, so the camera-motion estimate
was the formation's velocity and the registered background and dwell took the drones for static scene; and on a
noisy sky the components grew on the positive top-hat of the noise into one frame-wide component with the drones in
it. The clips here are small (60 frames) so each test takes seconds.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from akkf_plugin.cli import main
from akkf_plugin.detectors.thermal import ThermalDetector
from akkf_plugin.detectors.thermal.motion import translate

H, W = 512, 640


def formation(n: int) -> np.ndarray:
    """(n, 2) start centres of a formation: the issue's diagonal line of 4, or a 5-wide grid of 20."""
    if n <= 4:
        return np.array([(100 + 100 * k, 150 + 40 * k) for k in range(n)], float)
    return np.array([(60 + 100 * (k % 5), 60 + 90 * (k // 5) + 10 * (k % 5)) for k in range(n)], float)


def write_formation_clip(path, n: int, frames: int = 60, velocity=(2, 0)) -> np.ndarray:
    """The issue's clip: 9 px discs about 40 noise sigmas above a flat sky, one velocity, static camera (mp4v)."""
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30, (W, H))
    rng = np.random.default_rng(0)
    start = formation(n)
    centres = np.array([start + np.multiply(velocity, t) for t in range(frames)])
    for t in range(frames):
        f = rng.normal(60, 4, (H, W)).clip(0, 255).astype(np.uint8)
        for x, y in centres[t]:
            cv2.circle(f, (int(x), int(y)), 4, 230, -1)
        w.write(cv2.cvtColor(f, cv2.COLOR_GRAY2BGR))
    w.release()
    return centres


@pytest.mark.parametrize("n", [4, 20])
def test_formation_clip_through_akkf_track_keeps_every_drone_with_one_id(n, tmp_path):
    """``akkf track --source clip.mp4`` as a user runs it: >= 95% of drone-frames after frame 5, one id per drone."""
    centres = write_formation_clip(tmp_path / "clip.mp4", n)
    assert main(["track", "--source", str(tmp_path / "clip.mp4"), "--out", str(tmp_path / "out"), "--no-video",
                 "--no-progress"]) == 0
    rows = np.loadtxt(tmp_path / "out" / "clip.txt", delimiter=",", ndmin=2)
    found, ids = 0, [set() for _ in range(n)]
    for t in range(5, len(centres)):
        r = rows[rows[:, 0] == t + 1]
        c = r[:, 2:4] + r[:, 4:6] / 2
        for k, p in enumerate(centres[t]):
            d = np.hypot(*(c - p).T) if len(c) else np.array([np.inf])
            if d.min() < 6:
                found += 1
                ids[k].add(int(r[d.argmin(), 1]))
    assert found >= 0.95 * n * (len(centres) - 5)
    assert all(len(s) == 1 for s in ids)  # one id per drone...
    assert len(set.union(*ids)) == n  # ...and no id on two drones


def sky_frames(n: int, frames: int, rng, velocity=(2.0, 0.0)):
    """Frames of a textureless sky (temporal noise only), a formation of ``n`` 8x6 warm blobs, static camera."""
    start = formation(n)
    for t in range(frames):
        f = rng.normal(60, 2, (H, W)).astype(np.float32)
        for x, y in start + np.multiply(velocity, t):
            f[int(y) - 3:int(y) + 3, int(x) - 4:int(x) + 4] += 50
        yield t, start + np.multiply(velocity, t), f.clip(0, 255).astype(np.uint8)


def test_formation_over_textureless_sky_gives_no_camera_motion():
    """Static camera, featureless sky: the shift is 0 (not the formation's 2 px a frame) and the drones keep scoring;
    without the target mask the same estimator takes the formation's velocity for the camera's."""
    masked, unmasked = ThermalDetector(), ThermalDetector.from_kwargs(motion_mask=False, motion_significance=0)
    shifts, unmasked_shifts, dwell = [], [], []
    for t, _centres, frame in sky_frames(6, 40, np.random.default_rng(4)):
        c = masked.candidates(frame)
        unmasked.candidates(frame)
        shifts.append(masked.last_shift)
        unmasked_shifts.append(unmasked.last_shift)
        if t >= 5:
            assert len(c["xyxy"]) == 6, t
            conf = masked.confidence(c["snr"], c["z"], c["dwell"])
            assert conf.min() > 0.9, t
            dwell.append(c["dwell"].max())
    assert np.abs(shifts).max() < 0.05
    assert not masked.motion.reliable  # nothing to correlate: taken as no motion
    assert np.mean(unmasked_shifts[1:], axis=0) == pytest.approx((2.0, 0.0), abs=0.2)
    assert max(dwell) < 8  # the drones' cores leave their pixels: no dwell builds up


def textured_world(rng, shape=(H + 80, W + 80)) -> np.ndarray:
    """Ground and cloud texture: smoothed noise at two scales plus a sky gradient (normalised grey levels)."""
    fine = cv2.GaussianBlur(rng.normal(0, 25, shape).astype(np.float32), (0, 0), 2.0)
    coarse = cv2.GaussianBlur(rng.normal(0, 60, shape).astype(np.float32), (0, 0), 8.0)
    return 100 + fine + coarse + 0.05 * np.arange(shape[0], dtype=np.float32)[:, None]


@pytest.mark.parametrize("pan", [(0.7, -0.3), (-1.6, 0.45)])
def test_real_pan_over_texture_registers_within_a_fifth_of_a_pixel_under_a_formation(pan):
    """A sub-pixel camera pan over textured ground, a bright 10-drone formation flying its own way: every frame's
    measured shift is within 0.2 px of the pan, not dragged towards the formation's (2, 1) px a frame."""
    rng = np.random.default_rng(9)
    world = textured_world(rng)
    det = ThermalDetector()
    start = formation(20)[::2]
    errors = []
    for t in range(12):
        view = translate(world, pan[0] * t, pan[1] * t)[40:40 + H, 40:40 + W].copy()
        view += rng.normal(0, 1.5, view.shape).astype(np.float32)
        for x, y in start + np.multiply((2.0, 1.0), t):
            view[int(y) - 3:int(y) + 3, int(x) - 4:int(x) + 4] += 120
        det(view.clip(0, 255).astype(np.uint8))
        if t:
            errors.append(np.subtract(det.last_shift, pan))
            assert det.motion.reliable, t
    assert np.abs(errors).max() < 0.2
