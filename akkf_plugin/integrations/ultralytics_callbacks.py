"""Ultralytics tracking callbacks, extended for this package's trackers.

``ultralytics.trackers.track.register_tracker`` registers the module functions ``on_predict_start`` and
``on_predict_postprocess_end`` by looking them up in that module each call. :func:`patch` replaces both names with
the wrappers below (keeping the originals on the module as ``_akkf_original_*``); for the stock trackers the wrappers
change nothing.

- :func:`on_predict_start`: resolves a bare config name (``tracker="akkf.yaml"``) to the packaged file unless a file
  of that name exists (as given, or in the working directory), then runs the original.
- :func:`on_predict_postprocess_end`: for this package's trackers, builds each frame's ``Results`` from the tracker
  rows itself, because the original indexes detections by the last column and a coasted row (``det_idx = -1``) has
  no detection. Coasted boxes get an all-zero mask, zero keypoints and zero ``feats`` (appearance features, when
  the detector gave them; ``feats`` stays Ultralytics' empty list on a frame without detections), and
  ``result.coasted`` (bool array, one per box) tells them apart.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch
from ultralytics.engine.results import Results

from ..packaged import packaged_config

__all__ = ("TrackedResults", "on_predict_postprocess_end", "on_predict_start", "patch", "resolve_tracker")


class TrackedResults(Results):
    """``Results`` of a tracked frame whose ``coasted`` (bool array, one per box) survives copies.

    ``.cpu()``, ``.to()``, ``.numpy()`` and indexing build a new object holding Ultralytics' own fields only.
    """

    @classmethod
    def of_frame(cls, result: Results) -> TrackedResults:
        """An empty ``TrackedResults`` of the frame of ``result``: its image, path, names, speed and save folder."""
        new = cls(orig_img=result.orig_img, path=result.path, names=result.names, speed=result.speed)
        new.save_dir = result.save_dir
        new.coasted = np.zeros(0, bool)
        return new

    def new(self) -> TrackedResults:
        """An empty ``TrackedResults`` of the same frame (Ultralytics' ``new``)."""
        return self.of_frame(self)

    def _apply(self, fn: str, *args, **kwargs) -> TrackedResults:
        result = super()._apply(fn, *args, **kwargs)
        coasted = getattr(self, "coasted", np.zeros(0, bool))
        if fn == "__getitem__":
            idx = args[0].cpu().numpy() if isinstance(args[0], torch.Tensor) else args[0]
            result.coasted = np.atleast_1d(coasted[idx])
        else:
            result.coasted = coasted.copy()
        return result


def resolve_tracker(tracker: str) -> str:
    """Path of a tracker YAML: a file that exists as given wins, then a packaged config of that name, else unchanged."""
    if Path(tracker).is_file():
        return tracker
    packaged = packaged_config(tracker)
    return str(packaged) if packaged is not None else tracker


def _module():
    import ultralytics.trackers.track as track

    return track


def on_predict_start(predictor, persist: bool = False) -> None:
    """Resolve packaged tracker config names, then initialize the trackers as Ultralytics does."""
    name = predictor.args.tracker
    if predictor.args.mode == "track" and isinstance(name, (str, os.PathLike)):
        # Only for the original's lookup: Ultralytics rebuilds the predictor (and its trackers) whenever the
        # `tracker` argument changes between calls, so the user's value is restored afterwards.
        predictor.args.tracker = resolve_tracker(os.fspath(name))
    try:
        _module()._akkf_original_on_predict_start(predictor, persist=persist)
    finally:
        predictor.args.tracker = name


def on_predict_postprocess_end(predictor, persist: bool = False) -> None:
    """Update the trackers with this frame's detections and replace ``predictor.results`` by the tracked boxes."""
    if predictor.args.mode != "track" or not getattr(predictor.trackers[0], "marks_coasted", False):
        _module()._akkf_original_on_predict_postprocess_end(predictor, persist=persist)
        return
    is_obb = predictor.args.task == "obb"
    is_stream = predictor.dataset.mode == "stream"
    for i, result in enumerate(predictor.results):
        slot = i if is_stream else 0
        tracker = predictor.trackers[slot]
        if not persist and predictor.vid_path[slot] != result.path:
            tracker.reset()
            predictor.vid_path[slot] = result.path
        src = result.obb if is_obb else result.boxes
        tracks = tracker.update(src.cpu().numpy(), result.orig_img, feats=getattr(result, "feats", None))
        predictor.results[i] = tracked_results(result, tracks, is_obb, src.data.device)


def tracked_results(result, tracks: np.ndarray, is_obb: bool, device) -> object:
    """A ``Results`` holding the tracker rows ``tracks`` (M, 8) (or (M, 9) for OBB), with masks/keypoints carried over.

    Rows with ``det_idx = -1`` are coasted: predicted boxes with no detection, so no mask or keypoints.
    """
    idx = tracks[:, -1].astype(int) if len(tracks) else np.zeros(0, int)
    coasted = idx < 0
    new = TrackedResults.of_frame(result)
    new.update(**{"obb" if is_obb else "boxes": torch.as_tensor(tracks[:, :-1], device=device)})
    found = torch.as_tensor(np.flatnonzero(~coasted), device=device)
    det_idx = torch.as_tensor(idx[~coasted], device=device)

    def per_box(data: torch.Tensor) -> torch.Tensor:
        """Rows of per-detection ``data`` reordered to the tracked boxes; zero for coasted ones."""
        rows = data.new_zeros((len(idx), *data.shape[1:]))
        rows[found] = data[det_idx]
        return rows

    if result.masks is not None:
        new.update(masks=per_box(result.masks.data))
    if result.keypoints is not None:
        new.update(keypoints=per_box(result.keypoints.data))
    feats = getattr(result, "feats", None)  # appearance features of the detections (ReID with ``model: auto``)
    if isinstance(feats, torch.Tensor):  # one row per box as the boxes now are
        new.feats = per_box(feats)
    elif feats is not None:  # Ultralytics' ``[]`` for a frame without boxes: no features, also for coasted boxes
        new.feats = []
    new.coasted = coasted
    return new


def patch(track_module) -> None:
    """Install the two wrappers in ``ultralytics.trackers.track``; repeating it is harmless."""
    if getattr(track_module, "_akkf_original_on_predict_start", None) is None:
        track_module._akkf_original_on_predict_start = track_module.on_predict_start
        track_module._akkf_original_on_predict_postprocess_end = track_module.on_predict_postprocess_end
    track_module.on_predict_start = on_predict_start
    track_module.on_predict_postprocess_end = on_predict_postprocess_end
