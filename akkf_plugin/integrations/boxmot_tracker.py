"""AKKF as a BoxMOT 25 tracker: BoxMOT's own ``BotSort`` with the AKKF filter, TFPS and predictive coasting.

The class is an adapter, not a second implementation: association, lifecycle, CMC, ReID and the public
``update(detections, frame)`` contract are BoxMOT's ``BotSort``/``BaseTracker``; the mathematics is
:class:`akkf_plugin.kalman.AKKFKalmanFilter`; the output decision is :func:`akkf_plugin.pipeline.select_output_tracks`.

Input: ``(N, 6)`` rows ``x1, y1, x2, y2, conf, cls`` (pixels, conf in [0, 1], integer cls) or a BoxMOT
``Detections``. Output: ``(M, 8)`` float64 rows ``x1, y1, x2, y2, id, conf, cls, det_ind`` (or ``Tracks``); a
coasted track has its predicted box and ``det_ind = -1``. Invalid rows are rejected by BoxMOT's ``BaseTracker``
(``ValueError`` before any state changes), exactly as for every BoxMOT tracker.

Oriented boxes (``geometry="obb"``, ``is_obb=True``), as BoxMOT's built-in OBB trackers: ``(N, 7)`` rows
``xc, yc, w, h, angle, conf, cls`` (angle in radians) or ``Detections`` with ``OrientedBoxes`` in, ``(M, 9)`` rows
``xc, yc, w, h, angle, id, conf, cls, det_ind`` (or ``Tracks``) out. The state is BoxMOT's OBB state
``[xc, yc, w, h, angle, vxc, vyc, vw, vh, vangle]``: the AKKF terms act on centre and size, the angle is carried as
BoxMOT's ``KalmanFilterXYWH(ndim=5)`` carries it (:class:`BoxMOTAKKFOBBFilter`); association is BoxMOT's rotated-box
``asso_func`` (rotated IoU by default), as Ultralytics AKKF uses its stock rotated-box IoU for OBB results.
"""

from __future__ import annotations

import sys
from collections import deque
from collections.abc import Sequence
from contextvars import ContextVar
from typing import Any

import boxmot.trackers.base as boxmot_base
import numpy as np
from boxmot.motion.kalman_filters.xywh import KalmanFilterXYWH
from boxmot.structures import GeometryKind
from boxmot.trackers.box.botsort.track import STrack, TrackState
from boxmot.trackers.box.botsort.tracker import BotSort
from boxmot.trackers.common.input import NumPyDetectionRows, frame_image_size
from boxmot.trackers.common.tracking.lifecycle import (
    remove_duplicate_stracks,
    track_duration,
)
from boxmot.trackers.common.tracking.track import TrackState as CommonTrackState

from ..association import (
    drop_duplicates,
    first_stage_assignment,
    gating_applies,
    linear_assignment,
    overlapping_pairs,
    pool_cost,
)
from ..config import AKKFConfig, ByteTrackHooksConfig, ConfigError, FilterParams
from ..kalman import AKKFKalmanFilter, predict_pool, predicted_states, update_matched
from ..pipeline import select_output_tracks
from .lazy import LazyObjects

__all__ = ("AKKFBotSort", "BoxMOTAKKFFilter", "BoxMOTAKKFOBBFilter")

_FILTER_DEFAULTS = FilterParams()  # constructor defaults come from the one validated source
_HOOK_DEFAULTS = AKKFConfig()  # the AKKF tracker's pipeline and association defaults, as Ultralytics akkf.yaml
MIN_BOX_SIZE = 1e-4  # BoxMOT's KalmanFilterXYWH keeps w, h >= 1e-4 after every step; we keep its invariant
# BoxMOT's output formatting reads the first of these a track has before ``xyxy``; STrack has none of them
_PLAIN_TRACK = {STrack}  # the track type whose box is its state's (_plain_boxes)
_STRACK_BOX_OVERRIDES = [name for name in ("output_box", "box", "bbox") if hasattr(STrack, name)]
# BoxMOT's OBB state [xc, yc, w, h, angle, vxc, vyc, vw, vh, vangle]: the AKKF box block and the angle block
OBB_BOX = np.array([0, 1, 2, 3, 5, 6, 7, 8])
OBB_ANGLE = np.array([4, 9])
_THETA_VELOCITY_DAMPING = 0.8  # BoxMOT's KalmanFilterXYWH.update damps the OBB angle velocity by this after a step


# BoxMOT's BaseTracker.update parses NumPy rows with parse_numpy_detection_rows, which checks the class column one row
# at a time in Python: a sixth of AKKF's update at 90 targets, a fifth at 300 (issue 29). AKKFBotSort.update marks the
# rows it is given (a context variable: threads and nested trackers keep their own); for those, the wrapper below
# returns the same parse from array checks when every check passes. Other calls, other trackers' rows and rows that
# fail any check (BoxMOT's function then raises its own error) go to BoxMOT's function.
_OWN_ROWS: ContextVar = ContextVar("akkf_plugin_boxmot_rows", default=None)
_PARSER_MARK = "_akkf_plugin_original"
_MAX_EXACT_CLASS = 2.0**53  # BoxMOT's limit for class ids in float rows (the float64 integers)


def _parsed_rows(detections: Any, is_obb: bool) -> NumPyDetectionRows | None:
    """``parse_numpy_detection_rows(detections, is_obb=...)`` of float32 / float64 rows that pass all its checks.

    Its checks: an (N, 6) (or (N, 7) oriented) plain array; finite values; scores in [0, 1]; class ids integral, at
    least 0 and at most 2**53; geometry finite in float32 with ``x2 > x1``, ``y2 > y1`` (oriented: ``w, h > 0``). Its
    result: the float32 geometry and scores, the int64 class ids. None when any check fails or the dtype is another.
    """
    if (type(detections) is not np.ndarray or detections.dtype not in (np.float32, np.float64)
            or detections.ndim != 2 or detections.shape[1] != (7 if is_obb else 6)):
        return None
    raw_scores, classes = detections[:, -2], detections[:, -1]
    with np.errstate(over="ignore"):  # float64 beyond float32 becomes inf (not finite below), without a warning
        geometry = np.ascontiguousarray(detections[:, :-2], dtype=np.float32)
        scores = np.ascontiguousarray(raw_scores, dtype=np.float32)
    if is_obb:
        sized = (geometry[:, 2:4] > 0).all()
    else:
        sized = (geometry[:, 2] > geometry[:, 0]).all() and (geometry[:, 3] > geometry[:, 1]).all()
    valid = (sized and np.isfinite(geometry).all() and (raw_scores >= 0).all() and (raw_scores <= 1).all()
             and (classes >= 0).all() and (classes <= _MAX_EXACT_CLASS).all() and (np.trunc(classes) == classes).all())
    if not valid:  # NaN fails every comparison; inf fails the class bound or isfinite
        return None
    return NumPyDetectionRows(geometry=geometry, scores=scores, class_ids=classes.astype(np.int64))


def _wrap_row_parser(module: Any) -> None:
    """Make ``module.parse_numpy_detection_rows`` parse rows marked by :meth:`AKKFBotSort.update` at once.

    Idempotent; every other call is BoxMOT's function unchanged. A BoxMOT without that name keeps its own path.
    """
    original = getattr(module, "parse_numpy_detection_rows", None)
    if original is None or hasattr(original, _PARSER_MARK):
        return

    def parse_numpy_detection_rows(detections: Any, *, is_obb: bool) -> NumPyDetectionRows:
        """BoxMOT's row parse; AKKF's valid float rows by array checks (:func:`_parsed_rows`), the same result."""
        if _OWN_ROWS.get() is detections:
            rows = _parsed_rows(detections, is_obb)
            if rows is not None:
                return rows
        return original(detections, is_obb=is_obb)

    setattr(parse_numpy_detection_rows, _PARSER_MARK, original)
    parse_numpy_detection_rows.__wrapped__ = original
    module.parse_numpy_detection_rows = parse_numpy_detection_rows


_wrap_row_parser(boxmot_base)


def _xyxy(xywh: np.ndarray) -> np.ndarray:
    """BoxMOT's ``xywh2xyxy`` of (K, 4) centre boxes, the same float operations for all rows at once."""
    half = xywh[:, 2:4] / 2
    return np.concatenate([xywh[:, :2] - half, xywh[:, :2] + half], axis=1)


def _states(tracks: list) -> np.ndarray:
    """The (K, 8) float64 states of K >= 1 tracks, their box in columns 0-3 (half the cost of stacking the boxes)."""
    return np.asarray([t.mean for t in tracks])


def _pair_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """BoxMOT's ``iou_batch`` of the (K, 4) ``xyxy`` box pairs ``a[k]``, ``b[k]``: its elementwise steps, per pair."""
    w = np.maximum(0.0, np.minimum(a[:, 2], b[:, 2]) - np.maximum(a[:, 0], b[:, 0]))
    h = np.maximum(0.0, np.minimum(a[:, 3], b[:, 3]) - np.maximum(a[:, 1], b[:, 1]))
    wh = w * h
    return wh / ((a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]) + (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]) - wh)


class _Detections(LazyObjects):
    """A stage's detection rows (first or low-score) as BotSort's ``STrack`` objects, each built when first read.

    Issue 29: most detections of a frame are matched, and a matched detection is only read for its box, score, class
    and index, which :meth:`AKKFBotSort._apply_matches` takes from the rows.

    ``rows`` are the float32 rows ``x1, y1, x2, y2, conf, cls, det_ind``; ``xywh`` their centre boxes (BoxMOT's
    ``xyxy2xywh`` arithmetic for all rows at once, float32 as per row). Object ``k`` is the ``STrack`` of row ``k`` as
    BoxMOT's constructor builds it: the attributes of one the constructor built (``template``: :func:`_strack_template`)
    with its own box, score, class, index, class histogram and history and feature deques; once built it
    is kept, so every reader sees one object.
    """

    def __init__(self, rows: np.ndarray, template: dict) -> None:
        super().__init__(len(rows))
        corners = rows[:, :4]
        self.rows = rows
        self.xywh = np.concatenate(((corners[:, :2] + corners[:, 2:]) / 2, corners[:, 2:] - corners[:, :2]), axis=1)
        self._template = template
        self._hist_len = self._template["history_observations"].maxlen
        self._feat_len = self._template["features"].maxlen

    def _build(self, k: int) -> STrack:
        det, attrs = STrack.__new__(STrack), self._template.copy()
        row = self.rows[k]
        attrs["xywh"], attrs["conf"], attrs["cls"], attrs["det_ind"] = self.xywh[k], row[4], row[5], row[6]
        attrs["cls_hist"], attrs["history_observations"] = [[row[5], row[4]]], deque(maxlen=self._hist_len)
        attrs["features"] = deque(maxlen=self._feat_len)
        det.__dict__ = attrs
        return det


def _strack_template(id_allocator: Any, max_obs: int, row: np.ndarray) -> dict:
    """A detection's attributes as BotSort's ``STrack`` constructor sets them from a ``row`` (:class:`_Detections`).

    Its box, score, class, index, class histogram and deques are replaced per detection; the rest is constant (the id
    allocator, ``max_obs``, no state, no features).
    """
    return vars(STrack(row, id_allocator=id_allocator, max_obs=max_obs)).copy()


def _join(a: list, b: list) -> list:
    """BoxMOT's ``joint_stracks`` of ``b`` without repeated ids: the tracks of ``a``, then those of ``b`` not in it."""
    seen = {t.id for t in a}
    return [*a, *(t for t in b if t.id not in seen)]


def _sub(a: list, b: Any) -> list:
    """BoxMOT's ``sub_stracks``: the tracks of ``a`` whose ``id`` is not one of ``b``'s."""
    drop = {t.id for t in b}
    return [t for t in a if t.id not in drop]


def _output_rows(boxes: np.ndarray, tracks: list, det_ind: int | None = None) -> np.ndarray:
    """BoxMOT's ``format_output_row(box, id, conf, cls, det_ind)`` of K >= 1 tracks at once: (K, 8) float32.

    ``boxes`` are their float32 output boxes; ``det_ind`` the index of every row, or None for each track's own. Each
    value is converted to float32 as that row's ``np.asarray(..., dtype=float32)`` converts it (the id, score and
    class as the track holds them, not rounded as in ``format_outputs``).
    """
    meta = np.array([[t.id, t.conf, t.cls, t.det_ind if det_ind is None else det_ind] for t in tracks],
                    dtype=np.float32)
    return np.concatenate([boxes, meta], axis=1)


_HIGH, _LOW, _UNCONFIRMED = "botsort_high", "botsort_low", "botsort_unconfirmed"  # BotSort's stage names (labels)


def _stage(name: str, cost: Any, threshold: float, tracks: list, detections: list) -> tuple:
    """BotSort's association stage ``name``: ``(matches, unmatched tracks, unmatched dets)`` of its cost matrix.

    BoxMOT's ``run_association_stage`` without its bookkeeping objects (they cost more than the solve in small
    swarms): the same solver (:func:`akkf_plugin.association.linear_assignment`: ``lap.lapjv`` with ``extend_cost``
    and ``cost_limit``), the unmatched indices in increasing order as its ``setdiff1d`` gives them. ``name`` labels
    the stage for the reader.
    """
    return linear_assignment(np.asarray(cost(tracks, detections)), threshold)


class BoxMOTAKKFFilter(AKKFKalmanFilter):
    """:class:`AKKFKalmanFilter` with the call signatures BoxMOT's box tracks use; no mathematics of its own.

    BoxMOT calls ``initiate(z)``, ``predict(mean, cov, dt=...)``, ``multi_predict(mean, cov, dt=...)`` (one call per
    filter object, over an (N, 8) mean and (N, 8, 8) covariance) and ``update(mean, cov, z)``. AKKF is defined for a
    fixed frame step (paper Sec. 3.1, ``dt = 1``), so an explicit ``dt`` is refused.

    BoxMOT's batched prediction cannot pass which tracks were unassociated last frame (needed by
    ``aamd_mode="unobserved"``); :class:`AKKFBotSort` stores that (N,) mask in :attr:`next_unobserved` right before
    the prediction, and the next :meth:`multi_predict` consumes it.
    """

    ndim = 4
    next_unobserved: np.ndarray | None = None

    @staticmethod
    def _fixed_step(dt: float | None) -> None:
        if dt is not None:
            raise ValueError(
                f"AKKF predicts over one frame (dt = 1, paper Sec. 3.1); got dt={dt!r}. Use variable_dt=False."
            )

    def _predict(self, mean: np.ndarray, covariance: np.ndarray, unobserved: np.ndarray | None):
        mean, covariance = AKKFKalmanFilter.multi_predict(self, mean, covariance, unobserved)
        np.maximum(mean[:, 2:4], MIN_BOX_SIZE, out=mean[:, 2:4])
        return mean, covariance

    def multi_predict(
        self, mean: np.ndarray, covariance: np.ndarray, *, dt: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Predict N tracks with per-track ``F_k``: (N, 8), (N, 8, 8) -> same shapes; w, h kept >= 1e-4 as BoxMOT."""
        self._fixed_step(dt)
        unobserved, self.next_unobserved = self.next_unobserved, None
        if unobserved is not None and len(unobserved) != len(mean):
            raise RuntimeError(
                f"BoxMOT predicted {len(mean)} tracks in one call where AKKFBotSort expected its pool of "
                f"{len(unobserved)}; BoxTrack.multi_predict changed. akkf_plugin supports the layout of boxmot 25.0"
            )
        if len(mean) == 0:
            return np.array(mean, dtype=np.float64), np.array(covariance, dtype=np.float64)
        return self._predict(mean, covariance, unobserved)

    def predict(
        self, mean: np.ndarray, covariance: np.ndarray, *, dt: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Predict one track: (8,), (8, 8) -> same shapes (as an observed track)."""
        self._fixed_step(dt)
        m, c = self._predict(np.asarray(mean)[None], np.asarray(covariance)[None], None)
        return m[0], c[0]

    def update(
        self, mean: np.ndarray, covariance: np.ndarray, measurement: np.ndarray, confidence: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Correct with a box ``(xc, yc, w, h)``; BoxMOT's default ``confidence=0.0`` means no NSA scaling."""
        return super().update(mean, covariance, measurement, confidence or None)

    def multi_update(
        self, mean: np.ndarray, covariance: np.ndarray, measurement: np.ndarray, confidence: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Correct K states at once (:meth:`AKKFKalmanFilter.multi_update`); w, h kept >= 1e-4 as BoxMOT."""
        mean, covariance = super().multi_update(mean, covariance, measurement, confidence)
        np.maximum(mean[:, 2:4], MIN_BOX_SIZE, out=mean[:, 2:4])
        return mean, covariance


def _angle_noise() -> tuple[np.ndarray, np.ndarray, float]:  # pragma: no mutate block (reads BoxMOT's constants)
    """BoxMOT's standard deviations of the OBB angle: initial and process ``[angle, vangle]``, measurement.

    Read from its ``KalmanFilterXYWH(ndim=5)``, where they are constants (independent of the box).
    """
    stock = KalmanFilterXYWH(ndim=5)
    state = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    initial = np.asarray(stock._get_initial_covariance_std(state[:5]), dtype=np.float64)[OBB_ANGLE]
    std_pos, std_vel = stock._get_process_noise_std(state)
    measured = float(stock._get_measurement_noise_std(state, 0.0)[4])
    return initial, np.array([std_pos[4], std_vel[4]], dtype=np.float64), measured


class BoxMOTAKKFOBBFilter(BoxMOTAKKFFilter):
    """The AKKF filter on BoxMOT's oriented-box state; the angle as BoxMOT's OBB ``KalmanFilterXYWH`` carries it.

    State ``[xc, yc, w, h, angle, vxc, vyc, vw, vh, vangle]`` (10,), measurement ``(xc, yc, w, h, angle)``. The
    Kalman steps and AKKF terms are :class:`AKKFKalmanFilter`'s with ``ndim = 5``: AAMD, PAVB and DMNE act on centre
    and size, the angle is a constant-velocity state with BoxMOT's noise. As in BoxMOT, a measurement is first
    aligned to the state's equivalent form (``(w, h, angle)``, ``(h, w, angle +- pi/2)``, ``angle + pi``), the angle
    velocity is damped after each update, and the angle is wrapped to [-pi, pi) after every step; BoxMOT's own
    functions do these. With AAMD, PAVB and DMNE off and ``size_noise=0.05`` it is BoxMOT's ``KalmanFilterXYWH(ndim=5)``
    (a test checks), so everything but the AKKF terms is BoxMOT's.
    """

    ndim = 5

    def __init__(self, **params) -> None:
        super().__init__(**params)
        self._angle_initial, self._angle_process, self._angle_measured = _angle_noise()

    @staticmethod
    def _constrain(mean: np.ndarray) -> np.ndarray:
        """BoxMOT's OBB invariants on states (K, 10), in place: w, h >= 1e-4 and the angle in [-pi, pi)."""
        KalmanFilterXYWH._enforce_xywh_constraints(mean.T, True)
        return mean

    def initiate(self, measurement: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Start a track from ``(xc, yc, w, h, angle)``: mean (10,) with zero velocity, diagonal covariance (10, 10)."""
        z = np.asarray(measurement, dtype=np.float64)
        box_mean, box_cov = super().initiate(z[:4])
        mean, cov = np.zeros(10), np.zeros((10, 10))
        mean[OBB_BOX], mean[4] = box_mean, z[4]  # the angle wrapped by _constrain
        cov[np.ix_(OBB_BOX, OBB_BOX)] = box_cov
        cov[OBB_ANGLE, OBB_ANGLE] = np.square(self._angle_initial)
        return self._constrain(mean[None])[0], cov

    def _process_noise(self, mean: np.ndarray) -> np.ndarray:
        """Diagonal of ``Q`` (N, 10): AKKF's box terms and BoxMOT's angle terms."""
        q = np.empty((len(mean), 10))
        q[:, OBB_BOX] = super()._process_noise(mean)  # reads w, h (columns 2, 3) only
        q[:, OBB_ANGLE] = np.square(self._angle_process)
        return q

    def _measurement_noise(self, mean: np.ndarray) -> np.ndarray:
        """Diagonal of ``R`` (K, 5): AKKF's box terms (``size_noise``) and BoxMOT's angle term."""
        box = super()._measurement_noise(mean)  # reads w, h (columns 2, 3) only
        return np.column_stack([box, np.full(len(mean), self._angle_measured ** 2)])

    def _predict(self, mean: np.ndarray, covariance: np.ndarray, unobserved: np.ndarray | None):
        mean, covariance = super()._predict(mean, covariance, unobserved)
        return self._constrain(mean), covariance

    def multi_update(
        self, mean: np.ndarray, covariance: np.ndarray, measurement: np.ndarray, confidence: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Correct K states (K, 10) with boxes (K, 5), each first aligned to its state's form (BoxMOT's rule)."""
        mean = np.asarray(mean, dtype=np.float64)
        z = np.array(measurement, dtype=np.float64).reshape(len(mean), 5)  # a copy: aligned in place
        for k in range(len(z)):
            z[k] = KalmanFilterXYWH._align_obb_measurement(z[k], mean[k])
        mean, covariance = super().multi_update(mean, covariance, z, confidence)
        mean[:, 9] *= _THETA_VELOCITY_DAMPING
        return self._constrain(mean), covariance


class AKKFBotSort(BotSort):
    """BoxMOT's BoT-SORT with the Adaptive Kinematic Kalman Filter, TFPS and predictive coasting (paper Sec. 3).

    Args:
        aamd, aamd_mode, pavb, dmne, alpha, beta, gamma, kappa, eps, size_noise: AKKF filter parameters (Sec. 3.1) and
            the measurement noise of the box size, validated
            by :class:`akkf_plugin.config.FilterParams`; defaults are that class's defaults.
        tfps (bool): Transient false-positive suppression (Sec. 3.2.1): output confirmed tracks only. False also
            outputs tracks born this frame.
        coast_frames (int): ``tau_coast`` (Sec. 3.2.2): lost tracks whose last association is at most this many
            frames ago are output with their predicted box and ``det_ind = -1``; must not exceed the lost-track
            lifetime ``int(frame_rate / 30 * track_buffer)``.
        coast_min_hit_rate (float): above 0, only lost tracks associated in at least this share of the frames since
            their birth coast (:func:`akkf_plugin.pipeline.select_output_tracks`).
        match_metric, iou_buffer, iou_buffer_lost, gate_thresh, lost_buffer_reach, lost_cascade, gating_min_pairs:
            the tiny-target, dense-swarm and swarm-scale association costs of
            :mod:`akkf_plugin.association` (as in Ultralytics AKKF), used by all three association stages; they
            replace BoxMOT's ``asso_func``, so values other than plain IoU (the tuned defaults are buffered IoU)
            need ``asso_func="iou"`` (BoxMOT's default).
        **kwargs: every option of BoxMOT's ``BotSort`` and ``BaseTracker`` under BoxMOT's names (``use_cmc``,
            ``cmc_method``, ``use_embeddings``, ``proximity_thresh``, ``appearance_thresh``, ``per_class``, ...);
            an unknown option is a ``TypeError`` as for every BoxMOT tracker. ``variable_dt`` and the ``kf_*``
            noise scales are not supported (AKKF's noise terms are its own; ``ValueError``).

    Both geometries, as BoxMOT's ``BotSort``: axis-aligned boxes (state ``[xc, yc, w, h, vx, vy, vw, vh]``,
    :class:`BoxMOTAKKFFilter`) and, with ``is_obb=True`` (``TrackerSpec(..., geometry="obb")``), oriented boxes
    (:class:`BoxMOTAKKFOBBFilter`). For oriented boxes every association stage uses BoxMOT's rotated-box
    ``asso_func``, as Ultralytics AKKF uses its stock rotated-box IoU for OBB results: the tiny-target costs
    (``match_metric``, the IoU buffers, the gates) are axis-aligned and do not apply there.
    """

    supported_geometry_kinds = frozenset({GeometryKind.AABB, GeometryKind.OBB})
    supports_variable_dt = False

    def __init__(
        self,
        aamd: bool = _FILTER_DEFAULTS.aamd,
        aamd_mode: str = _FILTER_DEFAULTS.aamd_mode,
        pavb: bool = _FILTER_DEFAULTS.pavb,
        dmne: bool = _FILTER_DEFAULTS.dmne,
        alpha: float = _FILTER_DEFAULTS.alpha,
        beta: float = _FILTER_DEFAULTS.beta,
        gamma: float = _FILTER_DEFAULTS.gamma,
        kappa: float = _FILTER_DEFAULTS.kappa,
        eps: float = _FILTER_DEFAULTS.eps,
        size_noise: float = _FILTER_DEFAULTS.size_noise,
        tfps: bool = _HOOK_DEFAULTS.tfps,
        coast_frames: int = _HOOK_DEFAULTS.coast_frames,
        coast_min_hit_rate: float = _HOOK_DEFAULTS.coast_min_hit_rate,
        match_metric: str = _HOOK_DEFAULTS.match_metric,
        iou_buffer: float = _HOOK_DEFAULTS.iou_buffer,
        iou_buffer_lost: float = _HOOK_DEFAULTS.iou_buffer_lost,
        gate_thresh: float = _HOOK_DEFAULTS.gate_thresh,
        lost_buffer_reach: float = _HOOK_DEFAULTS.lost_buffer_reach,
        lost_cascade: bool = _HOOK_DEFAULTS.lost_cascade,
        gating_min_pairs: int = _HOOK_DEFAULTS.gating_min_pairs,
        **kwargs: Any,
    ) -> None:
        where = type(self).__name__
        try:  # validate before BotSort allocates anything; errors name the key and its allowed range
            self.filter_params = FilterParams(
                aamd=aamd, aamd_mode=aamd_mode, pavb=pavb, dmne=dmne, alpha=alpha, beta=beta, gamma=gamma,
                kappa=kappa, eps=eps, size_noise=size_noise,
            )
            # track_buffer: checked against BoxMOT's frame-rate-scaled lifetime below, not here
            hooks = ByteTrackHooksConfig(
                tfps=tfps, coast_frames=coast_frames, coast_min_hit_rate=coast_min_hit_rate,
                track_buffer=sys.maxsize, match_metric=match_metric,
                iou_buffer=iou_buffer, iou_buffer_lost=iou_buffer_lost, gate_thresh=gate_thresh,
                lost_buffer_reach=lost_buffer_reach, lost_cascade=lost_cascade,
                gating_min_pairs=gating_min_pairs,
            )
        except ConfigError as e:
            raise ConfigError(f"{where}: {e}") from None
        super().__init__(**kwargs)
        if hooks.coast_frames > self.max_time_lost:
            raise ConfigError(
                f"{where}: coast_frames ({coast_frames}) must be <= the lost-track lifetime max_time_lost "
                f"({self.max_time_lost} = int(frame_rate / 30 * track_buffer)): a removed track cannot coast"
            )
        self.tfps, self.coast_frames, self.coast_min_hit_rate = hooks.tfps, hooks.coast_frames, hooks.coast_min_hit_rate
        self.match_metric, self.gate_thresh = hooks.match_metric, hooks.gate_thresh
        self.iou_buffer, self.iou_buffer_lost = hooks.iou_buffer, hooks.iou_buffer_lost
        self.lost_buffer_reach, self.lost_cascade = hooks.lost_buffer_reach, hooks.lost_cascade
        self.gating_min_pairs = hooks.gating_min_pairs
        # oriented boxes: BoxMOT's rotated-box asso_func in every stage (the AKKF costs are axis-aligned)
        self._plain_iou = self.is_obb or (
            self.match_metric == "iou" and self.iou_buffer == 0 and self.iou_buffer_lost == 0)
        if not self._plain_iou and self._asso_func_base_name != "iou":
            raise ConfigError(
                f"{where}: match_metric / iou_buffer / iou_buffer_lost replace asso_func; got asso_func="
                f"{self._asso_func_base_name!r} with match_metric={self.match_metric!r}: set asso_func='iou'"
            )
        self._mark_unobserved = self.filter_params.aamd and self.filter_params.aamd_mode == "unobserved"
        self.kalman_filter = self._new_filter()
        self._predicted: tuple | None = None  # (pool, means, covariances) of the last batched prediction

    def _new_filter(self) -> BoxMOTAKKFFilter:
        """This tracker's own filter (the OBB one for oriented boxes); its tracks predict and update with it."""
        return (BoxMOTAKKFOBBFilter if self.is_obb else BoxMOTAKKFFilter)(**vars(self.filter_params))

    def _track_detections(self, dets: np.ndarray, img: np.ndarray, embs: np.ndarray | None = None,
                          masks: np.ndarray | None = None) -> np.ndarray:
        """BotSort's kernel: its stages in its order, for the kernel's (N, 6) rows ``x1, y1, x2, y2, conf, cls``.

        Without embeddings or oriented boxes the rows are split by score directly (:meth:`_split_rows`) and the pool
        joined by id (:func:`_join`), without BoxMOT's detection batches (their rows are the same); otherwise, or for
        rows BoxMOT's batch would refuse, BotSort's own method.
        """
        rows = self._split_rows(dets) if embs is None else None  # (BotSort's kernel does not read masks)
        if rows is None:
            return super()._track_detections(dets, img, embs, masks)
        dets, dets_first, dets_second = rows
        self.frame_count += 1
        activated, refind, lost, removed = [], [], [], []
        detections = self._create_detections(dets_first, None)  # no appearance features on this path
        unconfirmed, active_tracks = self._separate_tracks()
        strack_pool = _join(active_tracks, self.lost_stracks)
        _, u_track, u_detection = self._first_association(dets, dets_first, active_tracks, unconfirmed, img,
                                                          detections, activated, refind, strack_pool)
        self._second_association(dets_second, activated, lost, refind, u_track, strack_pool)
        _, _, u_new = self._handle_unconfirmed_tracks(u_detection, detections, activated, removed, unconfirmed)
        self._initialize_new_tracks(u_new, activated, [detections[i] for i in u_detection])
        self._update_track_states(removed)
        return self._prepare_output(activated, refind, lost, removed)

    def _split_rows(self, dets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """BotSort's ``_split_detections`` of (N, 6) rows: all, first-stage and low-score rows with their indices.

        The rows BoxMOT's detection batch reconstructs (``as_indexed_detections``: box, score, class, the row index;
        in the rows' dtype): first stage ``conf > track_high_thresh``, low-score
        ``track_low_thresh < conf < track_high_thresh``. None where BotSort's own split runs: embeddings, oriented
        boxes, other layouts, class ids that are not integers (BoxMOT's batch refuses them).
        """
        dets = np.asarray(dets)
        if self.use_embeddings or self.is_obb or dets.ndim != 2 or dets.shape[1] != 6 or dets.dtype.kind != "f":
            return None
        cls = dets[:, 5]
        if not np.equal(cls, np.floor(cls)).all():
            return None
        indexed = np.empty((len(dets), 7), dtype=dets.dtype)
        indexed[:, :6] = dets  # the class codes are int32-safe (BaseTracker's kernel codes): the batch's int32 cast
        indexed[:, 6] = np.arange(len(dets))  # changes none
        conf = indexed[:, 4]
        first = conf > self.track_high_thresh
        second = (conf > self.track_low_thresh) & (conf < self.track_high_thresh)
        return indexed, indexed[first], indexed[second]

    def _first_association(
        self, dets, dets_first, active_tracks, unconfirmed, img, detections, activated_stracks, refind_stracks,
        strack_pool,
    ):
        """BotSort's first stage, sparse for large pools and tracked-first with ``lost_cascade``.

        For ``aamd_mode="unobserved"`` it first tells the filter which tracks are lost. The sparse stage scores only the
        pairs that can cost less than 1 (:func:`akkf_plugin.association.first_stage_assignment`); it finds the same
        matches as BotSort's dense stage.
        """
        if self._mark_unobserved:
            self.kalman_filter.next_unobserved = np.fromiter(
                (t.state != TrackState.Tracked for t in strack_pool), bool, len(strack_pool)
            )
        n, m = len(strack_pool), len(detections)
        gated = gating_applies(n, m, self.gating_min_pairs, self._plain_iou, self.match_thresh, self.use_embeddings)
        try:  # BotSort's steps (prediction, camera motion), then its dense stage or the sparse one / the cascade
            self._multi_predict(strack_pool)
            self._apply_camera_motion_compensation(dets, img, strack_pool, unconfirmed)
            if self.cmc is not None:
                self._predicted = None  # the warp replaces the states
            if gated or self.lost_cascade:
                matches, u_track, u_detection = first_stage_assignment(
                    strack_pool, m, self, TrackState.Tracked, self.match_thresh, gated=gated,
                    boxes=lambda: self._boxes(strack_pool, detections),
                    dense_cost=lambda: self._first_association_cost(strack_pool, detections),
                    scores=(lambda: self._scores(detections)) if self.fuse_first_associate else None,
                )
            else:
                matches, u_track, u_detection = _stage(
                    _HIGH, self._first_association_cost, self.match_thresh, strack_pool, detections)
            self._apply_matches(matches, strack_pool, detections, activated_stracks, refind_stracks)
            return matches, u_track, u_detection
        finally:
            self.kalman_filter.next_unobserved = None

    def _first_association_cost(self, tracks, detections) -> np.ndarray:
        """BotSort's dense first-stage cost; without embeddings, its score fusion reads the rows' scores at once."""
        if self.use_embeddings:
            return super()._first_association_cost(tracks, detections)
        cost = self.association_distance(tracks, detections)
        if self.fuse_first_associate and cost.size:  # BoxMOT's fuse_score: 1 - (1 - cost) * conf, conf per column
            cost = 1 - (1 - cost) * self._scores(detections)
        return cost

    @staticmethod
    def _scores(detections) -> np.ndarray:
        """The detections' scores (float32, as ``np.array`` of their ``conf``), from the rows when they are built."""
        if isinstance(detections, _Detections):
            return detections.rows[:, 4]
        return np.array([d.conf for d in detections])

    def _multi_predict(self, pool: list) -> None:
        """``STrack.multi_predict`` of the pool, the states kept as one batch for the first stage.

        For plain ``STrack`` tracks of this tracker's filter: BoxMOT's steps (the scale velocity of tracks not in the
        Tracked state zeroed, one batched prediction, each track's state a row of it) without its per-track copies and
        grouping by filter; the batch is read by :meth:`_boxes` and :meth:`_apply_matches` until a state changes.
        Other tracks take BoxMOT's method.
        """
        self._predicted = None
        kalman = self.kalman_filter
        if (not pool or self.is_obb or _STRACK_BOX_OVERRIDES  # (pooled tracks are activated: they have a state)
                or not all(type(t) is STrack and t.kalman_filter is kalman for t in pool)):
            STrack.multi_predict(pool)  # dt: AKKF predicts one frame (no variable_dt)
            return
        # the lost tracks' mask reaches the filter as next_unobserved (_first_association)
        mean, cov = predict_pool(pool, TrackState.Tracked, lambda m, c, _: kalman.multi_predict(m, c))
        self._predicted = (pool, mean, cov)

    def _predicted_batch(self, tracks: list) -> tuple[np.ndarray, np.ndarray] | None:
        """The means (N, 8) and covariances (N, 8, 8) of the pool just predicted, unchanged (``predicted_states``)."""
        return predicted_states(self._predicted, tracks)

    def _second_association(self, dets_second, activated_stracks, lost_stracks, refind_stracks, u_track_first,
                            strack_pool):
        """BotSort's low-score stage, its matched tracks updated at once (:meth:`_apply_matches`)."""
        detections_second = self._low_score_detections(dets_second)
        remaining = [strack_pool[i] for i in u_track_first if strack_pool[i].state == TrackState.Tracked]
        matches, u_track, u_detection = _stage(
            _LOW, self.association_distance, self.second_match_thresh, remaining, detections_second)
        self._apply_matches(matches, remaining, detections_second, activated_stracks, refind_stracks)
        for i in u_track:
            track = remaining[i]
            if track.state != TrackState.Lost:
                track.mark_lost()
                lost_stracks.append(track)
        return matches, u_track, u_detection

    def _low_score_detections(self, dets_second) -> Sequence:
        """BotSort's ``STrack`` of each low-score row (never with features), built as the first stage's when read."""
        if self.is_obb or not len(dets_second) or _STRACK_BOX_OVERRIDES:
            return [STrack(det, id_allocator=self.id_allocator, max_obs=self.max_obs, is_obb=self.is_obb)
                    for det in dets_second]
        rows = np.asarray(dets_second, dtype=np.float32)
        return _Detections(rows, self._detection_template(rows[0]))

    def _handle_unconfirmed_tracks(self, u_detection, detections, activated_stracks, removed_stracks, unconfirmed):
        """BotSort's stage of the one-frame tracks against the unmatched detections, matches updated at once."""
        detections = [detections[i] for i in u_detection]
        matches, u_unconfirmed, u_detection = _stage(
            _UNCONFIRMED, self._unconfirmed_association_cost, self.unconfirmed_match_thresh, unconfirmed,
            detections)
        # one-frame tracks are in the Tracked state: every match is an update into activated, as in BotSort
        self._apply_matches(matches, unconfirmed, detections, activated_stracks, activated_stracks)
        for i in u_unconfirmed:
            track = unconfirmed[i]
            track.mark_removed()
            removed_stracks.append(track)
        return matches, u_unconfirmed, u_detection

    def _apply_matches(self, matches, tracks, detections, activated_stracks, refind_stracks) -> None:
        """BotSort's update (tracked) or re-activation (lost) of the matched tracks, with one stacked filter update.

        The posteriors are those of BoxMOT's per-track ``update`` (each track is matched once, so the order does not
        matter); the bookkeeping is each track's own, in the order of ``matches``.
        """
        batch = self._predicted_batch(tracks)
        self._predicted = None  # the matched tracks' states change now
        index = np.asarray(matches, dtype=np.intp).reshape(-1, 2)
        if not len(index):
            return
        pairs = index.tolist()  # Python ints: NumPy rows index slowly
        matched = [tracks[i] for i, _ in pairs]
        if batch is not None:  # the matched states, gathered from the prediction's arrays
            states = np.take(batch[0], index[:, 0], axis=0), np.take(batch[1], index[:, 0], axis=0)
        else:
            states = None
        if isinstance(detections, _Detections) and self._plain_boxes(matched):  # read from the rows' arrays
            rows = np.take(detections.rows, index[:, 1], axis=0)
            z = np.take(detections.xywh, index[:, 1], axis=0)  # each STrack's float32 xywh (the filter: float64)
            return self._apply_plain_matches(matched, (rows[:, 4], rows[:, 5], rows[:, 6]), z, activated_stracks,
                                             refind_stracks, states)
        dets = [detections[j] for _, j in pairs]

        def apply(k: int) -> None:
            track, det = matched[k], dets[k]
            if track.state == TrackState.Tracked:
                track.update(det, self.frame_count)
                activated_stracks.append(track)
            else:
                track.re_activate(det, self.frame_count, new_id=False)
                refind_stracks.append(track)

        z = np.asarray([t._measurement_for_update(d) for t, d in zip(matched, dets, strict=True)], dtype=np.float64)
        if self._bulk_updates(matched, dets):
            values = tuple([getattr(d, name) for d in dets] for name in ("conf", "cls", "det_ind"))
            return self._apply_plain_matches(matched, values, z, activated_stracks, refind_stracks, states)
        update_matched(self.kalman_filter, matched, z, apply)

    def _bulk_updates(self, tracks: list, dets: list) -> bool:
        """Whether matched ``tracks`` and ``dets`` take :meth:`_apply_plain_matches` (else BoxMOT's per-track steps).

        They do when all are plain ``STrack`` objects and the detections carry no appearance feature.
        """
        return self._plain_boxes(tracks) and all(type(d) is STrack and d.curr_feat is None for d in dets)

    def _apply_plain_matches(self, tracks: list, values: tuple, z: np.ndarray, activated: list, refind: list,
                             states: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """``STrack.update`` (tracked) / ``re_activate`` (lost) of K plain tracks, the filter and boxes stacked.

        For plain ``STrack`` tracks and detections without appearance features (fewer calls per track): one stacked
        filter update, the history boxes (``xyxy`` of each posterior, float32) for all K at once, then BoxMOT's
        per-track bookkeeping of those two methods in one loop: counters, state, the detection's score, class and
        index, the class histogram (``update_cls``), the history and BoxMOT's ``meta``
        (``sync_track_meta(track, TRACKED)``: the fields these two methods change; id, start frame and the others stay
        as the activation synced them).
        """
        if states is None:
            states = np.asarray([t.mean for t in tracks]), np.asarray([t.covariance for t in tracks])
        mean, cov = self.kalman_filter.multi_update(*states, z)
        history = _xyxy(mean).astype(np.float32)  # _xyxy reads the box columns 0-3 of the states
        frame, tracked, common_tracked = self.frame_count, TrackState.Tracked, CommonTrackState.TRACKED
        for track, conf, cls, ind, m, c, box in zip(tracks, *values, mean, cov, history, strict=True):
            if track.state == tracked:
                track.tracklet_len += 1
                activated.append(track)
            else:
                track.tracklet_len = 0
                refind.append(track)
            track.mean, track.covariance = m, c
            track.state, track.is_activated, track.frame_id = tracked, True, frame
            track.conf, track.cls, track.det_ind = conf, cls, ind
            hist = track.cls_hist
            if len(hist) == 1 and hist[0][0] == cls:  # update_cls of the one class seen so far: its score sum grows
                hist[0][1] += conf  # (and the class stays cls, a float32 as every detection's)
            else:
                track.update_cls(cls, conf)
            track.history_observations.append(box)
            meta = track.meta
            meta.state, meta.frame_id, meta.is_activated = common_tracked, frame, True
            meta.conf, meta.cls, meta.det_ind = conf, track.cls, ind

    def _create_detections(self, dets_first, features_high):
        """BotSort's ``STrack`` of each first-stage detection row, each built when first read.

        Without embeddings or oriented boxes: a :class:`_Detections` sequence of the rows, the boxes converted at once
        (BoxMOT's ``xyxy2xywh`` of the float32 rows). The matched detections are read from its arrays
        (:meth:`_apply_matches`); only the ones another stage or a birth reads become ``STrack`` objects.
        Embeddings and oriented boxes take BoxMOT's own path.
        """
        if self.use_embeddings or self.is_obb or not len(dets_first) or _STRACK_BOX_OVERRIDES:
            return super()._create_detections(dets_first, features_high)
        rows = np.asarray(dets_first, dtype=np.float32)
        return _Detections(rows, self._detection_template(rows[0]))

    def _detection_template(self, row: np.ndarray) -> dict:
        """:func:`_strack_template` of this tracker's id allocator and ``max_obs``, built once (again on a change)."""
        template = self.__dict__.get("_strack_template")
        if template is None or template["id_allocator"] is not self.id_allocator or template["max_obs"] != self.max_obs:
            template = self._strack_template = _strack_template(self.id_allocator, self.max_obs, row)
        return template

    def _boxes(self, tracks, dets) -> tuple[np.ndarray, np.ndarray]:
        """Centre boxes ``xc, yc, w, h`` of tracks (N, 4) and detections (M, 4), each ``_current_aabb_xywh``.

        The tracks' from the predicted batch when they are that pool, else from their stacked states (plain tracks), the
        detections' from :meth:`_create_detections`' bulk conversion when they are its list (the same values).
        """
        batch = self._predicted_batch(tracks)
        if batch is not None:
            t_xywh = batch[0][:, :4].copy()
        elif tracks and self._plain_boxes(tracks):  # _current_aabb_xywh of a state: its box columns 0-3
            t_xywh = _states(tracks)[:, :4]
        else:
            t_xywh = np.asarray([t._current_aabb_xywh() for t in tracks], dtype=np.float64).reshape(-1, 4)
        if isinstance(dets, _Detections):
            return t_xywh, dets.xywh.astype(np.float64)
        return t_xywh, np.asarray([d._current_aabb_xywh() for d in dets], dtype=np.float64).reshape(-1, 4)

    def association_distance(self, atracks, btracks) -> np.ndarray:
        """Cost (N, M) in [0, 1] of every association stage (first, low-score, unconfirmed).

        BoxMOT's ``asso_func`` by default; with a non-default ``match_metric`` or IoU buffer, AKKF's tiny-target
        costs (buffered IoU, centre or Mahalanobis gate: :func:`akkf_plugin.association.pool_cost`), as Ultralytics
        AKKF. Lost tracks use ``iou_buffer_lost``.
        """
        if self._plain_iou or isinstance(atracks, np.ndarray) or isinstance(btracks, np.ndarray):
            return super().association_distance(atracks, btracks)
        if not len(atracks) or not len(btracks):
            return np.zeros((len(atracks), len(btracks)))
        return pool_cost(atracks, *self._boxes(atracks, btracks), self.match_metric, self.iou_buffer,
                         self.iou_buffer_lost, self.gate_thresh, TrackState.Tracked, self.lost_buffer_reach)

    def _prepare_output(self, activated_stracks, refind_stracks, lost_stracks, removed_stracks) -> np.ndarray:
        """BotSort's bookkeeping and confirmed rows (TFPS on), plus TFPS-off births and coasted rows; (M, 8) float32.

        The bookkeeping is BotSort's, in its order, with the end-of-frame duplicate test scored on overlapping pairs
        only (:meth:`_merge_pools`); the rows are :meth:`format_outputs`', for all tracks at once.
        """
        self._merge_pools(activated_stracks, refind_stracks, lost_stracks, removed_stracks)
        confirmed = self.format_outputs([t for t in self.active_tracks if t.is_activated], dtype=np.float32)
        return self._with_births_and_coasted(confirmed)

    def _merge_pools(self, activated: list, refind: list, lost: list, removed: list, dup_thresh: float = 0.15) -> None:
        """``BotSort._prepare_output``'s pool updates; the tracked-vs-lost duplicate test on all pairs at once.

        BoxMOT's ``remove_duplicate_stracks`` scores every (tracked, lost) pair with ``iou_batch``; here the pairs are
        scored at once (above 4096 pairs only those whose boxes may overlap), with the same float64 IoU of the same
        ``xyxy`` boxes, and the younger track of a duplicate pair goes (a tie drops the tracked one), as there.
        """
        # BoxMOT's joint_stracks / sub_stracks by track id (_join, _sub: every BotSort track has its ``id``)
        tracked = _join(_join([t for t in self.active_tracks if t.state == TrackState.Tracked], activated), refind)
        lost_pool = _sub(self.lost_stracks, tracked)
        lost_pool.extend(lost)
        lost_pool = _sub(lost_pool, self.removed_stracks)
        self.removed_stracks.extend(removed)
        if not tracked or not lost_pool:  # no pair: no duplicate
            self.active_tracks, self.lost_stracks = tracked, lost_pool
            return
        if not self._plain_boxes(tracked) or not self._plain_boxes(lost_pool):
            self.active_tracks, self.lost_stracks = remove_duplicate_stracks(tracked, lost_pool)
            return
        a, b = (_states(ts) for ts in (tracked, lost_pool))
        if len(a) * len(b) <= 4096:  # every pair, as BoxMOT scores them
            rows, cols = np.divmod(np.arange(len(a) * len(b)), len(b))
        else:
            rows, cols = overlapping_pairs(a, b)
        xa, xb = (np.take(_xyxy(x), k, axis=0) for x, k in ((a, rows), (b, cols)))  # per box, then per pair
        cost = 1 - _pair_iou(xa, xb)  # iou_distance's float64 cost of each pair
        self.active_tracks, self.lost_stracks = drop_duplicates(tracked, lost_pool, rows, cols, cost < dup_thresh,
                                                                track_duration)

    def _plain_boxes(self, tracks: list) -> bool:
        """Whether ``tracks`` are BoxMOT ``STrack`` objects whose box is their state's ``xyxy`` (no OBB, override)."""
        return (not self.is_obb and not _STRACK_BOX_OVERRIDES and set(map(type, tracks)) <= _PLAIN_TRACK
                and all(t.mean is not None for t in tracks))

    def format_outputs(self, tracks, dtype=np.float32) -> np.ndarray:
        """BoxMOT's output rows ``x1, y1, x2, y2, id, conf, cls, det_ind`` of ``tracks``, built for all at once.

        For plain ``STrack`` tracks (:meth:`_plain_boxes`) the same values as BoxMOT's per-track
        ``format_outputs``: the state's ``xyxy`` in float64, then every column cast to ``dtype``; ``int`` of the id,
        class and detection index and ``float`` of the score first. Other tracks take BoxMOT's own method.
        """
        tracks = list(tracks)
        if not tracks or not self._plain_boxes(tracks):
            return super().format_outputs(tracks, dtype=dtype)
        rows = np.empty((len(tracks), 8))  # float64, each column cast to dtype once, by format_output_rows
        rows[:, :4] = _xyxy(_states(tracks))
        # int(id), float(conf), int(cls), int(det_ind): each column in its own dtype first (NumPy converts a list of
        # float32 scalars to float64 slowly), int() as trunc (+ 0.0: int(-0.5) is 0, not -0.0)
        rows[:, 4] = [t.id for t in tracks]
        rows[:, 5] = np.array([t.conf for t in tracks])
        for k, column in ((6, [t.cls for t in tracks]), (7, [t.det_ind for t in tracks])):
            rows[:, k] = np.trunc(column) + 0.0
        return self.format_output_rows(rows, dtype=dtype)

    def _with_births_and_coasted(self, confirmed: np.ndarray) -> np.ndarray:
        """``confirmed`` rows plus, with TFPS off, tracks born this frame and, with coasting, coasted lost tracks.

        The rows are BoxMOT's ``format_output_row`` of each (float32: output box, id, score, class as the track holds
        it, detection index; -1 for a coasted track, whose box is its prediction, Sec. 3.2.2), built at once.
        """
        if self.tfps and not self.coast_frames:
            return confirmed
        shown, coasted, coasted_boxes = self._output_tracks(shown=not self.tfps)
        births = [t for t in shown if not t.is_activated]
        if not births and not coasted:
            return confirmed
        parts = [confirmed]
        if births:
            parts.append(_output_rows(self._boxes_of(births), births))
        if coasted:
            parts.append(_output_rows(coasted_boxes, coasted, det_ind=-1))
        return np.concatenate(parts)

    def iter_tracks_for_display(self, show_kf_preds: bool = False):
        """The tracks ``plot_results`` draws: without ``show_kf_preds``, exactly those :meth:`update` output.

        BoxMOT's own choice draws every active track, unconfirmed births included, and no coasted one; here the
        shown tracks are drawn solid and the coasted ones dashed, as predictions. ``show_kf_preds``: BoxMOT's view.
        """
        if show_kf_preds:
            yield from super().iter_tracks_for_display(show_kf_preds=True)
            return
        shown, coasted, _ = self._output_tracks()
        for track in shown:
            yield track, "confirmed", "solid"
        for track in coasted:
            yield track, "predicted", "dashed"

    def _boxes_of(self, tracks: list) -> np.ndarray:
        """The tracks' output boxes (K, 4) ``xyxy`` or (K, 5) ``xc, yc, w, h, angle`` (OBB), float32 (BoxMOT's rows).

        For K >= 1 tracks: oriented ones one by one (``xywha``), the others at once (each ``xyxy`` is
        ``xywh2xyxy`` of the state's box columns in float64, then float32).
        """
        if self.is_obb:
            return np.asarray([np.float32(t.xywha) for t in tracks])
        return _xyxy(_states(tracks)).astype(np.float32)

    def _output_tracks(self, shown: bool = True) -> tuple[list, list, np.ndarray | None]:
        """This frame's shown tracks (TFPS; ``shown=False``: none), its coasted ones and their float32 output boxes.

        The coasted box is the output precision (``xyxy``, or ``xc, yc, w, h, angle`` for OBB; None without coasted
        tracks); BoxMOT rejects degenerate output boxes (``x2 <= x1`` or ``y2 <= y1`` in float32): those tracks are
        not output.
        """
        tracks, coasted = select_output_tracks(self.active_tracks if shown else [], self.lost_stracks,
                                               self.frame_count, tfps=self.tfps, coast_frames=self.coast_frames,
                                               lost_state=TrackState.Lost, coast_min_hit_rate=self.coast_min_hit_rate)
        if not coasted:
            return tracks, [], None
        boxes = self._boxes_of(coasted)
        if self.is_obb:  # w, h >= 1e-4 in the OBB filter's state: never degenerate
            return tracks, coasted, boxes
        keep = np.flatnonzero((boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1]))
        return tracks, [coasted[k] for k in keep.tolist()], boxes[keep]

    def update(self, detections, frame=None, *, timestamp_s=None):
        """BoxMOT's ``BaseTracker.update``, its NumPy rows parsed by array checks (:func:`_parsed_rows`).

        The same checks, errors and result as BoxMOT's per-row parse; nothing else differs.
        """
        token = _OWN_ROWS.set(detections)
        try:
            return super().update(detections, frame, timestamp_s=timestamp_s)
        finally:
            _OWN_ROWS.reset(token)

    def _update_arrays(self, **kwargs) -> Any:
        """BoxMOT's ``BaseTracker._update_arrays`` for NumPy rows in and out, without re-validating this kernel's rows.

        The input side is BoxMOT's, in its order (class catalog, kernel class codes, the frame's size, the image for
        CMC); the output rows are the kernel's float32 rows as float64 with the class decoded, laid out as BoxMOT's
        ``pack_numpy_track_rows`` lays them. What BoxMOT checks there (finite boxes with ``x2 > x1``, scores in [0, 1],
        distinct integer ids, detection indices in range) holds by construction of :meth:`_prepare_output`
        (``tests/test_boxmot_contract.py`` holds this to BoxMOT's own method row for row); its checks cost a third of
        the update at 5 targets. ``Detections`` in (``Tracks`` out), oriented boxes, per-class tracking and
        ReID embeddings take BoxMOT's method.
        """
        if not kwargs["numpy_output"] or self.is_obb or self.per_class or self.use_embeddings:
            return super()._update_arrays(**kwargs)
        class_ids, frame = kwargs["class_ids"], kwargs["frame"]
        # BoxMOT's class checks and codes, once per class: the catalog checks a set of ids, and the codes are
        # allocated in the order the classes first appear, as BoxMOT's pass over every row allocates them
        if len(class_ids) and (class_ids == class_ids[0]).all():  # one class (the usual drone detector)
            self.class_catalog.validate_ids([int(class_ids[0])])
            codes = np.full(len(class_ids), self._encode_kernel_class_id(int(class_ids[0])))  # int64
        else:
            classes, first, inverse = np.unique(class_ids, return_index=True, return_inverse=True)
            self.class_catalog.validate_ids(classes.tolist())
            code_of = {k: self._encode_kernel_class_id(int(classes[k])) for k in np.argsort(first).tolist()}
            codes = np.array([code_of[k] for k in range(len(classes))])[inverse]  # ints: int64, as BoxMOT's list
        dets = np.column_stack((kwargs["geometry"], kwargs["scores"], codes))  # the kernel reads them as float32
        if frame is not None:
            height, width = frame_image_size(frame)
            self._initialize_frame_dimensions(width=width, height=height)
        img = self._frame_to_bgr(frame) if self.requirements.frame else None  # CMC reads it (and needs every frame)
        raw = self._track_detections(dets=dets, img=img)
        schema = self.detection_layout.schema
        rows = np.empty((len(raw), 8))
        rows[:, :4] = raw[:, :4]
        for k, col in enumerate((schema.track_id_index, schema.track_conf_index, schema.track_class_index,
                                 schema.track_detection_index), start=4):
            rows[:, k] = raw[:, col]
        if len(rows) and (rows[:, 6] == rows[0, 6]).all():  # one class
            rows[:, 6] = self._decode_kernel_class_id(int(rows[0, 6]))
        elif len(rows):
            codes, inverse = np.unique(rows[:, 6], return_inverse=True)
            rows[:, 6] = np.array([self._decode_kernel_class_id(int(c)) for c in codes.tolist()])[inverse]
        return rows

    def reset(self) -> None:
        """Restart the sequence: tracks, IDs (from 0, as BoxMOT) and a fresh filter with the same parameters."""
        super().reset()
        self.kalman_filter = self._new_filter()
        self._predicted = None
