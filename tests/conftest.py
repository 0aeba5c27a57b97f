"""Shared fixtures: offline Ultralytics, scripted detections."""

from __future__ import annotations

import os

os.environ.setdefault("YOLO_OFFLINE", "1")  # never try to download anything

import numpy as np
import pytest


def box(xc: float, yc: float, w: float, h: float, conf: float = 0.9, cls: float = 0.0) -> list[float]:
    """One detection row ``x1, y1, x2, y2, conf, cls`` from a centre box."""
    return [xc - w / 2, yc - h / 2, xc + w / 2, yc + h / 2, conf, cls]


def frames_from(rows_per_frame: list[list[list[float]]]) -> list[np.ndarray]:
    """(N, 6) float arrays from per-frame lists of rows."""
    return [np.asarray(rows, dtype=np.float32).reshape(-1, 6) for rows in rows_per_frame]


def boxmot_tracker(name: str = "akkf", **options):
    """A BoxMOT tracker from its factory, CMC off unless asked (no images here); skips without the boxmot extra."""
    pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
    from boxmot.trackers import TrackerSpec, create_tracker

    return create_tracker(TrackerSpec(name, options=tuple(sorted({"use_cmc": False, **options}.items()))))


def with_embeddings(dets: np.ndarray, k: int):
    """BoxMOT ``Detections`` of (N, 6) rows with a fixed 16-D embedding per row (seeded by the row's position)."""
    import torch
    from boxmot.structures import Boxes, Detections

    rng = np.random.default_rng(np.round(dets[:, 0] / 50).astype(int) % 97 + 1)
    emb = rng.random((len(dets), 16)).astype(np.float32)
    return Detections(
        geometry=Boxes(torch.as_tensor(dets[:, :4], dtype=torch.float32)),
        scores=torch.as_tensor(dets[:, 4], dtype=torch.float32),
        class_ids=torch.as_tensor(dets[:, 5], dtype=torch.int64),
        sample_id=f"s{k}",
        embeddings=torch.as_tensor(emb),
    )


def make_split(root, n: int = 5, length: int = 80):
    """A tiny fake Anti-UAV410 split of smooth 30x24 px trajectories under ``root/train``; returns its path."""
    split = root / "train"
    split.mkdir(parents=True)
    t = np.arange(length)
    for i in range(n):
        rows = np.column_stack([200 + 40 * np.sin(t / 20 + i), 200 + 30 * np.cos(t / 25 + i),
                                np.full(length, 30.0), np.full(length, 24.0)])
        np.savetxt(split / f"seq{i}.txt", rows, fmt="%.2f", delimiter=",")
    return split


@pytest.fixture(scope="session")
def tiny_scenes(tmp_path_factory):
    """Two generated easy scenes of 40 frames (MOTChallenge folders with det.txt and gt.txt)."""
    from akkf_plugin.eval.scenes import generate_scenes

    root = tmp_path_factory.mktemp("tiny_scenes")
    generate_scenes(root / "data", make_split(root), "easy", 2, seed=0, n_frames=40)
    return root / "data"


@pytest.fixture
def make_tracker():
    """Build a tracker from a packaged/stock config name with key overrides (GMC off: no images here)."""
    from akkf_plugin.runner import build_tracker

    def _make(name: str = "akkf.yaml", **overrides):
        overrides.setdefault("gmc_method", "none") if "bytetrack" not in name else None
        return build_tracker(name, **overrides)

    return _make
