"""A weight-free detector of small hot spots in thermal (TIR) frames: classical IR small-target detection.

Steps per frame (OpenCV and NumPy only, no weights):

1. grey, smoothed with a small Gaussian (``blur``): a matched filter for blobs a few pixels wide;
2. local background suppression by a white top-hat, ``T = I - open(I, K)`` with a square ``kernel`` larger than any
   target: structures wider than the kernel (sky gradient, clouds, buildings) vanish, small warm blobs remain
   (a black top-hat ``close(I, K) - I`` for dark targets);
3. adaptive threshold from robust statistics of ``T``: ``mu = median(T)``, ``sigma = P84(T) - median(T)``;
4. hysteresis with connected components: pixels ``T > mu + k_grow * sigma`` form the components (their bounding
   box is the detection box); a component is kept only if its peak exceeds ``mu + k_seed * sigma`` and its area and
   sides are in range;
5. confidence from the local contrast ``snr = (peak - mu) / sigma`` through a logistic,
   ``conf = 1 / (1 + exp(-(snr - snr_mid) / snr_width))``, so weak blobs get the low scores that the tracker's
   second (low-score) association uses and strong ones high scores.

Frames in: (H, W, 3) uint8 BGR or (H, W) grey. Detections out: (N, 6) float32 ``x1, y1, x2, y2, conf, cls`` with
class 0 (``"target"``), boxes in pixel-edge coordinates (a component over columns 3..10 gives ``x1 = 3, x2 = 11``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .base import empty_detections, params_from_kwargs

__all__ = ("HotSpotDetector", "HotSpotParams")

POLARITIES = ("bright", "dark", "both")


@dataclass(frozen=True)
class HotSpotParams:
    """Parameters of :class:`HotSpotDetector` (pixels, grey levels in noise sigmas)."""

    kernel: int = 21  # top-hat structuring element side; must exceed the largest target (~14 px)
    blur: float = 1.0  # Gaussian pre-smoothing sigma (0: none)
    k_seed: float = 7.0  # a component's peak must exceed mu + k_seed * sigma
    k_grow: float = 3.0  # component pixels exceed mu + k_grow * sigma
    min_area: int = 8  # smallest component (pixels); drops single-pixel noise and tiny sparkles
    max_area: int = 900  # largest component (pixels)
    max_side: int | None = None  # largest box side (pixels); None: the kernel side, since the top-hat only
    # isolates objects narrower than its kernel and wider residuals are leaked background (building edges)
    snr_mid: float = 10.0  # local contrast (in sigmas) that gets conf 0.5
    snr_width: float = 2.0  # logistic width of the confidence (in sigmas)
    polarity: str = "bright"  # 'bright' (hot targets), 'dark' (cold) or 'both'
    max_detections: int = 300  # keep at most this many, highest confidence first
    stats_stride: int = 4  # median and percentile are computed on every stride-th pixel in each direction (speed)

    def __post_init__(self) -> None:
        if self.kernel < 3 or self.kernel % 2 == 0:
            raise ValueError(f"kernel must be an odd integer >= 3, got {self.kernel}")
        if not 0 < self.k_grow <= self.k_seed:
            raise ValueError(f"need 0 < k_grow <= k_seed, got k_grow={self.k_grow}, k_seed={self.k_seed}")
        if self.polarity not in POLARITIES:
            raise ValueError(f"polarity must be one of {POLARITIES}, got {self.polarity!r}")
        if self.min_area < 1 or self.max_area < self.min_area:
            raise ValueError(f"need 1 <= min_area <= max_area, got {self.min_area}, {self.max_area}")
        if self.snr_width <= 0 or self.blur < 0 or self.stats_stride < 1:
            raise ValueError("snr_width must be > 0, blur >= 0 and stats_stride >= 1")


@dataclass
class HotSpotDetector:
    """Weight-free thermal hot-spot detector; ``detector(frame) -> (N, 6) x1, y1, x2, y2, conf, cls``.

    Example:
        >>> import numpy as np
        >>> frame = np.random.default_rng(0).normal(80, 2, (64, 96)).clip(0, 255).astype(np.uint8)
        >>> frame[30:36, 20:30] += 40  # one warm 10x6 blob
        >>> det = HotSpotDetector()(frame)
        >>> len(det), bool(det[0, 0] <= 20 < 30 <= det[0, 2] + 1)
        (1, True)
    """

    params: HotSpotParams = field(default_factory=HotSpotParams)
    names: dict[int, str] = field(default_factory=lambda: {0: "target"})

    @classmethod
    def from_kwargs(cls, **kwargs) -> HotSpotDetector:
        """Build with :class:`HotSpotParams` fields as keyword arguments (unknown keys are an error)."""
        return cls(params_from_kwargs(HotSpotParams, "hot-spot", kwargs))

    def __call__(self, frame: np.ndarray, conf: float | None = None) -> np.ndarray:
        """Detect hot spots in one frame ((H, W, 3) BGR or (H, W) grey, uint8) -> (N, 6) float32.

        ``conf``: also drop detections scored below it (the hysteresis already bounds the lowest score).
        """
        gray = _to_gray(frame)
        p = self.params
        if p.blur > 0:
            gray = cv2.GaussianBlur(gray, (0, 0), p.blur)
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (p.kernel, p.kernel))
        maps = []
        if p.polarity in ("bright", "both"):
            maps.append(cv2.morphologyEx(gray, cv2.MORPH_TOPHAT, kernel))
        if p.polarity in ("dark", "both"):
            maps.append(cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT, kernel))
        dets = [self._detect(t) for t in maps]
        out = np.concatenate(dets) if len(dets) > 1 else dets[0]
        if conf is not None:
            out = out[out[:, 4] >= conf]
        if len(out) > p.max_detections:
            out = out[np.argsort(-out[:, 4], kind="stable")[: p.max_detections]]
        return out

    def _detect(self, tophat: np.ndarray) -> np.ndarray:
        """Hysteresis components of one background-suppressed (H, W) float32 map -> (N, 6) float32."""
        p = self.params
        sample = tophat[:: p.stats_stride, :: p.stats_stride]
        # mu = median, sigma = 84.13th percentile - median: one Gaussian standard deviation of the upper side, where
        # the top-hat residual of noise is heavier-tailed than below the median (an opening cuts noise peaks);
        # both are unaffected by the few target pixels
        mu, upper = np.percentile(sample, (50.0, 84.13))
        mu, sigma = float(mu), max(float(upper - mu), 1e-3)
        grow = (tophat > mu + p.k_grow * sigma).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(grow, connectivity=8)
        if n <= 1:
            return empty_detections()
        # peak of each component over its seed pixels only (few), which is all the hysteresis test needs
        ys, xs = np.nonzero(tophat > mu + p.k_seed * sigma)
        peak = np.full(n, -np.inf)
        np.maximum.at(peak, labels[ys, xs], tophat[ys, xs])
        x, y, w, h, area = (stats[:, i] for i in range(5))
        side = p.kernel if p.max_side is None else p.max_side
        ok = (area >= p.min_area) & (area <= p.max_area) & (w <= side) & (h <= side)
        ok[0] = False  # label 0 is the background
        cand = np.flatnonzero(ok & np.isfinite(peak))
        snr = (peak[cand] - mu) / sigma
        conf = 1.0 / (1.0 + np.exp(-(snr - p.snr_mid) / p.snr_width))
        boxes = np.stack([x[cand], y[cand], x[cand] + w[cand], y[cand] + h[cand]], 1)
        return np.column_stack([boxes, conf, np.zeros(len(cand))]).astype(np.float32)


def _to_gray(frame: np.ndarray) -> np.ndarray:
    """(H, W) float32 grey from a (H, W), (H, W, 1) or (H, W, 3) BGR frame."""
    frame = np.asarray(frame)
    if frame.ndim == 3 and frame.shape[2] == 3:
        frame = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    elif frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[..., 0]
    elif frame.ndim != 2:
        raise ValueError(f"a frame must be (H, W), (H, W, 1) or (H, W, 3); got shape {frame.shape}")
    return frame.astype(np.float32, copy=False)
