"""Run any Ultralytics tracker config (this package's or the stock ones) on detection arrays, without a model.

Used by the benchmarks, the evaluation tools and the tests: the tracker sees exactly what ``model.track()`` gives it
(an Ultralytics ``Boxes`` of the frame's detections).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ("build_tracker", "load_tracker_config", "mot_rows", "run_tracker", "to_boxes")


def load_tracker_config(tracker: str | Path, **overrides: Any):
    """Parse a tracker YAML (a path, or a packaged / Ultralytics config name) into Ultralytics' namespace."""
    from ultralytics.utils import YAML, IterableSimpleNamespace
    from ultralytics.utils.checks import check_yaml

    from .integrations.ultralytics_callbacks import resolve_tracker

    cfg = YAML.load(check_yaml(resolve_tracker(str(tracker))))
    cfg.update(overrides)
    return IterableSimpleNamespace(**cfg)


def _tracker_class(cfg: Any, tracker: str | Path) -> type:
    """The Ultralytics tracker class of a parsed config's ``tracker_type``; ValueError naming the known ones."""
    import ultralytics.trackers.track as track

    from .registry import register_ultralytics

    register_ultralytics(track)
    tracker_type = getattr(cfg, "tracker_type", None)
    if tracker_type not in track.TRACKER_MAP:
        raise ValueError(f"unknown tracker_type '{tracker_type}' in {tracker}; known: {sorted(track.TRACKER_MAP)}")
    return track.TRACKER_MAP[tracker_type]


def check_tracker_config(tracker: str | Path, **overrides: Any) -> None:
    """Check a tracker config without building the tracker (no weights are loaded); errors name the file.

    Raises:
        ValueError: An unknown ``tracker_type``; :class:`~akkf_plugin.config.ConfigError` (a ValueError): a bad key or
            value of an akkf-plugin tracker.
    """
    cfg = load_tracker_config(tracker, **overrides)
    cls = _tracker_class(cfg, tracker)
    if hasattr(cls, "config_class"):
        cls.config_class.from_mapping(vars(cfg), source=Path(str(tracker)).name)


def build_tracker(tracker: str | Path, **overrides: Any):
    """Build the tracker a config names (``akkf.yaml``, ``botsort.yaml``, a path...), with optional key overrides."""
    cfg = load_tracker_config(tracker, **overrides)
    return _tracker_class(cfg, tracker)(args=cfg)


def to_boxes(dets: np.ndarray, orig_shape: tuple[int, int] = (512, 640)):
    """Ultralytics ``Boxes`` from an (N, 6) array ``x1, y1, x2, y2, conf, cls`` (pixels)."""
    from ultralytics.engine.results import Boxes

    dets = np.asarray(dets, dtype=np.float32)
    if dets.ndim != 2 or dets.shape[1] != 6:
        raise ValueError(f"detections must have shape (N, 6) as x1, y1, x2, y2, conf, cls; got {dets.shape}")
    return Boxes(dets, orig_shape)


def run_tracker(
    tracker: Any, frames: Iterable[np.ndarray], orig_shape: tuple[int, int] = (512, 640), images: Iterable | None = None
) -> Iterator[np.ndarray]:
    """Feed one (N, 6) detection array per frame to ``tracker.update``; yields its (M, 8) output rows per frame."""
    images = iter(images) if images is not None else None
    for dets in frames:
        img = next(images) if images is not None else None
        yield tracker.update(to_boxes(dets, orig_shape), img)


def mot_rows(tracks: np.ndarray, frame: int) -> np.ndarray:
    """Tracker rows (M, >= 6) ``x1, y1, x2, y2, id, conf, ...`` -> (M, 7) MOT ``frame, id, x, y, w, h, conf``.

    ``frame`` is 1-based; boxes become top-left ``x, y, w, h`` in pixels (coasted rows included).
    """
    t = np.asarray(tracks, dtype=np.float64)
    t = t.reshape(-1, t.shape[-1] if t.size else 8)
    return np.column_stack([np.full(len(t), frame), t[:, 4], t[:, :2], t[:, 2:4] - t[:, :2], t[:, 5]])
