"""Thermal swarm videos rendered from real trajectories, with ground truth: the pipeline on pixels at swarm scale.

Every swarm scene of :mod:`.scenes` starts from simulated detections; these render the frames instead, so the whole
pipeline (thermal detector + tracker) runs on them as on a camera's video. The layouts are real: the dense
multi-UAV layouts of ``multiuav_layouts`` (track states of 79 MultiUAV videos, up to 53 drones a frame) or the scenes
that :func:`.scenes.build_scene` assembles from Anti-UAV410 trajectories (crossings, formations sharing one
velocity). What is invented is the radiance, one :class:`VideoModel`:

- background (``background``): ``sky``, a featureless sky (a vertical gradient); ``clouds``, that sky with warm
  clouds drifting ``cloud_drift`` px a frame; ``horizon``, sky over warm, textured ground with a wavy horizon and
  static warm clutter spots the size of a drone;
- the camera: a pan of ``pan`` px a frame plus ``jitter`` px of random shake per frame; the whole scene, background and
  drones, moves by minus that offset in the image (the layout is where the drones were in the image of its own
  camera; this camera's motion is added to it), the ground truth with it, its boxes clipped to the frame and those
  whose centre leaves it dropped;
- the sensor: fixed-pattern noise (``fpn``: per-pixel offsets and column stripes, fixed to the sensor) and temporal
  noise (``noise`` grey levels a frame);
- each drone a warm Gaussian blob whose extent follows its labelled box (``extent``: the blob's footprint above 40% of
  its peak, the thermal detector's ``box_level``, spans ``extent`` times the box each way), its peak contrast drawn
  per drone log-uniformly from ``contrast`` temporal-noise sigmas: down to near the noise.

Frames are 16-bit (``bit_depth`` 16: ``base + gain * level`` counts, as a radiometric camera writes) or 8-bit grey,
written as ``<seq>/img1/000001.png`` (both) or ``<seq>/<seq>.mp4`` (8-bit), with ``gt/gt.txt`` (the layout's boxes in
frame), ``seqinfo.ini`` and ``scene.json`` (sources, model, seed). Sequence ``i`` renders from
``numpy.random.default_rng([seed, i, 2])``: the same arguments give the same frames. ``akkf eval``, ``ablate`` and
``tune`` read the folder as labelled videos (:mod:`.video`: the detector runs on the frames).
"""

from __future__ import annotations

import configparser
import json
import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import cv2
import numpy as np

__all__ = ("BACKGROUNDS", "VideoModel", "camera_offsets", "camera_view", "generate_video_scenes", "layout_sequences",
           "render_frames", "video_model", "write_video_sequence")


@dataclass(frozen=True)
class VideoModel:
    """How a layout is rendered (grey levels: the sky is about 60 of a 0-255 span; see the module docstring)."""

    background: str = "sky"  # sky, clouds or horizon
    pan: tuple[float, float] = (0.0, 0.0)  # camera pan (px a frame)
    jitter: float = 0.0  # camera shake: random offset (px, standard deviation) about the pan path, every frame
    noise: float = 1.5  # temporal noise sigma
    fpn: float = 0.8  # fixed-pattern noise sigma (per pixel; column stripes of half that)
    contrast: tuple[float, float] = (4.0, 40.0)  # per-drone peak contrast range (temporal-noise sigmas, log-uniform)
    extent: float = 1.0  # blob footprint above 40 % of its peak / labelled box side
    cloud_drift: tuple[float, float] = (0.25, 0.05)  # clouds' own motion (px a frame, on top of the pan)
    bit_depth: int = 16  # 16 or 8
    base: float = 7000.0  # 16-bit counts of grey level 0
    gain: float = 16.0  # 16-bit counts per grey level

    def __post_init__(self) -> None:
        if self.background not in ("sky", "clouds", "horizon"):
            raise ValueError(f"background must be sky, clouds or horizon, got {self.background!r}")
        if self.bit_depth not in (8, 16):
            raise ValueError(f"bit_depth must be 8 or 16, got {self.bit_depth}")
        if not 0 < self.contrast[0] <= self.contrast[1] or self.extent <= 0 or self.noise <= 0:
            raise ValueError(f"need 0 < contrast[0] <= contrast[1], extent > 0 and noise > 0; got {self.contrast}, "
                             f"{self.extent}, {self.noise}")
        if self.jitter < 0 or self.fpn < 0:
            raise ValueError(f"need jitter >= 0 and fpn >= 0, got {self.jitter}, {self.fpn}")


OPTICS_BLUR = 1.2  # px: the scene's point spread (the sensor's noise is added after it, unblurred)

# the named backgrounds of ``akkf scenes --video --background``
BACKGROUNDS = {
    "sky": VideoModel(),
    "clouds-pan": VideoModel(background="clouds", pan=(0.8, 0.15), jitter=0.3),
    "horizon-pan": VideoModel(background="horizon", pan=(0.6, 0.0), jitter=0.25),
}


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], sigma: float) -> np.ndarray:
    """Zero-mean, unit-variance Gaussian-smoothed noise of correlation length ``sigma`` px."""
    a = cv2.GaussianBlur(rng.normal(0, 1, shape).astype(np.float32), (0, 0), sigma)
    return (a - a.mean()) / max(float(a.std()), 1e-6)


def _world(rng: np.random.Generator, model: VideoModel, shape: tuple[int, int], height: int) -> np.ndarray:
    """The static scene (grey levels), larger than the view; rows map to the view's rows at zero tilt."""
    h, w = shape
    y = np.arange(h, dtype=np.float32)[:, None]
    world = np.broadcast_to(52 + 14 * y / height, shape).astype(np.float32).copy()  # sky: warmer towards the horizon
    if model.background == "horizon":
        x = np.arange(w, dtype=np.float32)[None, :]
        line = 0.68 * height + 10 * np.sin(x / 57.0) + 6 * np.sin(x / 23.0 + 1.0)
        ground = (y > line).astype(np.float32)
        ground = cv2.GaussianBlur(ground, (0, 0), 1.0)
        texture = 8 * _smooth_noise(rng, shape, 1.5) + 10 * _smooth_noise(rng, shape, 6.0)
        world += ground * (35 + texture)
        for _ in range(max(1, w * h // 20000)):  # static warm clutter spots, drone-sized, on and above the ground
            cx, cy = rng.uniform(0, w), rng.uniform(0.6 * height, h)
            s = rng.uniform(1.5, 4.0)
            _add_blob(world, cx, cy, s, s * rng.uniform(0.6, 1.2), rng.uniform(15, 40))
    # the optics' blur: the scene holds no detail finer than the lens passes, so moving it by a fraction of a pixel
    # (bilinear, :func:`_view`) does not change its texture from frame to frame
    return cv2.GaussianBlur(world, (0, 0), OPTICS_BLUR)


def _clouds(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """A layer of warm clouds (grey levels above the sky): soft-thresholded large-scale noise."""
    field = 0.7 * _smooth_noise(rng, shape, 24.0) + 0.3 * _smooth_noise(rng, shape, 6.0)
    return cv2.GaussianBlur(18 * np.clip(field - 0.3, 0, None).astype(np.float32), (0, 0), OPTICS_BLUR)


def _view(world: np.ndarray, ox: float, oy: float, height: int, width: int) -> np.ndarray:
    """``world`` seen from offset (ox, oy): ``view(x, y) = world(x + ox, y + oy)``, bilinear."""
    from ..detectors.thermal.motion import translate

    ix, iy = math.floor(ox), math.floor(oy)
    crop = world[iy: iy + height + 1, ix: ix + width + 1]
    return translate(crop, -(ox - ix), -(oy - iy))[:height, :width]


def _add_blob(frame: np.ndarray, cx: float, cy: float, sx: float, sy: float, amp: float) -> None:
    """Add ``amp * exp(-((x - cx)^2 / 2 sx^2 + (y - cy)^2 / 2 sy^2))`` at pixel centres (x + 0.5, y + 0.5)."""
    h, w = frame.shape
    rx, ry = 3 * sx + 1, 3 * sy + 1
    x0, x1 = max(int(cx - rx), 0), min(int(cx + rx) + 1, w)
    y0, y1 = max(int(cy - ry), 0), min(int(cy + ry) + 1, h)
    if x0 >= x1 or y0 >= y1:
        return
    gx = np.exp(-0.5 * ((np.arange(x0, x1) + 0.5 - cx) / sx) ** 2)
    gy = np.exp(-0.5 * ((np.arange(y0, y1) + 0.5 - cy) / sy) ** 2)
    frame[y0:y1, x0:x1] += (amp * np.outer(gy, gx)).astype(np.float32)


# a Gaussian is above 40 % of its peak within +-sqrt(2 ln 2.5) sigma: that span is the blob's extent
_SPAN = 2 * math.sqrt(2 * math.log(2.5))


def camera_offsets(model: VideoModel, n_frames: int, rng: np.random.Generator) -> np.ndarray:
    """(n_frames, 2) camera offset of each frame (px): ``pan * t`` plus the shake (drawn from ``rng`` if ``jitter``)."""
    offsets = np.asarray(model.pan, float) * np.arange(n_frames)[:, None]
    if model.jitter:
        offsets = offsets + rng.normal(0, model.jitter, (n_frames, 2))
    return offsets


def camera_view(gt: np.ndarray, offsets: np.ndarray, width: int | None = None, height: int | None = None) -> np.ndarray:
    """The layout rows ``frame, id, x, y, w, h, ...`` as the moving camera sees them.

    Each box moves by minus its frame's offset; with the frame's ``width`` and ``height``, boxes are clipped to it and
    rows whose box centre leaves it are dropped (the ground truth), without them every row stays (the blobs drawn).
    """
    gt = np.array(gt, float).reshape(-1, gt.shape[1] if np.ndim(gt) == 2 else 9)
    if not len(gt):
        return gt
    shift = offsets[gt[:, 0].astype(int) - 1]
    x1, y1 = gt[:, 2] - shift[:, 0], gt[:, 3] - shift[:, 1]
    if width is None or height is None:
        gt[:, 2], gt[:, 3] = x1, y1
        return gt
    cx, cy = x1 + gt[:, 4] / 2, y1 + gt[:, 5] / 2
    keep = (cx >= 0) & (cx < width) & (cy >= 0) & (cy < height)
    x2, y2 = np.minimum(x1 + gt[:, 4], width), np.minimum(y1 + gt[:, 5], height)
    x1, y1 = np.maximum(x1, 0.0), np.maximum(y1, 0.0)
    gt[:, 2], gt[:, 3], gt[:, 4], gt[:, 5] = x1, y1, x2 - x1, y2 - y1
    return gt[keep]


def render_frames(gt: np.ndarray, n_frames: int, width: int, height: int, model: VideoModel,
                  rng: np.random.Generator, offsets: np.ndarray | None = None) -> Iterator[np.ndarray]:
    """Frames (uint16 or uint8, (height, width)) of a layout: ``gt`` rows ``frame, id, x, y, w, h, ...``.

    ``offsets``: the camera offsets (:func:`camera_offsets`, drawn from ``rng`` here when None); the drones are drawn
    where the moving camera sees them (:func:`camera_view`).
    """
    offsets = camera_offsets(model, n_frames, rng) if offsets is None else offsets
    pan = np.asarray(model.pan, float)
    drift = np.asarray(model.cloud_drift, float) if model.background == "clouds" else np.zeros(2)
    margin = int(4 * model.jitter) + 4
    reach = np.abs(pan) * n_frames + margin
    shape = (int(height + 2 * reach[1]) + 2, int(width + 2 * reach[0]) + 2)
    world = _world(rng, model, shape, height)
    reach_c = np.abs(pan + drift) * n_frames + margin
    cshape = (int(height + 2 * reach_c[1]) + 2, int(width + 2 * reach_c[0]) + 2)
    clouds = _clouds(rng, cshape) if model.background == "clouds" else None
    fpn = (model.fpn * rng.normal(0, 1, (height, width)) + 0.5 * model.fpn * rng.normal(0, 1, (1, width)))
    fpn = fpn.astype(np.float32)
    ids = np.unique(gt[:, 1]).astype(int) if len(gt) else np.zeros(0, int)
    lo, hi = np.log(model.contrast)
    amp = dict(zip(ids.tolist(), (model.noise * np.exp(rng.uniform(lo, hi, len(ids)))).tolist(), strict=True))
    seen = camera_view(gt[gt[:, 0] <= n_frames], offsets) if len(gt) else gt  # every drone, partly out of view too
    rows = {int(f): seen[seen[:, 0] == f] for f in np.unique(seen[:, 0])} if len(seen) else {}
    for t in range(n_frames):
        offset = offsets[t]
        frame = _view(world, reach[0] + offset[0], reach[1] + offset[1], height, width)
        if clouds is not None:
            c = offset + drift * t
            frame = frame + _view(clouds, reach_c[0] + c[0], reach_c[1] + c[1], height, width)
        frame = frame + fpn + rng.normal(0, model.noise, (height, width)).astype(np.float32)
        for _, tid, x, y, w, h, *_ in rows.get(t + 1, ()):
            _add_blob(frame, x + w / 2, y + h / 2, max(model.extent * w / _SPAN, 0.3),
                      max(model.extent * h / _SPAN, 0.3), amp[int(tid)])
        if model.bit_depth == 16:
            yield np.clip(model.base + model.gain * frame, 0, 65535).astype(np.uint16)
        else:
            yield np.clip(frame, 0, 255).astype(np.uint8)


def write_video_sequence(seq_dir: str | Path, gt: np.ndarray, n_frames: int, width: int, height: int,
                         model: VideoModel, rng: np.random.Generator, video: str = "png", frame_rate: int = 30,
                         meta: dict | None = None) -> Path:
    """Render one layout and write it as a labelled video sequence (module docstring); returns ``seq_dir``.

    Args:
        seq_dir: The sequence folder to write.
        gt: The layout, rows ``frame, id, x, y, w, h, ...`` (1-based frames; rows past ``n_frames`` are dropped).
        n_frames: Frames to render.
        width: Frame width (px).
        height: Frame height (px).
        model: How to render.
        rng: The sequence's random generator (background, noise, contrasts).
        video: ``png`` (``img1/000001.png``..., 8- or 16-bit) or ``mp4`` (``<seq>.mp4``, 8-bit only).
        frame_rate: Written to ``seqinfo.ini`` and the mp4.
        meta: Provenance written to ``scene.json`` beside the render model.
    """
    if video not in ("png", "mp4"):
        raise ValueError(f"video must be png or mp4, got {video!r}")
    if video == "mp4" and model.bit_depth != 8:
        raise ValueError("an mp4 video holds 8-bit frames: use bit_depth 8, or png for 16-bit frames")
    seq_dir = Path(seq_dir)
    (seq_dir / "gt").mkdir(parents=True, exist_ok=True)
    gt = np.asarray(gt, float).reshape(-1, gt.shape[1] if np.ndim(gt) == 2 else 9)
    gt = gt[gt[:, 0] <= n_frames]
    offsets = camera_offsets(model, n_frames, rng)
    seen = camera_view(gt, offsets, width, height)
    rows = np.column_stack([seen[:, :6], np.ones((len(seen), 3))])
    np.savetxt(seq_dir / "gt" / "gt.txt", rows, fmt=["%d", "%d"] + ["%.3f"] * 4 + ["%d"] * 3, delimiter=",")
    frames = render_frames(gt, n_frames, width, height, model, rng, offsets)
    if video == "png":
        (seq_dir / "img1").mkdir(exist_ok=True)
        for t, frame in enumerate(frames, 1):
            cv2.imwrite(str(seq_dir / "img1" / f"{t:06d}.png"), frame)
    else:
        writer = cv2.VideoWriter(str(seq_dir / f"{seq_dir.name}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), frame_rate,
                                 (width, height))
        try:
            for frame in frames:
                writer.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
        finally:
            writer.release()
    ini = configparser.ConfigParser()
    ini["Sequence"] = {"name": seq_dir.name, "imDir": "img1", "frameRate": str(frame_rate),
                       "seqLength": str(n_frames), "imWidth": str(width), "imHeight": str(height), "imExt": ".png"}
    with open(seq_dir / "seqinfo.ini", "w") as f:
        ini.write(f)
    (seq_dir / "scene.json").write_text(json.dumps({**(meta or {}), "render": asdict(model)}, indent=1))
    return seq_dir


def layout_sequences(split_dir: str | Path, min_targets: float = 0.0) -> list[tuple[str, np.ndarray, dict]]:
    """The layouts of a ``multiuav_layouts`` split: ``(name, gt rows, seqinfo)`` per sequence, sorted by name.

    ``min_targets``: keep the sequences with at least this many drones a frame on average.
    """
    split_dir = Path(split_dir)
    seqs = sorted(p for p in split_dir.iterdir() if (p / "gt" / "gt.txt").is_file()) if split_dir.is_dir() else []
    if not seqs:
        raise FileNotFoundError(f"no layouts (<seq>/gt/gt.txt) in {split_dir}")
    out = []
    for seq in seqs:
        gt = np.loadtxt(seq / "gt" / "gt.txt", delimiter=",", ndmin=2)
        ini = configparser.ConfigParser()
        ini.read(seq / "seqinfo.ini")
        info = {k.lower(): v for k, v in (ini["Sequence"].items() if ini.has_section("Sequence") else ())}
        per_frame = len(gt) / max(len(np.unique(gt[:, 0])), 1)
        if per_frame >= min_targets:
            out.append((seq.name, gt, info))
    return out


def video_model(background: str, **overrides) -> VideoModel:
    """A named background of :data:`BACKGROUNDS` with some fields replaced."""
    if background not in BACKGROUNDS:
        raise ValueError(f"unknown background {background!r}; choose from {', '.join(BACKGROUNDS)}")
    return replace(BACKGROUNDS[background], **overrides)


def generate_video_scenes(out: str | Path, split_dir: str | Path, source: str = "multiuav",
                          backgrounds: tuple[str, ...] = ("sky", "clouds-pan"), n_scenes: int = 4,
                          n_frames: int = 150, seed: int = 0, video: str = "png", profile: str = "dense",
                          min_targets: float = 0.0, **model_fields) -> list[str]:
    """Render ``n_scenes`` layouts of one split under each named background; returns the sequence names.

    Args:
        out: Output folder (one sub-folder per sequence).
        source: ``multiuav`` or ``antiuav410`` (see ``split_dir``).
        split_dir: ``multiuav_layouts/<split>`` (``source="multiuav"``: the split's layouts with at least
            ``min_targets`` drones a frame, by name, their first ``n_frames`` frames) or ``antiuav410/<split>``
            (``source="antiuav410"``: scenes of the given :mod:`.profiles` profile built from its trajectories).
        backgrounds: Names of :data:`BACKGROUNDS`; every layout is rendered under each, ``<name>-<background>``.
        n_scenes: Layouts per background.
        n_frames: Frames per sequence.
        seed: Base seed: sequence ``i`` (over layouts x backgrounds) renders from ``default_rng([seed, i, 2])``.
        video: ``png`` or ``mp4`` (8-bit).
        profile: The Anti-UAV410 scene profile.
        min_targets: Minimum mean drones a frame of a multiuav layout.
        **model_fields: :class:`VideoModel` fields (``bit_depth``, ``extent``, ``contrast``, ``noise``...).
    """
    split_dir = Path(split_dir)
    models = [(b, video_model(b, **model_fields)) for b in backgrounds]
    layouts = []
    if source == "multiuav":
        for name, gt, info in layout_sequences(split_dir, min_targets)[:n_scenes]:
            layouts.append((name, gt, int(info.get("imwidth", 640)), int(info.get("imheight", 512)),
                            {"source": "multiuav_layouts", "split": split_dir.name, "sequence": name,
                             "frames": f"1-{n_frames}"}))
        if not layouts:
            raise ValueError(f"no layout of {split_dir} has {min_targets} or more drones a frame")
    elif source == "antiuav410":
        from .profiles import get_profile
        from .scenes import build_scene, load_trajectories

        prof = get_profile(profile)
        sm = replace(prof.scene, n_frames=n_frames)
        trajectories = load_trajectories(split_dir)
        for i in range(n_scenes):
            rng = np.random.default_rng([seed, i])
            dense = sm.dense_every > 0 and (i + 1) % sm.dense_every == 0
            lo, hi = sm.dense_targets if dense else sm.n_targets
            gt, targets = build_scene(rng, trajectories, sm, int(rng.integers(lo, hi + 1)))
            layouts.append((f"{split_dir.name}-{prof.name}-{i:03d}", gt, sm.width, sm.height,
                            {"source": "antiuav410", "split": split_dir.name, "profile": prof.name, "index": i,
                             "targets": targets}))
    else:
        raise ValueError(f"source must be multiuav or antiuav410, got {source!r}")
    names, i = [], 0
    for name, gt, width, height, meta in layouts:
        for bg, model in models:
            seq = f"{name}-{bg}"
            write_video_sequence(Path(out) / seq, gt, n_frames, width, height, model,
                                 np.random.default_rng([seed, i, 2]), video=video,
                                 meta={**meta, "background": bg, "seed": seed, "index": i})
            names.append(seq)
            i += 1
    return names
