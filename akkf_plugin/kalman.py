"""The Adaptive Kinematic Kalman Filter (AKKF): the one implementation of the AKKF mathematics in this package.

State ``x = [xc, yc, w, h, vx, vy, vw, vh]`` (box centre, size and their velocities, pixels and pixels/frame),
measurement ``z = [xc, yc, w, h]``, frame interval ``dt = 1``. The filter is stateless: tracks own their
``(mean, covariance)`` and pass them in, as in Ultralytics' ``KalmanFilterXYWH`` (a drop-in replacement) and
BoxMOT's BoT-SORT. Noise model of BoT-SORT: standard deviations proportional to the box size with weights
1/20 (position) and 1/160 (velocity); the measurement noise of the box size is the key ``size_noise`` (BoT-SORT's
1/20 at 0.05).

Relative to the constant-velocity filter, two terms depend on the state (paper Sec. 3.1):

- the transition ``F_k = F(x_{k-1})``: its velocity-retention diagonal ``r = diag(F)[4:8]`` is reduced by AAMD
  (``vx, vy``) and PAVB (``vw, vh``); ``F_k`` is used for the mean and the covariance, ``P = F P F^T + Q``;
- the measurement noise ``R_k = rho_k R`` (DMNE), ``rho`` from the measured and predicted aspect ratios.

With ``aamd = pavb = dmne = False`` it is the constant-velocity BoT-SORT filter.

A subclass may measure more than the box: with :attr:`AKKFKalmanFilter.ndim` = 5 the state is
``[xc, yc, w, h, theta, vx, vy, vw, vh, vtheta]`` (BoxMOT's oriented-box layout); the subclass gives the extra terms of
``Q``, ``R`` and the initial covariance, the AKKF terms act on the box only (the extra velocity is kept, ``r = 1``;
DMNE scales the box's measurement noise), and the Kalman steps below are the same for both.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .config import FilterParams

__all__ = ("AKKFKalmanFilter", "predict_pool", "predicted_states", "update_matched")

NDIM = 4  # measured box: xc, yc, w, h
STD_WEIGHT_POSITION = 1.0 / 20
STD_WEIGHT_VELOCITY = 1.0 / 160
_WH_TWICE_TWICE = np.array([2, 3, 2, 3, 2, 3, 2, 3])  # state columns w, h, w, h, w, h, w, h (_process_noise)
CHI2INV95 = {1: 3.8415, 2: 5.9915, 3: 7.8147, 4: 9.4877}  # 0.95 quantile of chi^2 with N degrees of freedom


def _add_to_diagonal(matrices: np.ndarray, values: np.ndarray) -> None:
    """``matrices[k] += diag(values[k])`` in place, for a C-ordered (K, d, d) stack and (K, d) values.

    The diagonal is a strided view of the flattened matrices (no fancy indexing); the callers pass new arrays.
    """
    k, d, _ = matrices.shape
    matrices.reshape(k, d * d)[:, :: d + 1] += values


class AKKFKalmanFilter:
    """Kalman filter for ``[xc, yc, w, h]`` boxes with state-dependent transition (AAMD, PAVB) and noise (DMNE).

    Args:
        aamd (bool): Area-adaptive motion damping of the position velocity (Sec. 3.1.1).
        pavb (bool): Perspective-aware braking of the scale velocity (Sec. 3.1.2).
        dmne (bool): Dynamic measurement noise from aspect-ratio consistency (Sec. 3.1.3).
        alpha (float): AAMD maximum damping, in [0, 1].
        beta (float): AAMD saturation area in px^2, > 0.
        gamma (float): PAVB braking strength in px, >= 0.
        kappa (float): DMNE sensitivity, >= 0.
        eps (float): PAVB floor on w and h in px, > 0.

    Examples:
        >>> kf = AKKFKalmanFilter(alpha=0.1, beta=100.0)
        >>> mean, cov = kf.initiate(np.array([50.0, 40.0, 10.0, 9.0]))
        >>> mean, cov = kf.predict(mean, cov)
        >>> mean, cov = kf.update(mean, cov, np.array([51.0, 40.5, 10.0, 9.0]))
    """

    ndim = NDIM  # measured dimensions: the box, then those a subclass adds (see the module docstring)

    def __init__(self, **params) -> None:
        self.params = FilterParams(**params)
        p = self.params
        self.aamd, self.pavb, self.dmne = p.aamd, p.pavb, p.dmne
        self.alpha, self.beta, self.gamma, self.kappa, self.eps = p.alpha, p.beta, p.gamma, p.kappa, p.eps
        n = self.ndim
        self._motion_mat = np.eye(2 * n)
        self._motion_mat[:n, n:] = np.eye(n)  # position += velocity * dt, dt = 1
        self._update_mat = np.eye(n, 2 * n)
        self._std_weight_position = STD_WEIGHT_POSITION
        self._std_weight_velocity = STD_WEIGHT_VELOCITY
        # Q's standard deviations per unit of w, h, w, h (position), then w, h, w, h (velocity): see _process_noise
        self._process_weights = np.repeat([self._std_weight_position, self._std_weight_velocity], 4)
        # R's standard deviations per unit of w, h (centre), then w, h (size): see _measurement_noise
        self._measurement_weights = np.repeat([self._std_weight_position, p.size_noise], 2)

    def __repr__(self) -> str:
        return f"AKKFKalmanFilter({self.params})"

    # ----------------------------------------------------------------------------------------------------------
    # State-dependent terms: the only places where AKKF differs from the constant-velocity filter.
    # ----------------------------------------------------------------------------------------------------------
    def retention(self, mean: np.ndarray, unobserved: np.ndarray | None = None) -> np.ndarray:
        """Velocity-retention terms ``diag(F_k)[4:8]`` for previous states ``mean`` of shape (N, 8); returns (N, 4).

        ``unobserved`` (N,) bool marks tracks that were not associated in the previous frame; with
        ``aamd_mode = "unobserved"`` AAMD damps only those (the paper's AAMD, ``"always"``, damps every prediction).

        AAMD (Sec. 3.1.1): ``D_xy = alpha * A / (A + beta)``, ``A = max(1, w*h)``; ``F[4,4] = F[5,5] = 1 - D_xy``.
        Since ``alpha`` is in [0, 1] and ``A / (A + beta)`` in (0, 1), the retention stays in [0, 1].

        PAVB (Sec. 3.1.2): ``D_w = gamma / max(w, eps)``, ``D_h = gamma / max(h, eps)``;
        ``F[6,6] = 1 - D_w``, ``F[7,7] = 1 - D_h``, floored at 0 (``gamma / eps`` may exceed 1; ``gamma >= 0``
        keeps them at most 1). The paper
        motivates PAVB by shrinking boxes (``v_w, v_h < 0``) but defines it as a retention term that "reduces
        excessive scale variation"; we brake both signs, which keeps ``F_k`` a function of the box size only (not
        of the velocity's sign), so the same ``F_k`` serves mean and covariance and growth drift is braked too.
        """
        r = np.ones((mean.shape[0], self.ndim))  # a measured dimension after the box keeps its velocity
        unobserved_only = self.params.aamd_mode == "unobserved"
        if self.aamd and not (unobserved_only and (unobserved is None or not unobserved.any())):  # else r = 1
            area = np.maximum(1.0, mean[:, 2] * mean[:, 3])
            damping = self.alpha * area / (area + self.beta)
            if unobserved_only:
                damping *= unobserved
            np.subtract(1.0, damping[:, None], out=r[:, :2])
        if self.pavb:  # at most 1 already (gamma >= 0), floored at 0
            np.maximum(1.0 - self.gamma / np.maximum(mean[:, 2:4], self.eps), 0.0, out=r[:, 2:4])
        return r

    def noise_scale(self, mean: np.ndarray, measurement: np.ndarray) -> np.ndarray | float:
        """DMNE anomaly factor ``rho = 1 + kappa * (|a_meas - a_pred| / a_pred)^2``, ``a = w / h`` (Sec. 3.1.3).

        ``mean`` is the predicted state (8,) or states (K, 8), ``measurement`` the box ``(xc, yc, w, h)`` (4,) or
        boxes (K, 4); returns rho of the same leading shape (1 when DMNE is off).
        """
        if not self.dmne:
            return np.ones(np.shape(mean)[:-1]) if np.ndim(mean) > 1 else 1.0
        a_pred = mean[..., 2] / mean[..., 3]
        a_meas = measurement[..., 2] / measurement[..., 3]
        return 1.0 + self.kappa * ((a_meas - a_pred) / a_pred) ** 2

    # ----------------------------------------------------------------------------------------------------------
    # Standard Kalman steps with the state-dependent terms plugged in.
    # ----------------------------------------------------------------------------------------------------------
    def initiate(self, measurement: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Start a track from one box ``(xc, yc, w, h)``; returns mean (8,) with zero velocity and covariance (8, 8)."""
        measurement = np.asarray(measurement, dtype=np.float64)
        mean = np.r_[measurement, np.zeros_like(measurement)]
        wh = np.r_[measurement[2:4], measurement[2:4]]
        std = np.r_[2 * self._std_weight_position * wh, 10 * self._std_weight_velocity * wh]
        return mean, np.diag(np.square(std))

    def _process_noise(self, mean: np.ndarray) -> np.ndarray:
        """Diagonal of the process noise ``Q`` for states (N, 8); returns (N, 8)."""
        return np.square(np.take(mean, _WH_TWICE_TWICE, axis=1) * self._process_weights)

    def multi_predict(
        self, mean: np.ndarray, covariance: np.ndarray, unobserved: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Predict N tracks at once, each with its own ``F_k``: mean (N, 8), covariance (N, 8, 8) -> same shapes.

        ``x = F_k x``, ``P = F_k P F_k^T + Q_k`` with ``F_k = [[I, I], [0, diag(r_k)]]`` (``r_k`` from
        :meth:`retention` of the previous state). Exploiting that structure avoids (N, 8, 8) matrix products:
        ``F P`` adds the velocity rows to the position rows and scales the velocity rows by ``r``.
        """
        mean = np.asarray(mean, dtype=np.float64)
        covariance = np.asarray(covariance, dtype=np.float64)
        n = self.ndim
        q = self._process_noise(mean)
        r = self.retention(mean, unobserved)
        new_mean = np.empty(mean.shape)
        np.add(mean[:, :n], mean[:, n:], out=new_mean[:, :n])  # position + velocity
        np.multiply(mean[:, n:], r, out=new_mean[:, n:])  # velocity * retention
        # Left multiplication F P: rows 0..3 += rows 4..7, rows 4..7 *= r.
        fp = np.empty(covariance.shape)
        np.add(covariance[:, :n], covariance[:, n:], out=fp[:, :n])
        np.multiply(covariance[:, n:], r[:, :, None], out=fp[:, n:])
        # Right multiplication (F P) F^T: the same on the columns.
        fpf = np.empty(covariance.shape)
        np.add(fp[:, :, :n], fp[:, :, n:], out=fpf[:, :, :n])
        np.multiply(fp[:, :, n:], r[:, None, :], out=fpf[:, :, n:])
        _add_to_diagonal(fpf, q)  # + Q
        return new_mean, fpf

    def predict(self, mean: np.ndarray, covariance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predict one track: mean (8,), covariance (8, 8) -> same shapes. See :meth:`multi_predict`."""
        m, c = self.multi_predict(np.asarray(mean)[None], np.asarray(covariance)[None])
        return m[0], c[0]

    def _innovation(
        self, mean: np.ndarray, covariance: np.ndarray, confidence: float | None, rho: float
    ) -> np.ndarray:
        """``S = H P H^T + rho R`` (4, 4), ``R`` of the state's size (:meth:`_measurement_noise`).

        ``confidence`` scales ``R`` by ``max(1 - confidence, 0.05)`` (NSA-Kalman, as Ultralytics does).
        """
        if confidence is not None:
            rho = rho * max(1.0 - float(confidence), 0.05)
        n = self.ndim
        s = covariance[:n, :n].copy()
        _add_to_diagonal(s[None], self._scaled_noise(mean[None], np.array([rho])))  # add rho R on the diagonal
        return s

    def _scaled_noise(self, mean: np.ndarray, rho: np.ndarray | None) -> np.ndarray:
        """Diagonal of ``rho R`` (K, ndim) for states (K, 2 ndim) and factors (K,): rho scales the box's terms.

        ``rho`` None stands for 1 for every state: ``R`` itself.
        """
        noise = self._measurement_noise(mean)
        if rho is not None:
            noise[:, :NDIM] *= rho[:, None]
        return noise

    def _measurement_noise(self, mean: np.ndarray) -> np.ndarray:
        """Diagonal of the measurement noise ``R`` for states (K, 8); returns (K, 4).

        ``(w/20)^2, (h/20)^2`` for the centre and ``(size_noise w)^2, (size_noise h)^2`` for the size; ``size_noise``
        0.05 is BoT-SORT's 1/20 for all four.
        """
        return np.square(np.take(mean, _WH_TWICE_TWICE[:4], axis=1) * self._measurement_weights)

    def project(
        self, mean: np.ndarray, covariance: np.ndarray, confidence: float | None = None, rho: float = 1.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Project a state into measurement space: returns ``H x`` (4,) and ``S = H P H^T + rho R`` (4, 4).

        ``rho`` is the DMNE factor (1: the plain filter); ``confidence`` as in :meth:`_innovation`.
        """
        return mean[: self.ndim].copy(), self._innovation(mean, covariance, confidence, rho)

    def update(
        self, mean: np.ndarray, covariance: np.ndarray, measurement: np.ndarray, confidence: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Correct one predicted state with a box ``(xc, yc, w, h)``: :meth:`multi_update` of one track."""
        conf = None if confidence is None else np.array([float(confidence)])
        m, c = self.multi_update(np.asarray(mean)[None], np.asarray(covariance)[None],
                                 np.asarray(measurement, dtype=np.float64)[None], conf)
        return m[0], c[0]

    def multi_update(
        self, mean: np.ndarray, covariance: np.ndarray, measurement: np.ndarray, confidence: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Correct K predicted states at once: mean (K, 8), covariance (K, 8, 8), boxes (K, 4) -> posteriors.

        ``K = P H^T S^-1``, ``x = x + K (z - H x)``, ``P = P - K S K^T`` with ``S = H P H^T + rho R`` (DMNE) and
        ``R`` of the predicted size (:meth:`_measurement_noise`); ``confidence`` (K,) scales ``R``
        by ``max(1 - confidence, 0.05)`` (NSA-Kalman). Because ``P H^T = P[:, :4]``, one stacked solve
        ``X = S^-1 P[:4, :]`` gives both ``K^T = X`` and ``K S K^T = P[:, :4] X``.
        """
        mean = np.asarray(mean, dtype=np.float64)
        covariance = np.asarray(covariance, dtype=np.float64)
        measurement = np.asarray(measurement, dtype=np.float64)
        rho = self.noise_scale(mean, measurement) if self.dmne else None  # None: 1 for every track, not applied
        if confidence is not None:
            nsa = np.maximum(1.0 - np.asarray(confidence, dtype=np.float64), 0.05)
            rho = nsa if rho is None else rho * nsa
        n = self.ndim
        s = covariance[:, :n, :n].copy()  # a new C-ordered array
        _add_to_diagonal(s, self._scaled_noise(mean, rho))  # add rho R on the diagonal
        gain_t = np.linalg.solve(s, covariance[:, :n])  # (K, 4, 8) = K^T
        innovation = (measurement - mean[:, :n])[:, None]  # (K, 1, 4)
        return mean + (innovation @ gain_t)[:, 0], covariance - covariance[:, :, :n] @ gain_t

    def gating_distance(
        self,
        mean: np.ndarray,
        covariance: np.ndarray,
        measurements: np.ndarray,
        only_position: bool = False,
        metric: str = "maha",
    ) -> np.ndarray:
        """Squared Mahalanobis (``"maha"``) or squared Euclidean (``"gaussian"``) distance of (M, 4) boxes; (M,)."""
        projected, s = self.project(mean, covariance)
        measurements = np.asarray(measurements, dtype=np.float64)
        if only_position:
            projected, s, measurements = projected[:2], s[:2, :2], measurements[:, :2]
        d = measurements - projected
        if metric == "gaussian":
            return np.sum(d * d, axis=1)
        if metric == "maha":
            z = np.linalg.solve(np.linalg.cholesky(s), d.T)
            return np.sum(z * z, axis=0)
        raise ValueError(f"invalid gating metric {metric!r}; expected 'maha' or 'gaussian'")


class _Posterior:
    """Stands in for a track's filter for one call: its ``update`` returns a posterior computed beforehand."""

    __slots__ = ("covariance", "mean")

    def update(self, *args: Any, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        return self.mean, self.covariance


def predict_pool(tracks: list, tracked_state: Any, predict: Any) -> tuple[np.ndarray, np.ndarray]:
    """Predict a pool of track objects as one batch; each track's state becomes a row of the returned arrays.

    As both host libraries' ``multi_predict``: the scale velocity (columns 6, 7) of tracks not in ``tracked_state``
    is zeroed first. ``predict(mean, cov, untracked)`` is the host filter's batched prediction ((N, 8), (N, 8, 8),
    the (N,) mask of those tracks); the result, ``(mean, cov)``, is what :func:`predicted_states` checks.
    """
    mean = np.asarray([t.mean for t in tracks])
    cov = np.asarray([t.covariance for t in tracks])
    untracked = np.fromiter((t.state != tracked_state for t in tracks), bool, len(tracks))
    mean[untracked, 6:8] = 0.0
    mean, cov = predict(mean, cov, untracked)
    for t, m, c in zip(tracks, mean, cov, strict=True):
        t.mean, t.covariance = m, c
    return mean, cov


def predicted_states(predicted: tuple | None, tracks: list) -> tuple[np.ndarray, np.ndarray] | None:
    """The (N, 8) means and (N, 8, 8) covariances of ``tracks`` if ``predicted`` is their batch, unchanged.

    ``predicted`` is ``(pool, mean, cov)`` as a host's batched prediction left it: each track's state a row of the
    two arrays. It holds for ``tracks`` when they are that pool object, not empty, and its first and last track's
    states are still rows of those arrays (camera-motion compensation and updates replace them; the hosts also drop
    the batch there). Saves stacking the pool's states again.
    """
    if predicted is None or predicted[0] is not tracks or not tracks:
        return None
    _, mean, cov = predicted
    if any(t.mean.base is not mean or t.covariance.base is not cov for t in (tracks[0], tracks[-1])):
        return None
    return mean, cov


def update_matched(kalman_filter: Any, tracks: list, measurements: np.ndarray, apply: Any) -> None:
    """Filter updates of K matched tracks in one stacked solve, then each library's own per-track bookkeeping.

    ``kalman_filter.multi_update`` corrects all K states (``track.mean`` (8,), ``track.covariance`` (8, 8)) with
    ``measurements`` (K, 4) at once; then ``apply(k)`` runs the library's update of track
    ``k`` (``STrack.update`` / ``re_activate``: state, score, features...) while the track's ``kalman_filter`` hands
    back that posterior. Works for any track object with ``mean``, ``covariance`` and ``kalman_filter``.
    """
    mean, cov = kalman_filter.multi_update(np.asarray([t.mean for t in tracks]),
                                           np.asarray([t.covariance for t in tracks]), measurements)
    stand_in = _Posterior()
    for k, track in enumerate(tracks):
        own = track.kalman_filter
        stand_in.mean, stand_in.covariance = mean[k], cov[k]
        track.kalman_filter = stand_in
        try:
            apply(k)
        finally:
            track.kalman_filter = own
