"""Bit-for-bit reference of BoxMOT ``akkf``: every output row and the track objects the host reads, frame by frame.

``--record PATH`` runs BoxMOT ``akkf`` (``create_tracker``, CMC off) over seeded swarm detections
(``bench_tracker.swarm_scene``: 6-16 px boxes, 10 % misses, scores across both association stages) at several sizes
and settings (the shipped defaults; ``lost_cascade``; coasting off; TFPS off; the gated stage always
(``gating_min_pairs=0``); plain IoU (BoxMOT's ``asso_func``); the centre and Mahalanobis gates; AAMD ``always``;
no score fusion; per-class tracking; ReID embeddings; oriented boxes) and stores, per ``update()``, the output rows and
a digest of ``active_tracks``, ``lost_stracks`` and ``removed_stracks`` (ids, states, counters, scores, classes, state
mean and covariance bytes, ``history_observations``, class history, BoxMOT's ``meta``), plus the rows after a
``reset()`` and a second run. ``--check PATH`` recomputes and compares everything bit for bit (dtype and bytes),
naming the first difference; exit status 1 on any.

    python benchmarks/boxmot_reference.py --record /tmp/ref.pkl    # on the unchanged code
    python benchmarks/boxmot_reference.py --check /tmp/ref.pkl     # after a change
"""

from __future__ import annotations

import argparse
import logging
import os
import pickle
import sys
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from bench_tracker import swarm_scene

SETTINGS = {
    "default": {},
    "cascade": {"lost_cascade": True},
    "no_coast": {"coast_frames": 0},
    "tfps_off": {"tfps": False},
    "gated": {"gating_min_pairs": 0},
    "gated_cascade": {"gating_min_pairs": 0, "lost_cascade": True, "tfps": False},
    "plain_iou": {"iou_buffer": 0.0, "iou_buffer_lost": 0.0},
    "centre": {"match_metric": "centre"},
    "maha": {"match_metric": "maha", "gate_thresh": 6.0},
    "always_nofuse": {"aamd_mode": "always", "fuse_first_associate": False, "dmne": True},
    "per_class": {"per_class": True},
    "reid": {"use_embeddings": True},
    "obb": {},
    "obb_tfps_off": {"tfps": False, "coast_frames": 2},
}
SIZES = (5, 50, 160)
FRAMES = 40


def _tracker(setting: str, options: dict):
    from boxmot.trackers import TrackerSpec, create_tracker

    opts = {"use_cmc": False, "use_embeddings": False, **options}
    geometry = "obb" if setting.startswith("obb") else "aabb"
    return create_tracker(TrackerSpec("akkf", geometry=geometry, options=tuple(sorted(opts.items()))))


def _inputs(setting: str, n: int) -> tuple[list, tuple[int, int]]:
    """Per-frame detections of ``n`` targets for ``setting``: (N, 6) rows, (N, 7) OBB rows or ``Detections``."""
    frames, shape = swarm_scene(n, FRAMES, seed=n)
    rng = np.random.default_rng(1000 + n)
    if setting == "per_class":
        return [np.c_[f[:, :5], rng.integers(0, 2, len(f))].astype(np.float32) for f in frames], shape
    if setting.startswith("obb"):
        out = []
        for f in frames:
            c, wh = (f[:, :2] + f[:, 2:4]) / 2, (f[:, 2:4] - f[:, :2]) * 1.5
            out.append(np.c_[c, wh, rng.uniform(-1.4, 1.4, len(f)), f[:, 4:6]].astype(np.float64))
        return out, shape
    if setting == "reid":
        import torch
        from boxmot.structures import Boxes, Detections

        out = []
        for k, f in enumerate(frames):
            f = np.ascontiguousarray(f)
            out.append(Detections(geometry=Boxes(torch.as_tensor(f[:, :4].copy())),
                                  scores=torch.as_tensor(f[:, 4].copy()), sample_id=f"s{k}",
                                  class_ids=torch.as_tensor(f[:, 5].copy(), dtype=torch.int64),
                                  embeddings=torch.as_tensor(rng.random((len(f), 8)).astype(np.float32))))
        return out, shape
    return frames, shape


def _rows(out) -> np.ndarray:
    if isinstance(out, np.ndarray):
        return out
    return np.column_stack([out.geometry.values.numpy(), out.track_ids.numpy(), out.scores.numpy(),
                            out.class_ids.numpy(), out.detection_indices.numpy()])


def _track(t) -> tuple:
    meta = getattr(t, "meta", None)
    hist = tuple((h.dtype.str, h.tobytes()) for h in t.history_observations)

    def arr(a):
        return None if a is None else (np.asarray(a).dtype.str, np.asarray(a).tobytes())

    return (type(t).__name__, t.id, t.state, bool(t.is_activated), t.frame_id, t.start_frame, t.tracklet_len,
            arr(t.conf), arr(t.cls), arr(t.det_ind), arr(t.xywh), arr(t.mean), arr(t.covariance), hist,
            repr(getattr(t, "cls_hist", None)), None if meta is None else repr(vars(meta)),
            arr(getattr(t, "smooth_feat", None)), t.kalman_filter is not None and type(t.kalman_filter).__name__,
            getattr(t, "akkf_run", None), getattr(t, "akkf_hits_before", None))


def _pools(tracker) -> tuple:
    if getattr(tracker, "per_class", False):
        return None  # BoxMOT swaps each class's pools in and out: the rows are compared
    return (tuple(_track(t) for t in tracker.active_tracks), tuple(_track(t) for t in tracker.lost_stracks),
            tuple(_track(t) for t in tracker.removed_stracks), tracker.frame_count, tracker.id_allocator.next_id)


def run(setting: str, n: int) -> list:
    """The per-frame record of one setting at one size: rows (dtype, shape, bytes) and pools; then reset and rerun."""
    tracker = _tracker(setting, SETTINGS[setting])
    inputs, shape = _inputs(setting, n)
    img = np.zeros((*shape, 3), np.uint8)
    record = []
    for sweep in range(2):
        for x in inputs:
            rows = _rows(tracker.update(x, img))
            record.append((rows.dtype.str, rows.shape, rows.tobytes(), _pools(tracker) if sweep == 0 else None))
        tracker.reset()
    return record


def compute() -> dict:
    logging.disable(logging.INFO)
    return {(s, n): run(s, n) for s in SETTINGS for n in SIZES}


def compare(ref: dict, new: dict) -> list[str]:
    bad = []
    for key, frames in ref.items():
        got = new.get(key)
        if got is None or len(got) != len(frames):
            bad.append(f"{key}: missing or wrong frame count")
            continue
        for k, (a, b) in enumerate(zip(frames, got, strict=True)):
            if a[:3] != b[:3]:
                bad.append(f"{key} update {k}: output rows differ")
                break
            if a[3] != b[3]:
                which = next((i for i in range(len(a[3])) if a[3][i] != b[3][i]), "?")
                bad.append(f"{key} update {k}: track pools differ (part {which})")
                break
    return bad


def record_or_check(compute_runs, description: str) -> None:
    """The command line of a reference script: ``--record PATH`` stores ``compute_runs()``, ``--check PATH`` compares.

    ``compute_runs()`` returns ``{run key: [(rows dtype, shape, bytes, pools digest), ...]}``; ``--check`` exits 1 when
    any run differs, naming the first differing update of each.
    """
    ap = argparse.ArgumentParser(description=description)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--record", type=Path)
    g.add_argument("--check", type=Path)
    args = ap.parse_args()
    t0 = time.time()
    new = compute_runs()
    if args.record:
        args.record.write_bytes(pickle.dumps(new))
        rows = sum(np.prod(f[1]) > 0 for v in new.values() for f in v)
        print(f"recorded {len(new)} runs, {rows} non-empty updates -> {args.record} ({time.time() - t0:.0f} s)")
        return
    bad = compare(pickle.loads(args.check.read_bytes()), new)
    for line in bad:
        print("DIFF", line)
    print(f"{len(new)} runs compared bit for bit: {'all equal' if not bad else f'{len(bad)} differ'} "
          f"({time.time() - t0:.0f} s)")
    sys.exit(1 if bad else 0)


def main() -> None:
    record_or_check(compute, __doc__.splitlines()[0])


if __name__ == "__main__":
    main()
