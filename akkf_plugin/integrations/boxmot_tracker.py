"""AKKF as a BoxMOT 25 tracker: BoxMOT's own ``BotSort`` with the AKKF filter, TFPS and predictive coasting.

The class is an adapter, not a second implementation: association, lifecycle, CMC, ReID and the public
``update(detections, frame)`` contract are BoxMOT's ``BotSort``/``BaseTracker``; the mathematics is
:class:`akkf_plugin.kalman.AKKFKalmanFilter`; the output decision is :func:`akkf_plugin.pipeline.select_output_tracks`.

Input: ``(N, 6)`` rows ``x1, y1, x2, y2, conf, cls`` (pixels, conf in [0, 1], integer cls) or a BoxMOT
``Detections``. Output: ``(M, 8)`` float64 rows ``x1, y1, x2, y2, id, conf, cls, det_ind`` (or ``Tracks``); a
coasted track has its predicted box and ``det_ind = -1``. Invalid rows are rejected by BoxMOT's ``BaseTracker``
(``ValueError`` before any state changes), exactly as for every BoxMOT tracker.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from boxmot.structures import GeometryKind
from boxmot.trackers.box.botsort.track import TrackState
from boxmot.trackers.box.botsort.tracker import BotSort

from ..config import ByteTrackHooksConfig, ConfigError, FilterParams
from ..kalman import AKKFKalmanFilter
from ..pipeline import select_output_tracks

__all__ = ("AKKFBotSort", "BoxMOTAKKFFilter")

_FILTER_DEFAULTS = FilterParams()  # constructor defaults come from the one validated source
_HOOK_DEFAULTS = ByteTrackHooksConfig()
MIN_BOX_SIZE = 1e-4  # BoxMOT's KalmanFilterXYWH keeps w, h >= 1e-4 after every step; we keep its invariant


class BoxMOTAKKFFilter(AKKFKalmanFilter):
    """:class:`AKKFKalmanFilter` with the call signatures BoxMOT's box tracks use; no mathematics of its own.

    BoxMOT calls ``initiate(z)``, ``predict(mean, cov, dt=...)``, ``multi_predict(mean, cov, dt=...)`` (one call per
    filter object, over an (N, 8) mean and (N, 8, 8) covariance) and ``update(mean, cov, z)``. AKKF is defined for a
    fixed frame step (paper Sec. 3.1, ``dt = 1``), so an explicit ``dt`` is refused.
    """

    ndim = 4

    @staticmethod
    def _fixed_step(dt: float | None) -> None:
        if dt is not None:
            raise ValueError(
                f"AKKF predicts over one frame (dt = 1, paper Sec. 3.1); got dt={dt!r}. Use variable_dt=False."
            )

    def multi_predict(
        self, mean: np.ndarray, covariance: np.ndarray, *, dt: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Predict N tracks with per-track ``F_k``: (N, 8), (N, 8, 8) -> same shapes; w, h kept >= 1e-4 as BoxMOT."""
        self._fixed_step(dt)
        if len(mean) == 0:
            return np.array(mean, dtype=np.float64), np.array(covariance, dtype=np.float64)
        mean, covariance = super().multi_predict(mean, covariance)
        np.maximum(mean[:, 2:4], MIN_BOX_SIZE, out=mean[:, 2:4])
        return mean, covariance

    def predict(
        self, mean: np.ndarray, covariance: np.ndarray, *, dt: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Predict one track: (8,), (8, 8) -> same shapes (through :meth:`multi_predict`)."""
        self._fixed_step(dt)
        return super().predict(mean, covariance)

    def update(
        self, mean: np.ndarray, covariance: np.ndarray, measurement: np.ndarray, confidence: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Correct with a box ``(xc, yc, w, h)``; BoxMOT's default ``confidence=0.0`` means no NSA scaling."""
        mean, covariance = super().update(mean, covariance, measurement, confidence or None)
        mean[2:4] = np.maximum(mean[2:4], MIN_BOX_SIZE)
        return mean, covariance


class AKKFBotSort(BotSort):
    """BoxMOT's BoT-SORT with the Adaptive Kinematic Kalman Filter, TFPS and predictive coasting (paper Sec. 3).

    Args:
        aamd, pavb, dmne, alpha, beta, gamma, kappa, eps: AKKF filter parameters (Sec. 3.1), validated by
            :class:`akkf_plugin.config.FilterParams`; defaults are that class's defaults.
        tfps (bool): Transient false-positive suppression (Sec. 3.2.1): output confirmed tracks only. False also
            outputs tracks born this frame.
        coast_frames (int): ``tau_coast`` (Sec. 3.2.2): lost tracks whose last association is at most this many
            frames ago are output with their predicted box and ``det_ind = -1``; must not exceed the lost-track
            lifetime ``int(frame_rate / 30 * track_buffer)``.
        **kwargs: every option of BoxMOT's ``BotSort`` and ``BaseTracker`` under BoxMOT's names (``use_cmc``,
            ``cmc_method``, ``use_embeddings``, ``proximity_thresh``, ``appearance_thresh``, ``per_class``, ...);
            an unknown option is a ``TypeError`` as for every BoxMOT tracker. ``variable_dt`` and the ``kf_*``
            noise scales are not supported (AKKF's noise terms are its own; ``ValueError``).

    Only axis-aligned boxes: AKKF's state is ``[xc, yc, w, h, vx, vy, vw, vh]``; ``is_obb=True`` raises ValueError.
    """

    supported_geometry_kinds = frozenset({GeometryKind.AABB})
    supports_variable_dt = False

    def __init__(
        self,
        aamd: bool = _FILTER_DEFAULTS.aamd,
        pavb: bool = _FILTER_DEFAULTS.pavb,
        dmne: bool = _FILTER_DEFAULTS.dmne,
        alpha: float = _FILTER_DEFAULTS.alpha,
        beta: float = _FILTER_DEFAULTS.beta,
        gamma: float = _FILTER_DEFAULTS.gamma,
        kappa: float = _FILTER_DEFAULTS.kappa,
        eps: float = _FILTER_DEFAULTS.eps,
        tfps: bool = _HOOK_DEFAULTS.tfps,
        coast_frames: int = _HOOK_DEFAULTS.coast_frames,
        **kwargs: Any,
    ) -> None:
        where = type(self).__name__
        try:  # validate before BotSort allocates anything; errors name the key and its allowed range
            self.filter_params = FilterParams(
                aamd=aamd, pavb=pavb, dmne=dmne, alpha=alpha, beta=beta, gamma=gamma, kappa=kappa, eps=eps
            )
            # track_buffer: checked against BoxMOT's frame-rate-scaled lifetime below, not here
            hooks = ByteTrackHooksConfig(tfps=tfps, coast_frames=coast_frames, track_buffer=sys.maxsize)
        except ConfigError as e:
            raise ConfigError(f"{where}: {e}") from None
        super().__init__(**kwargs)
        if hooks.coast_frames > self.max_time_lost:
            raise ConfigError(
                f"{where}: coast_frames ({coast_frames}) must be <= the lost-track lifetime max_time_lost "
                f"({self.max_time_lost} = int(frame_rate / 30 * track_buffer)): a removed track cannot coast"
            )
        self.tfps, self.coast_frames = hooks.tfps, hooks.coast_frames
        self.kalman_filter = self._new_filter()

    def _new_filter(self) -> BoxMOTAKKFFilter:
        """This tracker's own filter; every track it creates predicts and updates with it (single and batched)."""
        return BoxMOTAKKFFilter(**vars(self.filter_params))

    def _prepare_output(self, activated_stracks, refind_stracks, lost_stracks, removed_stracks) -> np.ndarray:
        """BotSort's bookkeeping and confirmed rows (TFPS on), plus TFPS-off births and coasted rows; (M, 8) float32."""
        confirmed = super()._prepare_output(activated_stracks, refind_stracks, lost_stracks, removed_stracks)
        if self.tfps and not self.coast_frames:
            return confirmed
        shown, coasted = select_output_tracks(
            self.active_tracks,
            self.lost_stracks,
            self.frame_count,
            tfps=self.tfps,
            coast_frames=self.coast_frames,
            lost_state=TrackState.Lost,
        )
        rows = [
            self.format_output_row(t.xyxy, t.id, t.conf, t.cls, t.det_ind) for t in shown if not t.is_activated
        ]
        for t in coasted:  # Sec. 3.2.2: predicted box (the track was predicted this frame, not updated), det_ind -1
            box = t.xyxy
            if box[2] > box[0] and box[3] > box[1]:  # BoxMOT rejects degenerate output boxes
                rows.append(self.format_output_row(box, t.id, t.conf, t.cls, -1))
        if not rows:
            return confirmed
        return np.vstack([confirmed, np.asarray(rows, dtype=np.float32)])

    def reset(self) -> None:
        """Restart the sequence: tracks, IDs (from 0, as BoxMOT) and a fresh filter with the same parameters."""
        super().reset()
        self.kalman_filter = self._new_filter()
