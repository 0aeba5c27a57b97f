"""BSB submissions: first-frame initialization keeps the given IDs; file and zip layout; the bsb command."""

from __future__ import annotations

import subprocess
import sys
import zipfile

import numpy as np
import pytest

from akkf_plugin.bsb_submission import (
    find_sequences,
    init_from_labels,
    read_first_frame_labels,
    track_sequence,
    write_submission,
)
from akkf_plugin.detectors import HotSpotDetector
from akkf_plugin.runner import build_tracker, to_boxes
from akkf_plugin.synthetic import make_swarm_clip


@pytest.fixture(scope="module")
def clip():
    return make_swarm_clip(n_frames=12, n_targets=4, seed=5)


def labels_of(clip, ids=(7, 3, 42, 15)):
    """Frame-1 ground truth with the IDs replaced by ``ids`` (not 1..K, so a kept ID is no coincidence)."""
    g = clip.gt_in_frame(1)[:, :6].copy()
    g[:, 1] = ids[: len(g)]
    return g


@pytest.mark.parametrize("config", ["akkf.yaml", "botsort.yaml", "bytetrack.yaml"])
def test_first_frame_tracks_take_the_label_ids(clip, config):
    tracker = build_tracker(config)
    labels = labels_of(clip)
    init_from_labels(tracker, labels, clip.frames[0])
    tracks = {t.track_id: t for t in tracker.tracked_stracks}
    assert set(tracks) == set(labels[:, 1].astype(int))
    for row in labels:
        t = tracks[int(row[1])]
        assert t.is_activated  # confirmed at once: visible in the output even with TFPS
        np.testing.assert_allclose(t.tlwh, row[2:6], atol=1e-3)
    # the next frame: the same targets keep their IDs, a new object gets an ID above every label ID
    g2 = clip.gt_in_frame(2)
    g2 = g2[np.argsort(g2[:, 1])]
    dets = np.column_stack([g2[:, 2], g2[:, 3], g2[:, 2] + g2[:, 4], g2[:, 3] + g2[:, 5], np.ones(len(g2)),
                            np.zeros(len(g2))])
    dets = np.vstack([dets, [50, 50, 60, 60, 0.9, 0]])
    out = tracker.update(to_boxes(dets, clip.frames[1].shape[:2]), clip.frames[1])
    by_det = {int(r[7]): int(r[4]) for r in out}
    gt_ids = clip.gt_in_frame(1)[:, 1].astype(int).tolist()
    for k, gid in enumerate(g2[:, 1].astype(int)):
        assert by_det[k] == int(labels[gt_ids.index(gid), 1])
    newborn = [t for t in tracker.tracked_stracks if t.start_frame == 2]
    assert newborn and all(t.track_id > labels[:, 1].max() for t in newborn)


def test_track_sequence_rows(clip):
    labels = labels_of(clip)
    rows = track_sequence(HotSpotDetector(), build_tracker("akkf.yaml"), clip.frames, labels)
    assert rows.shape[1] == 9 and np.all(rows[:, 6:] == 1)
    f1 = rows[rows[:, 0] == 1]
    np.testing.assert_array_equal(f1[:, :6], labels)
    assert rows[:, 0].min() == 1 and rows[:, 0].max() == len(clip)
    f3 = rows[rows[:, 0] == 3]  # before this clip's occlusion and crossings
    assert set(f3[:, 1].astype(int)) >= set(labels[:, 1].astype(int))  # all four targets keep their IDs
    new_ids = set(rows[:, 1].astype(int)) - set(labels[:, 1].astype(int))
    assert all(i > labels[:, 1].max() for i in new_ids)


def test_read_labels_spaces_commas_and_errors(tmp_path):
    p = tmp_path / "s.txt"
    p.write_text("1 5 10 20 8 7 1 1 1\n1,9,30,40,9,8,1,1,1\n2,5,11,20,8,7,1,1,1\n")
    labels = read_first_frame_labels(p)
    assert labels.tolist() == [[1, 5, 10, 20, 8, 7], [1, 9, 30, 40, 9, 8]]
    p.write_text("1,5,10,20,8,7\n1,5,30,40,9,8\n")
    with pytest.raises(ValueError, match="repeated IDs"):
        read_first_frame_labels(p)
    p.write_text("2,5,10,20,8,7\n")
    with pytest.raises(ValueError, match="no rows for frame 1"):
        read_first_frame_labels(p)
    with pytest.raises(FileNotFoundError, match="nope.txt"):
        read_first_frame_labels(tmp_path / "nope.txt")


def test_submission_files_and_flat_zip(tmp_path):
    rows = {"seqA": np.array([[1, 3, 1.5, 2.25, 10, 9, 1, 1, 1], [2, 3, 2.5, 2.25, 10, 9, 1, 1, 1]]),
            "seqB": np.zeros((0, 9))}
    archive = write_submission(rows, tmp_path / "out")
    with zipfile.ZipFile(archive) as z:
        assert sorted(z.namelist()) == ["seqA.txt", "seqB.txt"]
        assert z.read("seqA.txt").decode().splitlines() == ["1,3,1.50,2.25,10.00,9.00,1,1,1",
                                                            "2,3,2.50,2.25,10.00,9.00,1,1,1"]


def make_bsb_tree(root, clip_seeds=((("s01", 5)), ("s02", 6))):
    """``root/TestImages/<seq>/`` frames and ``root/TestLabels_FirstFrameOnly/<seq>.txt`` frame-1 labels."""
    for seq, seed in clip_seeds:
        c = make_swarm_clip(n_frames=8, n_targets=3, seed=seed)
        c.write_images(root / "TestImages" / seq)
        g = c.gt_in_frame(1).copy()
        g[:, 1] += 100
        (root / "TestLabels_FirstFrameOnly").mkdir(parents=True, exist_ok=True)
        np.savetxt(root / "TestLabels_FirstFrameOnly" / f"{seq}.txt", g, fmt="%g", delimiter=",")
    return root


def test_find_sequences(tmp_path):
    make_bsb_tree(tmp_path)
    assert list(find_sequences(tmp_path / "TestImages")) == ["s01", "s02"]


@pytest.mark.slow
def test_bsb_command_end_to_end(tmp_path):
    make_bsb_tree(tmp_path / "data")
    out = tmp_path / "sub"
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "bsb", "--data", str(tmp_path / "data"), "--out",
                        str(out), "--no-progress"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with zipfile.ZipFile(out / "submission.zip") as z:
        assert sorted(z.namelist()) == ["s01.txt", "s02.txt"]
    for seq in ("s01", "s02"):
        rows = np.loadtxt(out / f"{seq}.txt", delimiter=",", ndmin=2)
        labels = np.loadtxt(tmp_path / "data" / "TestLabels_FirstFrameOnly" / f"{seq}.txt", delimiter=",", ndmin=2)
        np.testing.assert_allclose(rows[rows[:, 0] == 1][:, :6], labels[:, :6], atol=0.01)
        assert rows[:, 0].max() == 8 and rows.shape[1] == 9


def test_bsb_command_missing_labels_is_a_one_line_error(tmp_path, capsys):
    from akkf_plugin.cli import main

    make_bsb_tree(tmp_path)
    (tmp_path / "TestLabels_FirstFrameOnly" / "s02.txt").unlink()
    assert main(["bsb", "--data", str(tmp_path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("akkf bsb: error:") and "s02.txt" in err and "\n" not in err


def test_video_sequences_are_found_and_tracked(tmp_path):
    c = make_swarm_clip(n_frames=6, n_targets=2, seed=8)
    c.write_video(tmp_path / "TestImages" / "v01.mp4")
    seqs = find_sequences(tmp_path / "TestImages")
    assert list(seqs) == ["v01"]
    from akkf_plugin.detectors import iter_source

    frames = [f for _, f, _ in iter_source(str(seqs["v01"]))]
    rows = track_sequence(HotSpotDetector(), build_tracker("akkf.yaml"), frames, labels_of(c, ids=(21, 9)))
    assert rows[:, 0].max() == 6 and set(rows[rows[:, 0] == 2][:, 1].astype(int)) >= {21, 9}
