"""Scene generator and detector model: determinism, geometry, and each error process as parameterized."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from akkf_plugin.eval.detector import SOURCE_CLUTTER, SOURCE_FP, recall_curve, simulate_detections
from akkf_plugin.eval.profiles import PROFILES, DetectorModel, SceneModel, get_profile
from akkf_plugin.eval.scenes import build_scene, generate_scenes, load_trajectories

ANTIUAV = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "antiuav410"


def make_split(root: Path, n: int = 6, length: int = 120) -> Path:
    """A tiny fake Anti-UAV410 split: smooth 30x24 px trajectories, a few invisible (0,0,0,0) frames each."""
    rng = np.random.default_rng(123)
    split = root / "train"
    split.mkdir(parents=True)
    for i in range(n):
        t = np.arange(length)
        x = 200 + 40 * np.sin(t / 20 + i) + rng.normal(0, 1, length)
        y = 200 + 30 * np.cos(t / 25 + i)
        rows = np.column_stack([x, y, np.full(length, 30.0 + i), np.full(length, 24.0)])
        rows[[5, 6, 50]] = 0
        np.savetxt(split / f"seq{i}.txt", rows, fmt="%.1f", delimiter=",")
    return split


@pytest.fixture()
def split(tmp_path):
    return make_split(tmp_path)


def read_dir(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_load_trajectories_marks_invisible_frames(split):
    trajs = load_trajectories(split)
    assert sorted(trajs) == [f"seq{i}" for i in range(6)]
    assert np.isnan(trajs["seq0"][[5, 6, 50]]).all() and not np.isnan(trajs["seq0"][7]).any()


def test_generation_is_deterministic_and_seeded(split, tmp_path):
    a = generate_scenes(tmp_path / "a", split, "hard", 2, seed=5, n_frames=80)
    b = generate_scenes(tmp_path / "b", split, "hard", 2, seed=5, n_frames=80)
    c = generate_scenes(tmp_path / "c", split, "hard", 2, seed=6, n_frames=80)
    assert a == b == c == ["train-hard-000", "train-hard-001"]
    assert read_dir(tmp_path / "a") == read_dir(tmp_path / "b")
    assert read_dir(tmp_path / "a") != read_dir(tmp_path / "c")


def test_mot_layout_and_gt_properties(split, tmp_path):
    prof = get_profile("easy")
    names = generate_scenes(tmp_path, split, prof, 3, seed=0, n_frames=90)
    for name in names:
        seq = tmp_path / name
        ini = (seq / "seqinfo.ini").read_text()
        assert "seqLength=90" in ini and "imWidth=640" in ini and "imHeight=512" in ini
        gt = np.loadtxt(seq / "gt" / "gt.txt", delimiter=",", ndmin=2)
        assert gt.shape[1] == 9 and (gt[:, 6:] == 1).all()
        assert gt[:, 0].min() >= 1 and gt[:, 0].max() <= 90
        lo, hi = prof.scene.box_px
        assert (gt[:, 4:6] >= lo - 1e-3).all() and (gt[:, 4:6] <= hi + 1e-3).all()
        assert (gt[:, 2] >= 0).all() and (gt[:, 2] + gt[:, 4] <= 640 + 1e-3).all()
        assert (gt[:, 3] >= 0).all() and (gt[:, 3] + gt[:, 5] <= 512 + 1e-3).all()
        pairs = gt[:, :2].astype(int)
        assert len(np.unique(pairs, axis=0)) == len(pairs)  # one row per id per frame
        meta = json.loads((seq / "scene.json").read_text())
        n = len(meta["targets"])
        assert prof.scene.n_targets[0] <= n <= prof.scene.n_targets[1]
        assert set(np.unique(gt[:, 1]).astype(int)) <= set(range(1, n + 1))


def test_shrinking_keeps_motion_to_size_ratio(split):
    sm = SceneModel(n_frames=100, n_targets=(1, 1), box_px=(1.0, 100.0), cross_fraction=0.0, late_start=0.0)
    gt, meta = build_scene(np.random.default_rng(0), load_trajectories(split), sm, 1)
    src = load_trajectories(split)[meta[0]["source"]][meta[0]["src_start"] :]
    k = meta[0]["scale"]
    frames = gt[:, 0].astype(int) - 1 - meta[0]["start"]
    assert np.allclose(gt[:, 4:6], src[frames, 2:] * k, atol=1e-6)  # sizes scaled by k
    c_gt = gt[:, 2:4] + gt[:, 4:6] / 2
    c_src = src[frames, :2] + src[frames, 2:] / 2
    # displacements scaled by the same k (up to the mirror signs)
    assert np.allclose(np.abs(np.diff(c_gt, axis=0)), np.abs(np.diff(c_src, axis=0)) * k, atol=1e-6)


def test_dense_scenes_have_many_targets(split, tmp_path):
    names = generate_scenes(tmp_path, split, "hard", 4, seed=0, n_frames=40)
    assert names[-1].endswith("-dense") and not any(n.endswith("-dense") for n in names[:-1])
    meta = json.loads((tmp_path / names[-1] / "scene.json").read_text())
    assert len(meta["targets"]) >= 50


def _gt(n_targets=20, n_frames=200, side=10.0):
    rows = [(f, i, 20 + 25 * (i % 20), 20 + 25 * (i // 20), side, side * 0.8)
            for f in range(1, n_frames + 1) for i in range(1, n_targets + 1)]
    return np.array(rows, dtype=float)


CLEAN = DetectorModel(recall_max=1.0, recall_min=1.0, burst_rate=0.0, jitter_frac=0.0, size_jitter_frac=0.0,
                      aspect_rate=0.0, low_conf_rate=0.0, fp_per_frame=0.0, clutter_spots=0)
SM = SceneModel(n_frames=200)


def test_clean_detector_reproduces_ground_truth():
    gt = _gt()
    dets, src = simulate_detections(gt, CLEAN, SM, np.random.default_rng(0))
    assert dets.shape == (len(gt), 10) and (src >= 0).all()
    assert np.allclose(dets[:, 2:6], gt[src, 2:6]) and np.array_equal(dets[:, 0], gt[src, 0])
    assert (dets[:, 6] >= 0.3).all() and (dets[:, 1] == -1).all()


def test_recall_falls_with_area_and_matches_the_curve():
    dm = replace(CLEAN, recall_max=0.95, recall_min=0.3, recall_area_px2=100.0)
    assert recall_curve(10.0, dm) < recall_curve(100.0, dm) < recall_curve(1000.0, dm)
    for side in (4.0, 16.0):
        gt = _gt(side=side)
        _, src = simulate_detections(gt, dm, SM, np.random.default_rng(1))
        assert (src >= 0).all()  # no FPs configured, so every detection is a true one
        assert len(src) / len(gt) == pytest.approx(recall_curve(side * side * 0.8, dm), abs=0.02)


def test_bursts_make_runs_of_consecutive_misses():
    dm = replace(CLEAN, burst_rate=0.02, burst_len=(3, 5))
    gt = _gt(n_targets=10, n_frames=400)
    _, src = simulate_detections(gt, dm, replace(SM, n_frames=400), np.random.default_rng(2))
    detected = np.zeros(len(gt), bool)
    detected[src] = True
    runs = []
    for tid in range(1, 11):
        miss = ~detected[gt[:, 1] == tid]
        edges = np.flatnonzero(np.diff(np.r_[0, miss.astype(int), 0]))
        runs += list(edges[1::2] - edges[::2])
    assert runs and min(runs) >= 3  # bursts may merge, never shorter than burst_len[0]
    assert 0.02 * 4000 * 0.5 < len(runs) < 0.02 * 4000 * 1.5


def test_false_positives_clutter_and_low_scores_as_parameterized():
    dm = replace(CLEAN, fp_per_frame=2.0, clutter_spots=3, clutter_on_prob=0.5, low_conf_rate=0.2,
                 aspect_rate=0.1)
    gt = _gt()
    dets, src = simulate_detections(gt, dm, SM, np.random.default_rng(3))
    assert (src == SOURCE_FP).sum() == pytest.approx(2.0 * 200, rel=0.15)
    clutter = dets[src == SOURCE_CLUTTER]
    assert len(clutter) == pytest.approx(3 * 0.5 * 200, rel=0.15)
    centres = np.round((clutter[:, 2:4] + clutter[:, 4:6] / 2) / 20)  # hot spots fire at (almost) fixed points
    assert len(np.unique(centres, axis=0)) <= 3 * 4
    true = dets[src >= 0]
    low = true[:, 6] < 0.25
    assert low.mean() == pytest.approx(0.2, abs=0.03) and (true[low, 6] >= 0.1).all()
    ratio = (true[:, 4] / true[:, 5]) / (gt[src[src >= 0], 4] / gt[src[src >= 0], 5])
    assert ((ratio > 1.4) | (ratio < 1 / 1.4)).mean() == pytest.approx(0.1, abs=0.03)


def test_profiles_are_frozen_and_named():
    assert {"easy", "hard"} <= set(PROFILES)
    with pytest.raises(ValueError, match="unknown profile"):
        get_profile("medium")
    with pytest.raises(AttributeError):
        PROFILES["easy"].detector.recall_max = 0.1  # frozen dataclass


@pytest.mark.skipif(not (ANTIUAV / "val").is_dir(), reason=f"Anti-UAV410 annotations not found at {ANTIUAV}")
def test_real_trajectories_give_swarm_sized_boxes(tmp_path):
    names = generate_scenes(tmp_path, ANTIUAV / "val", "hard", 1, seed=0, n_frames=150)
    gt = np.loadtxt(tmp_path / names[0] / "gt" / "gt.txt", delimiter=",")
    side = np.sqrt(gt[:, 4] * gt[:, 5])
    assert 6 <= np.median(side) <= 14 and len(np.unique(gt[:, 1])) >= 6


def test_every_profile_parameter_is_documented():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "eval.md").read_text()
    from dataclasses import fields

    for cls in (SceneModel, DetectorModel):
        for f in fields(cls):
            assert f"`{f.name}`" in doc, f"{cls.__name__}.{f.name} missing from docs/eval.md"
            assert f.name in (cls.__doc__ or ""), f"{cls.__name__}.{f.name} missing from the docstring"


def test_formation_keys_off_draw_nothing(split):
    """Formation parameters only act with formation_fraction > 0: easy and hard scenes are unchanged by them."""
    hard = PROFILES["hard"].scene
    other = replace(hard, formation_size=(2, 3), formation_spacing=(5.0, 6.0), formation_wobble=1.0)
    traj = load_trajectories(split)
    a, _ = build_scene(np.random.default_rng(4), traj, hard, 8)
    b, _ = build_scene(np.random.default_rng(4), traj, other, 8)
    np.testing.assert_array_equal(a, b)


def test_dense_profile_flies_80_plus_targets_in_formations(tmp_path):
    split = make_split(tmp_path, n=10, length=320)
    names = generate_scenes(tmp_path / "out", split, "dense", 1, seed=2, n_frames=300)
    gt = np.loadtxt(tmp_path / "out" / names[0] / "gt" / "gt.txt", delimiter=",")
    per_frame = np.bincount(gt[:, 0].astype(int))[1:]
    assert len(per_frame) == 300 and per_frame.min() >= 80  # at least 80 targets in every frame
    meta = json.loads((tmp_path / "out" / names[0] / "scene.json").read_text())["targets"]
    formations = {}
    for tid, t in enumerate(meta, start=1):
        if "formation" in t:
            formations.setdefault(t["formation"]["index"], []).append((tid, t["formation"]))
    in_formation = sum(len(v) for v in formations.values())
    assert in_formation >= 0.6 * len(meta) and {f["kind"] for v in formations.values() for _, f in v} == {"grid",
                                                                                                         "line"}
    # members keep the pattern spacing, squeezed linearly over time: neighbours about spacing * factor apart
    centres = {}
    for f, tid, x, y, w, h in gt[:, :6]:
        centres[(int(f), int(tid))] = (x + w / 2, y + h / 2)
    checked = 0
    for members in formations.values():
        spacing, squeeze = members[0][1]["spacing_px"], members[0][1]["squeeze"]
        for frame in (1, 300):
            pts = np.array([centres[(frame, tid)] for tid, _ in members if (frame, tid) in centres])
            if len(pts) < 2:
                continue
            d = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(pts)) * 1e9
            expected = spacing * (1 + (squeeze - 1) * (frame - 1) / 299)
            assert np.median(d.min(axis=1)) == pytest.approx(expected, rel=0.35)
            checked += 1
    assert checked >= 4
    # merging and splitting both occur, and boxes are about 10 px
    squeezes = [v[0][1]["squeeze"] for v in formations.values()]
    assert min(squeezes) < 1 < max(squeezes)
    assert 8 <= np.median(np.sqrt(gt[:, 4] * gt[:, 5])) <= 12


def test_dense_profile_has_crossing_streams_and_close_pairs(tmp_path):
    split = make_split(tmp_path, n=10, length=320)
    names = generate_scenes(tmp_path / "out", split, "dense", 1, seed=3, n_frames=300)
    meta = json.loads((tmp_path / "out" / names[0] / "scene.json").read_text())["targets"]
    offsets = [tuple(t["offset"]) for t in meta if "formation" in t]
    n_formations = len({t["formation"]["index"] for t in meta if "formation" in t})
    assert len(set(offsets)) == n_formations  # one translation per formation: it moves as a unit
    gt = np.loadtxt(tmp_path / "out" / names[0] / "gt" / "gt.txt", delimiter=",")
    free = [tid for tid, t in enumerate(meta, start=1) if "formation" not in t]
    by_frame = {}
    for f, tid, x, y, w, h in gt[:, :6]:
        if int(tid) in free:
            by_frame.setdefault(int(f), []).append((x + w / 2, y + h / 2, np.sqrt(w * h)))
    closest = min(np.min(np.linalg.norm(np.array(p)[:, None, :2] - np.array(p)[None, :, :2], axis=2)
                         + np.eye(len(p)) * 1e9) / np.median(np.array(p)[:, 2]) for p in by_frame.values()
                  if len(p) > 1)
    assert closest < 2  # crossing pairs pass within 2 box sides of each other
