"""A seeded synthetic thermal swarm clip with ground truth, for the demo, the tests and the hot-spot benchmark.

Small warm targets (soft ellipses 8-14 px wide, like tiny UAVs in 640x512 TIR frames) fly on straight paths with a
slight wobble; pairs of them cross, one is hidden for a few frames, the background has a vertical gradient, slow
"cloud" structure, warm ground clutter, transient sparkles (one-frame hot spots), sensor noise and camera jitter.

Ground truth follows the MOT convention: rows ``frame, id, x, y, w, h, 1, 1, 1`` with 1-based frames and top-left
``(x, y)`` in pixels; a target has a row only in frames where it is visible and entirely inside the image.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

__all__ = ("SyntheticClip", "make_swarm_clip")


@dataclass(frozen=True)
class SyntheticClip:
    """A generated clip.

    Attributes:
        frames: (T, H, W, 3) uint8 BGR frames (grey: the three channels are equal).
        gt: (K, 9) float64 MOT rows ``frame, id, x, y, w, h, 1, 1, 1`` (1-based frames, top-left boxes).
        fps: Frame rate to write the clip with.
    """

    frames: np.ndarray
    gt: np.ndarray
    fps: float = 30.0

    def __len__(self) -> int:
        return len(self.frames)

    def gt_in_frame(self, frame: int) -> np.ndarray:
        """Ground-truth rows (k, 9) of one 1-based frame."""
        return self.gt[self.gt[:, 0] == frame]

    def write_video(self, path: str | Path) -> Path:
        """Write the frames as an MP4 (``mp4v``) video; returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        h, w = self.frames.shape[1:3]
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (w, h))
        if not writer.isOpened():
            raise OSError(f"OpenCV cannot write the video {path}")
        for frame in self.frames:
            writer.write(frame)
        writer.release()
        return path

    def write_images(self, folder: str | Path, ext: str = ".png") -> Path:
        """Write the frames as ``000001.png, 000002.png, ...`` (lossless) into ``folder``; returns the folder."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for i, frame in enumerate(self.frames, 1):
            cv2.imwrite(str(folder / f"{i:06d}{ext}"), frame)
        return folder

    def write_gt(self, path: str | Path) -> Path:
        """Write the ground truth as a MOT text file (comma separated); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fmt = ["%d", "%d", "%.2f", "%.2f", "%.2f", "%.2f", "%d", "%d", "%d"]
        np.savetxt(path, self.gt, fmt=fmt, delimiter=",")
        return path


def _background(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """(h, w) float32 sky-and-ground background: gradient, blurred 'clouds', a warm ground band with structures."""
    y = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None]
    bg = 70.0 + 25.0 * y + np.zeros((1, w), np.float32)
    clouds = cv2.GaussianBlur(rng.normal(0.0, 1.0, (h, w)).astype(np.float32), (0, 0), 25)
    bg += 18.0 * clouds / (clouds.std() + 1e-6)
    ground = int(h * 0.88)
    bg[ground:] += 30.0
    for _ in range(4):  # buildings: large warm rectangles, suppressed by the detector's background model
        x0 = int(rng.integers(0, w - 60))
        bw, bh = int(rng.integers(30, 60)), int(rng.integers(25, 45))
        bg[max(ground - bh, 0) : ground, x0 : x0 + bw] += 20.0
    return bg


def _draw_ellipse(img: np.ndarray, cx: float, cy: float, w: float, h: float, amp: float, edge: float = 0.35) -> None:
    """Add a soft ellipse (plateau ``amp``, fading to 0 at the box edge over ``edge`` of the radius) in place."""
    x0, x1 = int(np.floor(cx - w / 2)), int(np.ceil(cx + w / 2)) + 1
    y0, y1 = int(np.floor(cy - h / 2)), int(np.ceil(cy + h / 2)) + 1
    x0c, x1c, y0c, y1c = max(x0, 0), min(x1, img.shape[1]), max(y0, 0), min(y1, img.shape[0])
    if x0c >= x1c or y0c >= y1c:
        return
    yy, xx = np.mgrid[y0c:y1c, x0c:x1c].astype(np.float32)
    # pixel centres at +0.5; r = 1 on the ellipse inscribed in the box
    r = np.sqrt(((xx + 0.5 - cx) / (w / 2)) ** 2 + ((yy + 0.5 - cy) / (h / 2)) ** 2)
    img[y0c:y1c, x0c:x1c] += amp * np.clip((1.0 - r) / edge, 0.0, 1.0)


def _trajectories(rng: np.random.Generator, n_targets: int, n_frames: int, h: int, w: int) -> list[dict]:
    """Per target: centre track (T, 2), size track (T, 2), contrast; pairs share a crossing point."""
    t = np.arange(n_frames, dtype=np.float64)
    targets = []
    for k in range(n_targets):
        if k % 2 == 0:  # a new crossing point for this pair
            cross = np.array([rng.uniform(0.35, 0.65) * w, rng.uniform(0.3, 0.6) * h])
            t_cross = rng.uniform(0.35, 0.65) * n_frames
            heading = rng.uniform(0, 2 * np.pi)
        else:  # the partner crosses at 60-120 degrees
            heading += rng.uniform(np.pi / 3, 2 * np.pi / 3) * rng.choice([-1, 1])
        speed = rng.uniform(1.2, 2.6)
        vel = speed * np.array([np.cos(heading), np.sin(heading)])
        wobble = rng.uniform(1.0, 4.0) * np.sin(2 * np.pi * t / rng.uniform(40, 90) + rng.uniform(0, 6.3))
        normal = np.array([-vel[1], vel[0]]) / speed
        centre = cross + (t - t_cross)[:, None] * vel + wobble[:, None] * normal
        w0 = rng.uniform(8.0, 14.0)
        size_w = np.clip(w0 + 1.5 * np.sin(2 * np.pi * t / rng.uniform(60, 120)), 8.0, 14.0)
        size_h = size_w * rng.uniform(0.75, 0.95)
        contrast = rng.uniform(30.0, 55.0) if k != n_targets - 1 else 18.0  # the last one is dim
        targets.append({"centre": centre, "size": np.stack([size_w, size_h], 1), "contrast": contrast})
    return targets


def make_swarm_clip(
    n_frames: int = 90,
    n_targets: int = 6,
    size: tuple[int, int] = (512, 640),
    seed: int = 0,
    noise: float = 3.0,
    jitter: int = 2,
    sparkles: float = 1.0,
    occlusion: int = 4,
) -> SyntheticClip:
    """Generate a seeded thermal swarm clip with ground truth.

    Args:
        n_frames: Number of frames T.
        n_targets: Number of targets (pairs of them cross; the last one has low contrast).
        size: Frame (height, width) in pixels.
        seed: Seed of every random draw; the same arguments give the same clip.
        noise: Standard deviation of the per-frame Gaussian sensor noise (grey levels).
        jitter: Largest camera shake in pixels (a bounded random walk of the whole image, targets included).
        sparkles: Mean number of one-frame small hot spots per frame (clutter that is no target).
        occlusion: Target 1 is invisible for this many frames in the middle of the clip (0: never).

    Returns:
        The clip: (T, H, W, 3) uint8 BGR frames and (K, 9) MOT ground-truth rows (IDs 1..n_targets).
    """
    rng = np.random.default_rng(seed)
    h, w = size
    pad = jitter + 1
    bg = _background(rng, h + 2 * pad, w + 2 * pad)
    targets = _trajectories(rng, n_targets, n_frames, h, w)
    occ_start = n_frames // 2 - occlusion // 2
    hidden = set(range(occ_start, occ_start + occlusion))
    offset = np.zeros(2, int)
    frames = np.empty((n_frames, h, w, 3), np.uint8)
    gt = []
    for f in range(n_frames):
        offset = np.clip(offset + rng.integers(-1, 2, 2), -jitter, jitter)  # camera shake (dx, dy)
        dx, dy = int(offset[0]), int(offset[1])
        img = bg[pad + dy : pad + dy + h, pad + dx : pad + dx + w].copy()
        for _ in range(rng.poisson(sparkles)):
            _draw_ellipse(img, rng.uniform(0, w), rng.uniform(0, h * 0.85), *rng.uniform(3, 6, 2), rng.uniform(20, 45))
        for tid, tg in enumerate(targets, 1):
            if tid == 1 and f in hidden:
                continue
            cx, cy = tg["centre"][f] - (dx, dy)  # the camera moves by +offset, the scene by -offset
            bw, bh = tg["size"][f]
            _draw_ellipse(img, cx, cy, bw, bh, tg["contrast"] * rng.uniform(0.9, 1.1))
            x, y = cx - bw / 2, cy - bh / 2
            if x >= 0 and y >= 0 and x + bw <= w and y + bh <= h:
                gt.append((f + 1, tid, x, y, bw, bh, 1, 1, 1))
        img += rng.normal(0.0, noise, img.shape).astype(np.float32)
        gray = np.clip(img, 0, 255).astype(np.uint8)
        frames[f] = gray[..., None]
    return SyntheticClip(frames=frames, gt=np.asarray(gt, np.float64).reshape(-1, 9))
