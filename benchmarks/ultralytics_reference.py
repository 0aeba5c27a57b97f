"""Bit-for-bit reference of Ultralytics ``akkf.yaml``: every output row and the track pools, frame by frame.

The Ultralytics counterpart of ``boxmot_reference.py`` (its comparison): ``--record PATH`` runs the Ultralytics AKKF
tracker (``build_tracker``, GMC off) over seeded swarm detections (``bench_tracker.swarm_scene``) at 5, 50 and 160
targets under several settings (the shipped ``akkf.yaml``; ``lost_cascade``; coasting off; TFPS off; the gated stage
always; plain IoU (``akkf_paper.yaml``); the centre and Mahalanobis gates; DMNE on and AAMD ``always`` without score
fusion; with GMC on textured frames; with duplicate detections; the stock BoT-SORT and ByteTrack with the hooks,
one of them with buffered IoU) and stores, per ``update()``, the output rows and a digest of ``tracked_stracks``,
``lost_stracks`` and ``removed_stracks`` (ids, states, counters, scores, classes, indices, the detection box, state
mean and covariance bytes), plus the rows after a ``reset()`` and a second run. ``--check PATH``
recomputes and compares everything bit for bit, naming the first difference; exit status 1 on any.

    python benchmarks/ultralytics_reference.py --record /tmp/ul_ref.pkl    # on the unchanged code
    python benchmarks/ultralytics_reference.py --check /tmp/ul_ref.pkl     # after a change
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from bench_tracker import swarm_scene
from boxmot_reference import record_or_check

from akkf_plugin.runner import build_tracker, to_boxes

SETTINGS = {
    "default": ("akkf.yaml", {}),
    "cascade": ("akkf.yaml", {"lost_cascade": True}),
    "no_coast": ("akkf.yaml", {"coast_frames": 0}),
    "tfps_off": ("akkf.yaml", {"tfps": False}),
    "gated": ("akkf.yaml", {"gating_min_pairs": 0}),
    "gated_cascade": ("akkf.yaml", {"gating_min_pairs": 0, "lost_cascade": True, "tfps": False}),
    "paper": ("akkf_paper.yaml", {}),
    "centre": ("akkf.yaml", {"match_metric": "centre"}),
    "maha": ("akkf.yaml", {"match_metric": "maha", "gate_thresh": 6.0}),
    "always_nofuse": ("akkf.yaml", {"aamd_mode": "always", "fuse_score": False, "dmne": True}),
    "gmc": ("akkf.yaml", {"gmc_method": "sparseOptFlow"}),
    "duplicates": ("akkf.yaml", {}),
    "duplicates_tfps_off": ("akkf.yaml", {"tfps": False, "lost_cascade": True}),
    "botsort_hooks": ("botsort_hooks.yaml", {}),
    "bytetrack_hooks": ("bytetrack_tfps_coast.yaml", {}),
    "botsort_tfps_coast_buffered": ("botsort_tfps_coast.yaml", {"iou_buffer": 0.3, "iou_buffer_lost": 0.6}),
}
SIZES = (5, 50, 160)
FRAMES = 40


def _images(shape: tuple[int, int], frames: int) -> list[np.ndarray]:
    """uint8 BGR frames of a coarse random texture moving 2 px right and 1 px down per frame (for GMC)."""
    rng = np.random.default_rng(7)
    h, w = shape
    base = (rng.random((h // 8 + 8, w // 8 + 8, 3)) * 255).astype(np.uint8)
    base = np.repeat(np.repeat(base, 8, axis=0), 8, axis=1)
    return [np.ascontiguousarray(np.roll(base, (f, 2 * f), axis=(0, 1))[:h, :w]) for f in range(frames)]


def _with_duplicates(frames: list[np.ndarray], seed: int) -> list[np.ndarray]:
    """The frames with a second, shifted detection of about a third of the targets, some frames on and off, so that
    duplicate tracks are born, lost and found overlapping the original (the end-of-frame duplicate test)."""
    rng = np.random.default_rng(seed)
    out = []
    for k, f in enumerate(frames):
        twin = f[(np.arange(len(f)) % 3 == 0) & ((k // 5) % 2 == 0)].copy()
        twin[:, :4] += rng.normal(0, 0.3, (len(twin), 4))
        twin[:, 4] = np.clip(twin[:, 4] - 0.1, 0.3, 1.0)
        out.append(np.concatenate([f, twin]).astype(f.dtype))
    return out


def _track(t) -> tuple:
    def arr(a):
        return None if a is None else (np.asarray(a).dtype.str, np.asarray(a).tobytes())

    return (type(t).__name__, t.track_id, t.state, bool(t.is_activated), t.frame_id, t.start_frame, t.tracklet_len,
            arr(t.score), arr(t.cls), arr(t.idx), arr(t._tlwh), arr(t.mean), arr(t.covariance), t.end_frame)


def _pools(tracker) -> tuple:
    return (tuple(_track(t) for t in tracker.tracked_stracks), tuple(_track(t) for t in tracker.lost_stracks),
            tuple(_track(t) for t in tracker.removed_stracks), tracker.frame_id)


def run(setting: str, n: int) -> list:
    """The per-frame record of one setting at one size: rows (dtype, shape, bytes) and pools; then reset and rerun."""
    config, options = SETTINGS[setting]
    gmc = {} if config.startswith("bytetrack") else {"gmc_method": "none"}  # ByteTrack has no GMC key
    tracker = build_tracker(config, **{**gmc, **options})
    frames, shape = swarm_scene(n, FRAMES, seed=n)
    if setting.startswith("duplicates"):
        frames = _with_duplicates(frames, n)
    images = _images(shape, FRAMES) if setting == "gmc" else [None] * FRAMES
    record = []
    for sweep in range(2):
        for dets, img in zip(frames, images, strict=True):
            rows = np.asarray(tracker.update(to_boxes(dets, shape), img))
            record.append((rows.dtype.str, rows.shape, rows.tobytes(), _pools(tracker) if sweep == 0 else None))
        tracker.reset()
    return record


def compute() -> dict:
    return {(s, n): run(s, n) for s in SETTINGS for n in SIZES}


def main() -> None:
    record_or_check(compute, __doc__.splitlines()[0])


if __name__ == "__main__":
    main()
