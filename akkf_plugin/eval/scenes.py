"""Multi-UAV swarm scenes built from real Anti-UAV410 trajectories, written in the MOTChallenge layout.

Each scene places several real single-UAV trajectories in one 640x512 frame. A trajectory is shrunk about its mean
centre (centres and sizes by the same factor, so the real ratio of motion to box size is kept, as if the flight were
filmed from farther away), optionally mirrored, and translated; a fraction of targets is placed in groups whose
paths cross at a common frame; in the dense profile most targets fly in formations (grids and lines abreast
that follow one real path, merge or split, and cross other formations as streams). Detections come from the seeded
tiny-target detector model in :mod:`akkf_plugin.eval.detector`. Layout on disk (frames 1-based, boxes top-left
``x, y, w, h`` in pixels)::

    <out>/<seq>/seqinfo.ini
    <out>/<seq>/gt/gt.txt      frame,id,x,y,w,h,1,1,1
    <out>/<seq>/det/det.txt    frame,-1,x,y,w,h,conf,-1,-1,-1
    <out>/<seq>/scene.json     sources, shrink factors and offsets of every target (provenance)

Scene ``i`` is drawn from ``numpy.random.default_rng([seed, i])`` (layout) and ``default_rng([seed, i, 1])``
(detector), so the same arguments give byte-identical files.
"""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from .detector import simulate_detections
from .profiles import Profile, SceneModel, get_profile

__all__ = ("build_scene", "generate_scenes", "load_trajectories", "write_sequence")

MIN_VISIBLE = 10  # a source segment needs at least this many visible frames to be used


def load_trajectories(split_dir: str | Path) -> dict[str, np.ndarray]:
    """Read every ``<seq>.txt`` of an Anti-UAV410 split folder.

    Returns:
        ``{name: (T, 4) float array x, y, w, h}`` (top-left, px), rows of invisible frames (``0,0,0,0``) set to NaN,
        sorted by name.
    """
    split_dir = Path(split_dir)
    files = sorted(split_dir.glob("*.txt"))
    if not files:
        raise FileNotFoundError(f"no trajectory files (*.txt) in {split_dir}")
    out = {}
    for f in files:
        a = np.loadtxt(f, delimiter=",", ndmin=2, dtype=float)[:, :4]
        a[(a[:, 2] <= 0) | (a[:, 3] <= 0)] = np.nan
        out[f.stem] = a
    return out


def _draw_target(rng: np.random.Generator, trajs: list[tuple[str, np.ndarray]], sm: SceneModel) -> dict:
    """One shrunk, mirrored, not yet translated target: relative centres (L, 2), sizes (L, 2), scene start frame."""
    for _ in range(100):
        name, traj = trajs[rng.integers(len(trajs))]
        start = int(rng.integers(0, int(sm.late_start * sm.n_frames) + 1))
        length = min(sm.n_frames - start, len(traj))
        src0 = int(rng.integers(0, len(traj) - length + 1))
        seg = traj[src0 : src0 + length]
        vis = ~np.isnan(seg[:, 0])
        if vis.sum() >= MIN_VISIBLE:
            break
    else:
        raise ValueError("could not find a trajectory segment with enough visible frames")
    centres = seg[:, :2] + seg[:, 2:] / 2
    mean = np.nanmean(centres, axis=0)
    side = np.nanmedian(np.sqrt(seg[:, 2] * seg[:, 3]))
    k = rng.uniform(*sm.box_px) / side  # shrink factor applied to centres and sizes alike
    flip = np.where(rng.random(2) < 0.5, -1.0, 1.0)  # mirror x and/or y
    rel = (centres - mean) * k * flip
    sizes = np.clip(seg[:, 2:] * k, *sm.box_px)
    return {"source": name, "src_start": src0, "start": start, "scale": float(k), "flip": flip.tolist(),
            "rel": rel, "sizes": sizes, "vis": vis}


def _place_free(rng: np.random.Generator, t: dict, sm: SceneModel) -> np.ndarray:
    """A translation keeping the whole path inside the frame where possible, else anywhere in the frame."""
    rel = t["rel"][t["vis"]]
    half = sm.box_px[1] / 2
    lo = -rel.min(axis=0) + half
    hi = np.array([sm.width, sm.height]) - rel.max(axis=0) - half
    fallback_hi = np.array([sm.width, sm.height], dtype=float)
    lo, hi = np.where(lo < hi, lo, 0.0), np.where(lo < hi, hi, fallback_hi)
    return rng.uniform(lo, hi)


def _place_group(rng: np.random.Generator, group: list[dict], sm: SceneModel) -> list[np.ndarray] | None:
    """Translations making every member's centre pass near one point at one common frame; None if impossible."""
    common = None
    for t in group:
        frames = t["start"] + np.flatnonzero(t["vis"])
        common = set(frames.tolist()) if common is None else common & set(frames.tolist())
    if not common:
        return None
    tc = int(rng.choice(sorted(common)))
    q = rng.uniform([0.2 * sm.width, 0.2 * sm.height], [0.8 * sm.width, 0.8 * sm.height])
    return [q + rng.normal(0.0, sm.cross_spread_px, 2) - t["rel"][tc - t["start"]] for t in group]


def _fill(a: np.ndarray, length: int) -> np.ndarray:
    """``a`` (T, 2) with NaN rows interpolated from the valid ones, cut or edge-padded to ``length`` rows."""
    a = a[:length]
    valid = ~np.isnan(a[:, 0])
    t = np.arange(length)
    if not valid.any():
        return np.zeros((length, a.shape[1]))
    return np.column_stack([np.interp(t, np.flatnonzero(valid), a[valid, j]) for j in range(a.shape[1])])


def _pattern(rng: np.random.Generator, n: int, heading: np.ndarray) -> tuple[str, np.ndarray]:
    """Unit offsets (n, 2) of a ``grid`` or ``line``-abreast formation, centred, turned to the leader's heading."""
    kind = "grid" if rng.random() < 0.5 else "line"
    if kind == "grid":
        cols = int(np.ceil(np.sqrt(n)))
        pos = np.array([(i % cols, i // cols) for i in range(n)], dtype=float)
    else:
        pos = np.array([(0.0, i) for i in range(n)])  # across the heading: line abreast
    pos -= pos.mean(axis=0)
    angle = np.arctan2(heading[1], heading[0]) if np.hypot(*heading) > 1e-6 else rng.uniform(0, 2 * np.pi)
    c, s = np.cos(angle), np.sin(angle)
    return kind, pos @ np.array([[c, s], [-s, c]])


def _fly_formation(rng: np.random.Generator, group: list[dict], sm: SceneModel, index: int) -> None:
    """Make every member of ``group`` follow the first one's path in a grid or line, spacing squeezed over time."""
    leader = group[0]
    length = len(leader["rel"])
    rel = _fill(leader["rel"], length)
    side = float(np.nanmedian(np.sqrt(leader["sizes"][:, 0] * leader["sizes"][:, 1])))
    spacing = rng.uniform(*sm.formation_spacing) * side
    squeeze = rng.uniform(*sm.formation_squeeze)
    factor = 1.0 + (squeeze - 1.0) * np.arange(length) / max(length - 1, 1)
    kind, unit = _pattern(rng, len(group), rel[-1] - rel[0])
    for k, t in enumerate(group):
        wobble = _fill(t["rel"], length) * sm.formation_wobble
        t["rel"] = rel + unit[k] * spacing * factor[:, None] + wobble
        t["sizes"] = np.clip(_fill(t["sizes"], length), *sm.box_px)
        t["vis"], t["start"] = leader["vis"].copy(), leader["start"]
        t["formation"] = {"index": index, "kind": kind, "member": k, "spacing_px": round(spacing, 3),
                          "squeeze": round(squeeze, 3)}


def _formations(rng: np.random.Generator, targets: list[dict], free: list[int], sm: SceneModel,
                offsets: dict[int, np.ndarray]) -> None:
    """Fly ``formation_fraction`` of the targets in formations and place them (pairs of them as crossing streams)."""
    members = free[: int(round(sm.formation_fraction * len(targets)))]
    groups, i = [], 0
    while i < len(members):
        size = min(int(rng.integers(sm.formation_size[0], sm.formation_size[1] + 1)), len(members) - i)
        if size >= 2:
            groups.append(members[i : i + size])
        i += size
    for index, g in enumerate(groups):
        _fly_formation(rng, [targets[m] for m in g], sm, index)
    n_streams = int(round(sm.stream_fraction * len(groups))) // 2 * 2
    for a, b in zip(groups[:n_streams:2], groups[1:n_streams:2], strict=True):
        placed = _place_group(rng, [targets[a[0]], targets[b[0]]], sm)
        if placed is not None:  # the two leaders pass near one point at one frame; the members keep their places
            offsets.update({m: placed[0] for m in a})
            offsets.update({m: placed[1] for m in b})
    for g in groups:
        if g[0] not in offsets:  # one translation for the whole formation, keeping it in the frame where possible
            union = {"rel": np.concatenate([targets[m]["rel"] for m in g]),
                     "vis": np.concatenate([targets[m]["vis"] for m in g])}
            off = _place_free(rng, union, sm)
            offsets.update({m: off for m in g})


def build_scene(rng: np.random.Generator, trajectories: dict[str, np.ndarray], sm: SceneModel,
                n_targets: int) -> tuple[np.ndarray, list[dict]]:
    """Assemble one scene.

    Args:
        rng: The scene's random generator.
        trajectories: Output of :func:`load_trajectories`.
        sm: Scene layout parameters.
        n_targets: Number of trajectories to place.

    Returns:
        ``gt``: (K, 9) float array ``frame, id, x, y, w, h, 1, 1, 1`` (1-based frames, ids 1..n_targets, rows
        sorted by frame then id, only boxes fully inside the frame), and one provenance dict per target.
    """
    trajs = sorted(trajectories.items())
    targets = [_draw_target(rng, trajs, sm) for _ in range(n_targets)]
    order = rng.permutation(n_targets)
    n_cross = int(round(sm.cross_fraction * n_targets))
    offsets: dict[int, np.ndarray] = {}
    i = 0
    while i < n_cross:
        size = min(int(rng.integers(sm.cross_group[0], sm.cross_group[1] + 1)), n_cross - i)
        members = [int(m) for m in order[i : i + size]]
        if size >= 2:
            placed = _place_group(rng, [targets[m] for m in members], sm)
            if placed is not None:
                offsets.update(zip(members, placed, strict=True))
        i += size
    if sm.formation_fraction > 0:  # (draws nothing otherwise: the easy and hard scenes stay as they were)
        _formations(rng, targets, [int(m) for m in order[n_cross:]], sm, offsets)
    rows = []
    for tid, t in enumerate(targets, start=1):
        off = offsets.get(tid - 1)
        if off is None:
            off = _place_free(rng, t, sm)
        t["offset"] = np.asarray(off).tolist()
        centres = t["rel"] + off
        xy = centres - t["sizes"] / 2
        frames = t["start"] + np.arange(len(xy)) + 1
        inside = t["vis"] & (xy[:, 0] >= 0) & (xy[:, 1] >= 0)
        inside &= (xy[:, 0] + t["sizes"][:, 0] <= sm.width) & (xy[:, 1] + t["sizes"][:, 1] <= sm.height)
        for f, (x, y), (w, h) in zip(frames[inside], xy[inside], t["sizes"][inside], strict=True):
            rows.append((f, tid, x, y, w, h, 1, 1, 1))
    gt = np.array(sorted(rows), dtype=float).reshape(-1, 9)
    meta = [{k: t[k] for k in ("source", "src_start", "start", "scale", "flip", "offset", "formation") if k in t}
            for t in targets]
    return gt, meta


def write_sequence(seq_dir: str | Path, gt: np.ndarray, dets: np.ndarray, sm: SceneModel, meta: dict) -> None:
    """Write one sequence in the MOTChallenge layout (see the module docstring)."""
    seq_dir = Path(seq_dir)
    (seq_dir / "gt").mkdir(parents=True, exist_ok=True)
    (seq_dir / "det").mkdir(parents=True, exist_ok=True)
    fmt = ["%d", "%d"] + ["%.3f"] * 4
    np.savetxt(seq_dir / "gt" / "gt.txt", gt, fmt=fmt + ["%d"] * 3, delimiter=",")
    np.savetxt(seq_dir / "det" / "det.txt", dets, fmt=fmt + ["%.4f"] + ["%d"] * 3, delimiter=",")
    (seq_dir / "seqinfo.ini").write_text(
        f"[Sequence]\nname={seq_dir.name}\nimDir=img1\nframeRate={sm.frame_rate}\nseqLength={sm.n_frames}\n"
        f"imWidth={sm.width}\nimHeight={sm.height}\nimExt=.jpg\n"
    )
    (seq_dir / "scene.json").write_text(json.dumps(meta, indent=1))


def generate_scenes(out: str | Path, split_dir: str | Path, profile: str | Profile = "hard", n_scenes: int = 8,
                    seed: int = 0, n_frames: int | None = None, prefix: str | None = None) -> list[str]:
    """Build ``n_scenes`` scenes from one Anti-UAV410 split and write them under ``out``.

    Args:
        out: Output folder (one sub-folder per sequence).
        split_dir: An Anti-UAV410 split folder, e.g. ``../shared/data/antiuav410/val``.
        profile: A profile name from :data:`~akkf_plugin.eval.profiles.PROFILES` or a :class:`Profile`.
        n_scenes: Number of scenes.
        seed: Base seed; scene ``i`` uses ``default_rng([seed, i])``.
        n_frames: Overrides the profile's scene length.
        prefix: Sequence-name prefix; default ``<split>-<profile>``.

    Returns:
        The sequence names written, ``<prefix>-<iii>`` (dense scenes end in ``-dense``).
    """
    prof = get_profile(profile) if isinstance(profile, str) else profile
    sm = prof.scene if n_frames is None else replace(prof.scene, n_frames=n_frames)
    trajectories = load_trajectories(split_dir)
    prefix = prefix or f"{Path(split_dir).name}-{prof.name}"
    names = []
    for i in range(n_scenes):
        rng = np.random.default_rng([seed, i])
        dense = sm.dense_every > 0 and (i + 1) % sm.dense_every == 0
        lo, hi = sm.dense_targets if dense else sm.n_targets
        gt, targets = build_scene(rng, trajectories, sm, int(rng.integers(lo, hi + 1)))
        dets, _ = simulate_detections(gt, prof.detector, sm, np.random.default_rng([seed, i, 1]))
        name = f"{prefix}-{i:03d}" + ("-dense" if dense else "")
        meta = {"profile": asdict(prof), "seed": seed, "index": i, "dense": dense, "targets": targets}
        write_sequence(Path(out) / name, gt, dets, sm, meta)
        names.append(name)
    return names
