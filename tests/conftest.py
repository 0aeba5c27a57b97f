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


@pytest.fixture
def make_tracker():
    """Build a tracker from a packaged/stock config name with key overrides (GMC off: no images here)."""
    from akkf_plugin.runner import build_tracker

    def _make(name: str = "akkf.yaml", **overrides):
        overrides.setdefault("gmc_method", "none") if "bytetrack" not in name else None
        return build_tracker(name, **overrides)

    return _make
