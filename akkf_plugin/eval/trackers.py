"""Build a tracker by name, Ultralytics or BoxMOT, behind one ``update((N, 6) dets) -> (M, 8) rows`` interface.

Names:

- An Ultralytics tracker config: a packaged name (``akkf.yaml``, ``botsort_tfps.yaml``...), a stock Ultralytics
  name (``botsort.yaml``, ``bytetrack.yaml``, ``ocsort.yaml``) or a YAML path; built by
  :func:`akkf_plugin.runner.build_tracker`, overrides are YAML keys. No image is passed (no GMC, no ReID).
- ``bm:<name>``: a BoxMOT 25 tracker (``bm:botsort``, ``bm:bytetrack``, ``bm:ocsort``, ``bm:akkf`` once
  registered) built with ``boxmot.create_tracker(TrackerSpec(name, options=...))``. Overrides are BoxMOT option
  keys. Evaluation on detections only has no pixels, so each update gets an all-zeros uint8 BGR frame, and appearance
  embeddings and camera-motion compensation are switched off by default where the tracker has those options
  (``use_embeddings: False``, ``use_cmc: False``, ``cmc_off: True``); pass an override to change that.

Both kinds return rows ``x1, y1, x2, y2, track_id, conf, cls, det_idx`` (pixels).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ("BOXMOT_PREFIX", "TrackerAdapter", "make_tracker")

BOXMOT_PREFIX = "bm:"
# Options switched off for BoxMOT trackers when there are no real pixels (applied only where the tracker has them).
BOXMOT_NO_PIXELS = {"use_embeddings": False, "use_cmc": False, "cmc_off": True}


class TrackerAdapter:
    """A built tracker plus the call that feeds it one frame.

    Attributes:
        name: The tracker name it was built from.
        tracker: The underlying Ultralytics or BoxMOT tracker object.
    """

    def __init__(self, name: str, tracker: Any, kind: str, frame_size: tuple[int, int]) -> None:
        self.name, self.tracker, self.kind = name, tracker, kind
        self.height, self.width = frame_size
        self._image = np.zeros((self.height, self.width, 3), dtype=np.uint8) if kind == "boxmot" else None

    def prepare(self, dets: np.ndarray) -> Any:
        """The tracker's input for one frame's (N, 6) ``x1, y1, x2, y2, conf, cls`` array (done outside timing)."""
        if self.kind == "boxmot":
            return np.asarray(dets, dtype=np.float32).reshape(-1, 6)
        from ..runner import to_boxes

        return to_boxes(dets, (self.height, self.width))

    def update(self, prepared: Any, image: np.ndarray | None = None) -> np.ndarray:
        """Advance one frame with the output of :meth:`prepare`; returns (M, 8) float rows (see module docstring).

        ``image``: the frame's (H, W, 3) uint8 BGR pixels where the sequence has them (labelled videos): Ultralytics
        trackers then run their camera-motion compensation as in ``model.track()``; None: no image-based steps.
        """
        out = self.tracker.update(prepared, self._image if image is None or self.kind == "boxmot" else image)
        return np.asarray(out, dtype=float).reshape(-1, 8) if len(out) else np.zeros((0, 8))


def _boxmot_tracker(name: str, overrides: Mapping[str, Any]) -> Any:
    """A BoxMOT tracker from its registry name and option overrides."""
    from boxmot import create_tracker
    from boxmot.trackers.config import load_tracker_config
    from boxmot.trackers.registry import get_tracker_definition
    from boxmot.trackers.specs import TrackerSpec

    definition = get_tracker_definition(name)
    defaults = load_tracker_config(definition.config_name or definition.name, None, {})
    options = {k: v for k, v in BOXMOT_NO_PIXELS.items() if k in defaults}
    options.update(overrides)
    return create_tracker(TrackerSpec(name=name, options=tuple(sorted(options.items()))))


def make_tracker(name: str, overrides: Mapping[str, Any] | None = None,
                 frame_size: tuple[int, int] = (512, 640)) -> TrackerAdapter:
    """Build the tracker called ``name`` (see module docstring) for frames of ``(height, width)`` pixels."""
    overrides = dict(overrides or {})
    if name.startswith(BOXMOT_PREFIX):
        return TrackerAdapter(name, _boxmot_tracker(name[len(BOXMOT_PREFIX):], overrides), "boxmot", frame_size)
    from ..runner import build_tracker

    return TrackerAdapter(name, build_tracker(name, **overrides), "ultralytics", frame_size)
