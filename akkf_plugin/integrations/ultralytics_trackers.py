"""AKKF and the TFPS / predictive-coasting hooks as Ultralytics trackers.

- :class:`AKKF`: Ultralytics' BoT-SORT with the :class:`~akkf_plugin.kalman.AKKFKalmanFilter` in every step,
  including the batched prediction, plus the hooks.
- :class:`BoTSORTHooks`, :class:`ByteTrackHooks`: the stock trackers and stock filters, plus the hooks, so the
  paper's baselines and ablation rows are configs.

Output rows are Ultralytics' ``[x1, y1, x2, y2, track_id, score, cls, det_idx]`` (float32); a coasted track has
``det_idx = -1`` and its predicted box.

Per-frame warnings (Ultralytics' GMC on textureless frames, rows dropped for NaN/inf) are counted per tracker in
``tracker.warning_tally`` (:mod:`akkf_plugin.console`): the 1st, 10th, 100th... of each kind is shown, or one and a
summary inside the ``akkf`` commands.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from ultralytics.trackers.basetrack import TrackState
from ultralytics.trackers.bot_sort import BOTSORT, BOTrack
from ultralytics.trackers.byte_tracker import BYTETracker
from ultralytics.trackers.utils import matching
from ultralytics.trackers.utils.stracks import (
    joint_stracks,
    multi_gmc,
    parse_bboxes,
    remove_duplicate_stracks,
    sub_stracks,
)
from ultralytics.utils import LOGGER
from ultralytics.utils.metrics import bbox_ioa

from ..association import (
    drop_duplicates,
    first_stage_assignment,
    gating_applies,
    linear_assignment,
    overlapping_pairs,
    pool_cost,
)
from ..config import AKKFConfig, BoTSORTHooksConfig, ByteTrackHooksConfig
from ..console import WarningTally
from ..detectors.thermal.motion import PhaseCorrelationMotion
from ..kalman import AKKFKalmanFilter, predict_pool, predicted_states, update_matched
from ..pipeline import select_output_tracks
from .lazy import LazyObjects

__all__ = ("AKKF", "AKKFTrack", "BoTSORTHooks", "ByteTrackHooks")

_REPEATS_NOTE = "[akkf: repeats counted in tracker.warning_tally, the 10th, 100th... shown; AKKF_VERBOSE=1: each]"


class AKKFTrack(BOTrack):
    """Ultralytics' ``BOTrack`` with its box properties in scalar arithmetic (they are read per track every frame).

    ``tlwh``, ``xyxy`` and ``xywh`` of a track with a state are computed from ``mean[:4]`` in Python floats, the same
    IEEE double operations in the same order as ``BOTrack``'s slice arithmetic, so the values are identical; they cost
    a fifth. A detection (no state yet) returns BOTrack's values of its own box.
    """

    def _corner_box(self) -> tuple[float, float, float, float]:
        """``left, top, w, h`` of the state's box in Python floats (``BOTrack.tlwh``'s arithmetic)."""
        x, y, w, h = self.mean[:4].tolist()
        return x - w / 2, y - h / 2, w, h

    @property
    def tlwh(self) -> np.ndarray:
        """Box ``(left, top, w, h)``."""
        if self.mean is None:
            return self._tlwh.copy()  # a detection: its own box, as BOTrack
        return np.array(self._corner_box())

    @property
    def xyxy(self) -> np.ndarray:
        """Box ``(x1, y1, x2, y2)``."""
        if self.mean is None:
            return super().xyxy
        left, top, w, h = self._corner_box()
        return np.array((left, top, left + w, top + h))

    @property
    def xywh(self) -> np.ndarray:
        """Box ``(xc, yc, w, h)`` as ``BOTrack`` derives it from ``tlwh``."""
        if self.mean is None:
            return super().xywh
        left, top, w, h = self._corner_box()
        return np.array((left + w / 2, top + h / 2, w, h))


class BuiltDetections(LazyObjects):
    """A stage's M detections (:class:`AKKFTrack`) from :meth:`AKKF._bulk_tracks`, each object built when first read.

    Issue 29: most detections of a frame are matched, and a matched detection is read only for its box, score, class
    and index, which :meth:`AKKF._apply_matches` takes from the arrays here; the objects are built for the detections a
    stage reads as objects (the unconfirmed stage, births, Ultralytics' own steps). Object ``k`` is the one BOTrack's
    constructor gives row ``k``: the ``template`` attributes with its own ``_tlwh`` (float32), score, class and index;
    once built it is kept, so every reader sees one object.

    ``boxes`` (M, 4): the centre boxes as :meth:`PipelineHooks._detection_boxes` forms them from ``_tlwh``;
    ``scores`` (M,): the ``score`` values (None where the scores were not a NumPy array). Read-only.
    """

    __slots__ = ("_classes", "_index", "_scores", "_template", "_tlwh", "boxes", "scores")

    def __init__(self, tlwh: np.ndarray, scores: Any, classes: Any, index: list, template: dict) -> None:
        super().__init__(len(tlwh))
        self._tlwh, self._scores, self._classes, self._index, self._template = tlwh, scores, classes, index, template
        self.boxes = _centre_boxes(tlwh)
        self.scores = scores if isinstance(scores, np.ndarray) else None

    def _build(self, k: int) -> AKKFTrack:
        track, attrs = AKKFTrack.__new__(AKKFTrack), self._template.copy()
        attrs["_tlwh"], attrs["score"], attrs["cls"], attrs["idx"] = (
            self._tlwh[k], self._scores[k], self._classes[k], self._index[k])
        track.__dict__ = attrs
        return track

    def __add__(self, other: Any) -> list:
        """A list of these detections, then ``other``'s (as ``+`` of the list ``init_track`` returns in Ultralytics)."""
        return [*self, *other]

    def __radd__(self, other: Any) -> list:
        return [*other, *self]

    def values(self, cols: np.ndarray) -> tuple | None:
        """``(scores, classes, indices)`` of the detections ``cols`` (K,) from the arrays; None once any is built.

        A built detection is an object its readers may change: then its own attributes are read.
        """
        built = self._objects
        picked = cols.tolist()
        if any(built[j] is not None for j in picked):
            return None
        return tuple(v[cols] if isinstance(v, np.ndarray) else [v[j] for j in picked]
                     for v in (self._scores, self._classes, self._index))


def _centre_boxes(tlwh: Any) -> np.ndarray:
    """``BOTrack``'s measurement (its ``tlwh_to_xywh``, in float64) of K detections' ``_tlwh``: (K, 4) ``xc, yc, w, h``.

    ``tlwh`` is a (K, 4) array or a list of K boxes.
    """
    xywh = np.array(tlwh, dtype=np.float64).reshape(-1, 4)
    xywh[:, :2] += xywh[:, 2:] / 2
    return xywh


def _corners(xywh: np.ndarray) -> np.ndarray:
    """``BOTrack.xyxy`` of (K, 4) centre boxes, its arithmetic for all rows at once, as float32 (``iou_distance``)."""
    top_left = xywh[:, :2] - xywh[:, 2:] / 2
    return np.ascontiguousarray(np.concatenate([top_left, top_left + xywh[:, 2:]], axis=1), dtype=np.float32)


class PipelineHooks:
    """Mixin for Ultralytics' BYTETracker family: config validation, input sanitizing, TFPS and coasting.

    Class attribute ``config_class`` names the validated dataclass of the tracker's YAML keys.
    """

    config_class: type = ByteTrackHooksConfig
    xywh_state = False  # whether track.mean[:4] is the centre box (xc, yc, w, h): True for the BoT-SORT family
    marks_coasted = True  # tells akkf_plugin's Ultralytics callbacks that det_idx = -1 rows are coasted boxes

    def __init__(self, args: Any) -> None:
        # args: Ultralytics' IterableSimpleNamespace of the YAML keys (the stock trackers read them as attributes)
        self.config = self.config_class.from_mapping(vars(args), source=f"{type(self).__name__} config")
        for key in self.config_class.keys():  # a partial YAML is complete: the stock classes read every key
            if key not in vars(args):
                setattr(args, key, getattr(self.config, key))
        self._oriented = False  # whether this frame's detections are oriented boxes (OBB)
        self.warning_tally = WarningTally("decades", defer=True, note=_REPEATS_NOTE)
        gmc = getattr(args, "gmc_method", None)
        # gmc_method "phase" (AKKF): this package's camera motion (_pre_first_associate); Ultralytics' GMC runs none
        self.camera_motion = PhaseCorrelationMotion() if gmc == "phase" else None
        if self.camera_motion is not None:
            args.gmc_method = None
        try:
            super().__init__(args)
        finally:
            if self.camera_motion is not None:
                args.gmc_method = gmc

    def reset(self) -> None:
        """The stock reset, and this package's camera-motion estimate (``gmc_method: phase``) forgets its frame."""
        super().reset()
        if self.camera_motion is not None:
            self.camera_motion.reset()

    @classmethod
    def setup_predictor(cls, predictor: Any) -> None:  # pragma: no mutate block (predictor wiring, not the core)
        """Set up ReID features for ``with_reid: True``, as Ultralytics does for its own BoT-SORT.

        Ultralytics' ``on_predict_start`` only wires ReID for tracker types it knows by name; it calls this hook
        after building the trackers. With ``model: auto`` the input of the YOLO ``Detect`` head is captured and
        used as the appearance feature; a detector without such a head (end-to-end, RT-DETR, ...) falls back to
        a classification model as the encoder, exactly as the stock tracker does.
        """
        args = predictor.trackers[0].args
        if not getattr(args, "with_reid", False) or getattr(args, "model", "auto") != "auto":
            return
        import torch
        from ultralytics.nn.modules.head import Detect
        from ultralytics.trackers.utils.reid import build_encoder

        net = predictor.model.model
        head = getattr(net, "model", [None])[-1] if isinstance(net, torch.nn.Module) else None
        if isinstance(head, Detect) and not head.end2end:

            def capture_features(module, inputs):
                predictor._feats = list(inputs[0]) if predictor.args.mode == "track" else None

            predictor._hook = head.register_forward_pre_hook(capture_features)
            return
        fallback = "yolo26n-cls.pt"
        LOGGER.info(f"{cls.__name__}: this detector has no reusable Detect features; ReID encoder: {fallback}")
        for tracker in predictor.trackers:
            tracker.args.model = fallback
            tracker.encoder = build_encoder(True, fallback, getattr(args, "device", None))

    def _split_detections(self, results: Any):
        """Split as the stock tracker does, and also drop rows whose box or score is NaN/inf, with a warning.

        The stock split already drops non-positive sizes; dropped rows never reach a track or the filter state.
        """
        self._oriented = hasattr(results, "xywhr")  # OBB detections: see _plain_iou
        high, low, mask_high, mask_low = super()._split_detections(results)
        finite = self._finite_rows(np.asarray(results.data))  # Boxes / OBB rows: coordinates, (track id,) score, class
        if finite is None:
            return high, low, mask_high, mask_low
        mask_high, mask_low = mask_high & finite, mask_low & finite
        return results[mask_high], results[mask_low], mask_high, mask_low

    def _finite_rows(self, data: np.ndarray) -> np.ndarray | None:
        """None when every detection row is finite; else the (N,) mask of the finite ones, with a (counted) warning."""
        finite = np.isfinite(data).all(axis=1)
        if finite.all():
            return None
        with self.warning_tally:  # one line and a count, not one per frame (akkf_plugin.console)
            LOGGER.warning(
                f"{type(self).__name__}: dropped {int((~finite).sum())} detection(s) with NaN/inf coordinates or "
                f"score at rows {np.flatnonzero(~finite).tolist()}"
            )
        return finite

    def _pre_first_associate(self, strack_pool: list, unconfirmed: list, img, results_high) -> None:
        """The stock step (camera-motion compensation), its per-frame GMC warnings counted in ``warning_tally``."""
        with self.warning_tally:
            super()._pre_first_associate(strack_pool, unconfirmed, img, results_high)

    # ----------------------------------------------------------------------------------------------------------
    # Association (issue: 10-pixel targets). With match_metric "iou" and no buffers the stock stages run unchanged.
    # Stages using the configured cost: first (tracked + lost), second (low-score), unconfirmed. Duplicate removal
    # between tracked and lost pools keeps plain IoU: it is about overlapping boxes, not about matching.
    # ----------------------------------------------------------------------------------------------------------
    @property
    def _plain_iou(self) -> bool:
        """Whether the stock stages run: plain IoU configured, or oriented boxes (OBB models).

        Buffers and centre/Mahalanobis gates are axis-aligned; for rotated boxes the stock rotated-box IoU (probiou)
        is used, which a buffer on ``w, h`` alone would contradict.
        """
        c = self.config
        return self._oriented or (c.match_metric == "iou" and c.iou_buffer == 0 and c.iou_buffer_lost == 0)

    def _boxes(self, tracks: list, detections: list) -> tuple[np.ndarray, np.ndarray]:
        """Centre boxes ``xc, yc, w, h`` of tracks (N, 4) and new detections (M, 4)."""
        return self._track_boxes(tracks), self._detection_boxes(detections)

    def _detection_boxes(self, detections: list, rows: np.ndarray | None = None) -> np.ndarray:
        """Centre boxes (M, 4) float64 of detections (or of their ``rows``), as ``BOTrack`` forms its measurement.

        A detection (no state) has ``tlwh`` = a copy of its ``_tlwh``: read without the copies; for
        :class:`BuiltDetections`, their array (read-only).
        """
        boxes = getattr(detections, "boxes", None)  # BuiltDetections: the array
        if boxes is not None:
            return boxes if rows is None else np.take(boxes, rows, axis=0)
        if rows is not None:
            detections = [detections[j] for j in rows.tolist()]
        return _centre_boxes([d._tlwh for d in detections])

    @staticmethod
    def _detection_scores(detections: list) -> np.ndarray:
        """The detections' ``score`` values (M,), as ``np.array`` of them; the array of :class:`BuiltDetections`."""
        scores = getattr(detections, "scores", None)
        return np.array([d.score for d in detections]) if scores is None else scores

    def _track_boxes(self, tracks: list) -> np.ndarray:
        """Centre boxes ``xc, yc, w, h`` (N, 4) of tracks."""
        # XYWH-state tracks (BoT-SORT family) hold their centre box in mean[:4]; others convert through .xywh
        if self.xywh_state:  # stacking whole states, then slicing, costs half of stacking their slices
            return np.asarray([t.mean for t in tracks], dtype=np.float64).reshape(-1, 8)[:, :4].copy()
        return np.asarray([t.xywh for t in tracks], dtype=np.float64).reshape(-1, 4)

    def _cost(self, tracks: list, detections: list) -> np.ndarray:
        """Cost matrix (N, M) in [0, 1] of the configured metric; lost tracks use ``iou_buffer_lost``."""
        c = self.config
        if not tracks or not detections:
            return np.zeros((len(tracks), len(detections)))
        pool_lost = getattr(self, "_pool_lost", None)  # the predicted pool's lost mask (multi_predict)
        lost = pool_lost[1] if pool_lost is not None and pool_lost[0] is tracks else None
        return pool_cost(tracks, *self._boxes(tracks, detections), c.match_metric, c.iou_buffer, c.iou_buffer_lost,
                         c.gate_thresh, TrackState.Tracked, c.lost_buffer_reach, lost)

    def get_dists(self, tracks: list, detections: list) -> np.ndarray:
        """First and unconfirmed association costs: the configured metric, then score fusion and ReID as stock."""
        if self._plain_iou:
            return super().get_dists(tracks, detections)
        dists = self._cost(tracks, detections)
        if getattr(self.args, "with_reid", False) and getattr(self, "encoder", None) is not None:
            far = dists > (1 - self.proximity_thresh)  # (BoT-SORT's: only it has an encoder)
            emb = matching.embedding_distance(tracks, detections) / 2.0
            emb[emb > (1 - self.appearance_thresh)] = 1.0
            emb[far] = 1.0
            return np.minimum(self._fused(dists, detections), emb)
        return self._fused(dists, detections)

    def _fused(self, dists: np.ndarray, detections: list) -> np.ndarray:
        """With ``fuse_score``, Ultralytics' ``fuse_score`` of a cost: ``1 - (1 - cost) * score``, per column."""
        return 1 - (1 - dists) * self._detection_scores(detections) if self.args.fuse_score else dists

    def _first_association(self, strack_pool, detections, activated, refind):
        """First stage; sparse (grid-gated) for large pools, tracked-first with ``lost_cascade``.

        Otherwise the stock stage. The sparse stage scores only the pairs that can cost less than 1
        (:func:`akkf_plugin.association.first_stage_assignment`); it finds the same matches as the dense matrix.
        """
        c = self.config
        n, m = len(strack_pool), len(detections)
        gated = gating_applies(n, m, c.gating_min_pairs, self._plain_iou, c.match_thresh,
                               getattr(self.args, "with_reid", False))
        if gated or c.lost_cascade:
            matches, u_track, u_detection = first_stage_assignment(
                strack_pool, m, c, TrackState.Tracked, c.match_thresh, gated=gated,
                boxes=lambda: self._boxes(strack_pool, detections),
                dense_cost=lambda: self.get_dists(strack_pool, detections),
                scores=(lambda: self._detection_scores(detections)) if self.args.fuse_score else None,
            )
        else:  # the stock stage: the same solver as Ultralytics' linear_assignment, its matches as an array
            matches, u_track, u_detection = linear_assignment(self.get_dists(strack_pool, detections), c.match_thresh)
        self._apply_matches(matches, strack_pool, detections, activated, refind)
        return u_track, u_detection

    def _second_association(self, strack_pool, u_track, detections_second, activated, refind, lost) -> None:
        """Low-score stage (ByteTrack's second association) with the configured metric; threshold 0.5 as stock."""
        if self._plain_iou:
            return super()._second_association(strack_pool, u_track, detections_second, activated, refind, lost)
        remaining = [strack_pool[i] for i in u_track if strack_pool[i].state == TrackState.Tracked]
        matches, unmatched, _ = linear_assignment(self._cost(remaining, detections_second), 0.5)
        self._apply_matches(matches, remaining, detections_second, activated, refind)
        for i in unmatched:
            remaining[i].mark_lost()
            lost.append(remaining[i])

    def _format_output(self) -> np.ndarray:
        """Output rows for this frame.

        TFPS (Sec. 3.2.1) on: only confirmed (activated) tracks. Off: also tracks born this frame, as the original
        BoT-SORT code did. Coasting (Sec. 3.2.2): lost tracks whose last association is at most ``coast_frames``
        frames ago are output with their predicted box (their state was predicted this frame and not updated) and
        ``det_idx = -1``.
        """
        shown, coasted = select_output_tracks(
            self.tracked_stracks, self.lost_stracks, self.frame_id,
            tfps=self.config.tfps, coast_frames=self.config.coast_frames, lost_state=TrackState.Lost,
            coast_min_hit_rate=self.config.coast_min_hit_rate,
        )
        tracks = shown + coasted
        if self.xywh_state and tracks and tracks[0].angle is None:  # axis-aligned centre-box states: vectorized
            mean = np.asarray([t.mean for t in tracks])[:, :4]
            if coasted:  # a coasted track's w, h (its tlwh[2:]) must be positive, as below
                size = mean[len(shown):, 2:4]
                box = (size[:, 0] > 0) & (size[:, 1] > 0)
                if not box.all():
                    coasted = [t for t, keep in zip(coasted, box.tolist(), strict=True) if keep]
                    tracks, mean = shown + coasted, np.concatenate([mean[:len(shown)], mean[len(shown):][box]])
            top_left = mean[:, :2] - mean[:, 2:] / 2  # the arithmetic of BOTrack.tlwh / .xyxy
            meta = np.empty((len(tracks), 4))  # each column in its own dtype first: NumPy converts a list of float32
            for k, column in enumerate(([t.track_id for t in tracks], [t.score for t in tracks],  # scalars to float64
                                        [t.cls for t in tracks], [t.idx for t in tracks])):  # slowly
                meta[:, k] = np.array(column)
            meta[len(shown):, 3] = -1
            return np.concatenate([top_left, mean[:, 2:] + top_left, meta], axis=1).astype(np.float32)
        # a shrinking target's prediction can reach a non-positive size: not a box, not output (as on the BoxMOT side)
        coasted = [t for t in coasted if (t.tlwh[2:] > 0).all()]
        rows = [t.result for t in shown] + [[*t.result[:-1], -1] for t in coasted]
        return np.asarray(rows, dtype=np.float32).reshape(-1, 8 if not rows else len(rows[0]))


class ByteTrackHooks(PipelineHooks, BYTETracker):
    """Ultralytics ByteTrack (stock XYAH filter) with TFPS and predictive coasting."""

    config_class = ByteTrackHooksConfig


class BoTSORTHooks(PipelineHooks, BOTSORT):
    """Ultralytics BoT-SORT (stock XYWH filter) with TFPS and predictive coasting."""

    config_class = BoTSORTHooksConfig
    xywh_state = True


class AKKF(PipelineHooks, BOTSORT):
    """BoT-SORT with the Adaptive Kinematic Kalman Filter, TFPS and predictive coasting (the paper's pipeline).

    Each tracker instance owns its filter, built from its config; both the per-track steps (through
    ``track.kalman_filter``) and the batched prediction (:meth:`multi_predict`) use it. Ultralytics'
    ``BOTrack.multi_predict`` would use the class-level ``BOTrack.shared_kalman`` instead, which is why this
    class overrides :meth:`multi_predict`.
    """

    config_class = AKKFConfig
    xywh_state = True

    def get_kalmanfilter(self) -> AKKFKalmanFilter:
        """A new AKKF filter with this tracker's parameters."""
        return AKKFKalmanFilter(**vars(self.config.filter_params()))

    def update(self, results, img: np.ndarray | None = None, feats: np.ndarray | None = None, **kwargs) -> np.ndarray:
        """One frame: ``BYTETracker.update``'s stages in order; the end-of-frame bookkeeping is :meth:`_merge_pools`.

        Returns the (M, 8) rows ``[x1, y1, x2, y2, track_id, score, cls, det_idx]`` as Ultralytics' trackers do.
        """
        self.frame_id += 1
        activated, refind, lost, removed = [], [], [], []
        results_high, detections, detections_second = self._frame_detections(results, img, feats)
        unconfirmed, tracked = self._split_tracked()
        pool = joint_stracks(tracked, self.lost_stracks)
        self.multi_predict(pool)
        self._pre_first_associate(pool, unconfirmed, img, results_high)
        u_track, u_detection = self._first_association(pool, detections, activated, refind)
        u_track, u_detection = self._post_first_association(pool, detections, u_track, u_detection, activated, refind)
        self._second_association(pool, u_track, detections_second, activated, refind, lost)
        u_detection, detections = self._unconfirmed_association(unconfirmed, u_detection, detections, activated,
                                                                removed)
        self._init_new_tracks(u_detection, detections, activated, refind)
        self._remove_stale_lost(removed)
        self._merge_pools(activated, refind, lost, removed)
        return self._format_output()

    def _merge_pools(self, activated: list, refind: list, lost: list, removed: list, removed_buffer: int = 1000,
                     dup_thresh: float = 0.15) -> None:
        """Ultralytics' ``merge_track_pools``, its duplicate test scored on overlapping pairs only.

        The tracked pool gains this frame's activated and re-found tracks, the lost pool its newly lost ones and
        loses those tracked again or removed; a tracked and a lost track whose IoU exceeds ``1 - dup_thresh`` are one
        object, and the younger is dropped (ties drop the tracked one). The stock step scores every (tracked, lost)
        pair with per-track boxes; here every pair of small pools and, from 4,096 pairs on, only pairs whose boxes
        overlap are scored at once from the states, with the same float32 IoU (``bbox_ioa``).
        """
        tracked_state = TrackState.Tracked
        pool = joint_stracks([t for t in self.tracked_stracks if t.state == tracked_state], activated)
        pool = joint_stracks(pool, refind)
        lost_pool = sub_stracks(sub_stracks(self.lost_stracks, pool) + lost, self.removed_stracks)
        if self._oriented:  # Ultralytics' own test: its rotated-box IoU for oriented boxes
            pool, lost_pool = remove_duplicate_stracks(pool, lost_pool, dup_thresh)
        elif pool and lost_pool:
            a, b = (np.asarray([t.mean for t in ts])[:, :4] for ts in (pool, lost_pool))
            if len(a) * len(b) <= 4096:  # every pair, as Ultralytics scores them
                rows, cols = np.nonzero((1 - bbox_ioa(_corners(a), _corners(b), iou=True)) < dup_thresh)
                duplicate = np.ones(len(rows), bool)
            else:
                rows, cols = overlapping_pairs(a, b)
                r, ri = np.unique(rows, return_inverse=True)
                c, ci = np.unique(cols, return_inverse=True)
                duplicate = (1 - bbox_ioa(_corners(a[r]), _corners(b[c]), iou=True)[ri, ci]) < dup_thresh
            pool, lost_pool = drop_duplicates(pool, lost_pool, rows, cols, duplicate,
                                              lambda t: t.frame_id - t.start_frame)
        self.tracked_stracks, self.lost_stracks = pool, lost_pool
        self.removed_stracks_frame = removed
        self.removed_stracks.extend(removed)
        if len(self.removed_stracks) > removed_buffer:
            self.removed_stracks = self.removed_stracks[-removed_buffer:]

    def _frame_detections(self, results, img: np.ndarray | None, feats: np.ndarray | None) -> tuple[Any, list, list]:
        """This frame's high-score and low-score detections as track objects: ``(results_high, high, low)``.

        Each detection's ``idx`` is its row in ``results`` and ``next_id`` the tracker's id allocator. Ultralytics'
        steps are :meth:`_split_detections`, then :meth:`init_track` of each part. For axis-aligned NumPy rows without
        ReID (what ``model.track`` passes) the same split and the same objects come from the rows' array in one pass:
        no per-part ``Boxes``. ``results_high`` is then built only for Ultralytics' own GMC, which reads it.
        """
        data = results.data  # Boxes: x1, y1, x2, y2, (track id,) score, class
        if (hasattr(results, "xywhr") or not isinstance(data, np.ndarray) or self.args.with_reid
                or type(self)._split_detections is not PipelineHooks._split_detections
                or type(self).init_track is not AKKF.init_track):  # a subclass's own steps run
            results_high, results_low, mask_high, mask_low = self._split_detections(results)
            detections = self.init_track(results_high, self._input_for(img, feats, mask_high))
            detections_second = self.init_track(results_low, self._input_for(img, feats, mask_low))
            next_id = self._ids.__next__  # IDs are per tracker
            for tracks, mask in ((detections, mask_high), (detections_second, mask_low)):
                for track, i in zip(tracks, np.flatnonzero(mask).tolist(), strict=True):
                    track.idx, track.next_id = i, next_id  # idx in the full detection set
            return results_high, detections, detections_second
        self._oriented = False
        xyxy, conf, cls = data[:, :4], data[:, -2], data[:, -1]  # Boxes.xyxy, .conf, .cls
        wh = xyxy[:, 2:] - xyxy[:, :2]  # Boxes.xywh's w, h
        # the stock split (_split_detections): positive sizes, score thresholds; then only finite rows
        valid = (wh[:, 0] > 0) & (wh[:, 1] > 0)
        mask_high = valid & (conf >= self.args.track_high_thresh)
        mask_low = valid & (conf > self.args.track_low_thresh) & (conf < self.args.track_high_thresh)
        finite = self._finite_rows(data)
        if finite is not None:
            mask_high, mask_low = mask_high & finite, mask_low & finite
        parts = []
        for mask in (mask_high, mask_low):
            rows = mask.nonzero()[0]
            if not len(rows):
                parts.append([])
                continue
            corners = xyxy[rows]
            bboxes = np.empty((len(rows), 5))  # parse_bboxes of the part: its float64 centre boxes and indices
            bboxes[:, :2] = (corners[:, :2] + corners[:, 2:]) / 2  # Boxes.xywh's centre, in the rows' dtype
            bboxes[:, 2:4] = wh[rows]
            bboxes[:, 4] = rows  # in the frame's detections
            parts.append(self._bulk_tracks(bboxes, conf[rows], cls[rows], frame_rows=True))
        results_high = results[mask_high] if self.gmc.method is not None else None
        return results_high, *parts

    def init_track(self, results, img: np.ndarray | None = None) -> list:
        """Detections as :class:`AKKFTrack` objects, built in bulk (:meth:`_bulk_tracks`).

        Appearance features (``with_reid``) and rotated boxes take Ultralytics' own path.
        """
        if len(results) == 0:
            return []
        bboxes = parse_bboxes(results)  # (M, 5) xc, yc, w, h, idx; (M, 6) for rotated boxes
        if bboxes.shape[1] != 5 or (self.args.with_reid and self.encoder is not None and img is not None):
            return super().init_track(results, img)
        return self._bulk_tracks(bboxes, results.conf, results.cls)

    def _bulk_tracks(self, bboxes: np.ndarray, conf: Any, cls: Any, frame_rows: bool = False) -> BuiltDetections:
        """:class:`AKKFTrack` detections of (M, 5) rows ``xc, yc, w, h, idx`` (float64), their scores and classes.

        A constructor per row costs more than the maths: each object copies the attributes of one that ``BOTrack``'s
        constructor built (:meth:`_detection_template`) and takes its own box, score, class and index, computed for all
        rows at once with ``BOTrack``'s arithmetic (the same values), when it is first read (:class:`BuiltDetections`).
        ``idx`` is the rows' last column as BOTrack keeps it (a float); with ``frame_rows`` it is the row in the
        frame's detections as ``update`` sets it (an int), and ``next_id`` the tracker's id allocator.
        """
        if not len(bboxes):
            return []
        template, index = self._detection_template(bboxes, conf, cls), bboxes[:, 4]
        if frame_rows:
            template, index = {**template, "next_id": self._ids.__next__}, index.astype(int).tolist()
        tlwh = np.empty((len(bboxes), 4), dtype=np.float32)  # STrack's _tlwh of every row (xywh2ltwh, float32)
        tlwh[:, :2] = bboxes[:, :2] - bboxes[:, 2:4] / 2
        tlwh[:, 2:] = bboxes[:, 2:4]
        return BuiltDetections(tlwh, conf, cls, index, template)

    def _detection_template(self, bboxes: np.ndarray, conf: Any, cls: Any) -> dict:
        """The attributes of a detection as ``BOTrack``'s constructor sets them, built once from the first row.

        Every value but the box, score, class and index (which each detection replaces) is a constant (``None``,
        ``False``, ``0``, the New state, ``alpha``).
        """
        template = self.__dict__.get("_template")
        if template is None:
            template = self._template = vars(AKKFTrack(bboxes[0], conf[0], cls[0])).copy()
        return template

    def _apply_matches(self, matches, pool, detections, activated, refind) -> None:
        """Apply a stage's matches with one stacked filter update (:func:`akkf_plugin.kalman.update_matched`).

        Without appearance features or angles (:meth:`_plain_detections`) the matches take
        :meth:`_apply_plain_matches`; otherwise Ultralytics' per-track update.
        """
        batch = self._predicted_batch(pool)
        self._predicted = self._pool_lost = None  # the matched tracks' states change now
        if len(matches) < 2:
            return super()._apply_matches(matches, pool, detections, activated, refind)
        rows, cols = (np.asarray(matches, dtype=np.intp).reshape(-1, 2)[:, k] for k in (0, 1))
        tracks = [pool[i] for i in rows.tolist()]
        z = self._detection_boxes(detections, cols)  # BOTrack's measurement (tlwh -> xc, yc, w, h)
        values = None  # the detections' scores, classes and indices
        if isinstance(detections, BuiltDetections) and not getattr(self.args, "with_reid", False):
            values = detections.values(cols)  # (plain detections: no feature, no angle)
        if values is None:
            dets = [detections[j] for j in cols.tolist()]
            if not self._plain_detections(dets):
                return update_matched(self.kalman_filter, tracks, z,
                                      lambda k: self._apply_match(tracks[k], dets[k], activated, refind))
            values = tuple([getattr(d, name) for d in dets] for name in ("score", "cls", "idx"))
        if batch is not None:  # the states, gathered from the prediction's arrays
            states = np.take(batch[0], rows, axis=0), np.take(batch[1], rows, axis=0)
        else:
            states = np.asarray([t.mean for t in tracks]), np.asarray([t.covariance for t in tracks])
        self._apply_plain_matches(tracks, values, z, activated, refind, *states)

    def _plain_detections(self, dets: list) -> bool:
        """Whether this frame's detections (and so the tracks they started) carry no appearance feature or angle.

        Without ReID :meth:`init_track` builds every axis-aligned detection as an :class:`AKKFTrack` without a
        feature; rotated boxes and ReID take Ultralytics' path, for a whole run.
        """
        return not getattr(self.args, "with_reid", False) and type(dets[0]) is AKKFTrack and dets[0].angle is None

    def _apply_plain_matches(self, tracks: list, values: tuple, z: np.ndarray, activated: list, refind: list,
                             mean: np.ndarray, cov: np.ndarray) -> None:
        """``BOTrack.update`` (tracked) / ``re_activate`` (lost) of K plain tracks, the filter step stacked.

        ``values`` are the K matched detections' scores, classes and indices, ``mean`` (K, 8) and ``cov`` (K, 8, 8)
        the tracks' states. The bookkeeping of those two methods for tracks without features or angles, in one loop:
        state Tracked and activated, this frame's id, the detection's score, class and index; the tracklet length grows
        by one on an update and restarts at 0 on a re-activation.
        """
        mean, cov = self.kalman_filter.multi_update(mean, cov, z)
        frame_id, tracked = self.frame_id, TrackState.Tracked
        for track, score, cls, idx, m, c in zip(tracks, *values, mean, cov, strict=True):
            if track.state == tracked:
                track.tracklet_len += 1
                activated.append(track)
            else:
                track.tracklet_len = 0
                refind.append(track)
            track.mean, track.covariance = m, c
            track.state, track.is_activated, track.frame_id = tracked, True, frame_id
            track.score, track.cls, track.idx = score, cls, idx

    def multi_predict(self, tracks: list) -> None:
        """Predict all tracks with this tracker's filter, one vectorized call with a per-track ``F_k``.

        As Ultralytics' BoT-SORT, the scale velocity of tracks that are not in the Tracked state is zeroed first.
        """
        if not tracks:
            return

        def predict(mean: np.ndarray, cov: np.ndarray, untracked: np.ndarray):
            self._pool_lost = (tracks, untracked)  # the pool's lost mask, read by its first-stage cost (_cost)
            return self.kalman_filter.multi_predict(mean, cov, unobserved=untracked)

        mean, cov = predict_pool(tracks, TrackState.Tracked, predict)
        self._predicted = (tracks, mean, cov)  # read by the first association until a state changes

    def _predicted_batch(self, tracks: list) -> tuple[np.ndarray, np.ndarray] | None:
        """The (N, 8) means and (N, 8, 8) covariances of ``tracks`` if they are the pool just predicted, unchanged.

        Each predicted track's state is a row of the prediction's arrays; camera-motion compensation and updates
        replace them (:meth:`_pre_first_associate`, :meth:`_apply_matches` drop the batch), which the check of the
        first and last track's arrays also sees. Saves stacking the pool's states again.
        """
        return predicted_states(getattr(self, "_predicted", None), tracks)

    def _pre_first_associate(self, strack_pool: list, unconfirmed: list, img, results_high) -> None:
        """Ultralytics' step before the first association (camera-motion compensation), then the batch is dropped.

        With ``gmc_method: phase`` the camera motion is the thermal detector's
        (:class:`~akkf_plugin.detectors.thermal.motion.PhaseCorrelationMotion`): a translation from the background,
        warm targets masked out, and 0 where the background has no texture to correlate. Ultralytics' sparse optical
        flow finds its corners on the drones over a clear sky and moves every track with the swarm
        (docs/results_swarm_video.md).
        """
        if self.camera_motion is None and self.gmc.method is None:
            return  # no camera motion to compensate (gmc_method: none)
        if self.camera_motion is not None:
            if img is not None:  # Ultralytics' BGR frame, as its own GMC reads it
                dx, dy = self.camera_motion(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(np.float32))
                if dx or dy:  # no motion (a still camera, a bare sky): the states and the predicted batch stay
                    multi_gmc([*strack_pool, *unconfirmed], np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]]))
                    self._predicted = None  # the warp replaced the states
            return
        super()._pre_first_associate(strack_pool, unconfirmed, img, results_high)
        if img is not None:  # Ultralytics' GMC ran (gmc_method set): the warp replaced the states
            self._predicted = None

    def _track_boxes(self, tracks: list) -> np.ndarray:
        """Centre boxes (N, 4) of tracks, from the predicted batch when ``tracks`` is that pool."""
        batch = self._predicted_batch(tracks)
        return batch[0][:, :4].copy() if batch is not None else super()._track_boxes(tracks)


# Importing this module can be what loads Ultralytics' tracker module (and fires the start-up hook) before the classes
# above exist; registering here completes that registration.
from ..registry import register_ultralytics  # noqa: E402

register_ultralytics()
