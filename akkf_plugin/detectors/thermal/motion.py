"""Global camera motion between consecutive thermal frames: a sub-pixel translation by phase correlation.

A pan/tilt platform moves the whole scene by nearly one translation per frame; the tiny targets cover too few pixels
to bias it. The estimate runs on a ``downscale``-times smaller frame (speed; by default the largest whole factor
that keeps the short side at 256 px or more: 1 at 320x256, 2 at 640x512), windowed so the frame edges do not wrap
around. The window is a Tukey window (flat over the middle, cosine tapers over the outer ``taper`` of each side), not
a Hann window: a Hann window keeps only the middle of the frame, where a lone drone over flat sky would then be all
the correlation sees, and the shift of the drone would be taken for the camera's; the horizon and tree lines near the
frame edges must count.

Phase correlation, computed here rather than by ``cv2.phaseCorrelate``:

- each frame's windowed DFT is whitened once (every complex entry divided by its modulus, :func:`unit_spectrum`) and
  kept for the next frame, so a frame costs one forward DFT instead of two;
- the correlation surface is ``IDFT(U_prev conj(U_cur))``, its peak at minus the shift; the sub-pixel shift is the
  centroid of the positive part of the 3x3 neighbourhood of the peak. The 5x5 centroid of ``cv2.phaseCorrelate`` is
  biased by up to 0.35 px at half-pixel shifts, because the side lobes of a sampled peak enter it; on real val frames
  shifted by known amounts the 3x3 one is about 4x closer
  (``tests/test_detectors_thermal.py::test_phase_correlation_subpixel``);
- whitened, every frequency counts alike, and above the scene's own detail (the optics pass little finer than a few
  pixels: smooth clouds, a hazy horizon) the frames hold only temporal noise and the sensor's fixed pattern, which
  votes for no motion. So the shift is also taken from ``IDFT(U_prev conj(U_cur) G)``, ``G`` a Gaussian low-pass
  ``exp(-f^2 / (2 lowpass^2))`` (``f`` in cycles per pixel of the small frame) that makes the peak a sampled Gaussian,
  located by the 3-point Gaussian fit along each axis; where the low band reads a shift of 0.3 px or more and the
  full band at most half of it (a fixed pattern votes for no motion), differing by more than ``agree`` (0.15 px),
  the low-passed one is taken (:attr:`lowpassed`). A static or textured scene keeps the
  full-band estimate (precise to a few hundredths of a pixel on a static camera); a pan over smooth clouds with
  fixed-pattern noise, which the full band reads as about 0, gets the low-passed one
  (``tests/test_thermal_formations.py``);
- a shift above 0.25 px is refined once on the previous frame re-aligned by it, where the residual is small.

Targets cannot drag the estimate. A formation of bright drones over clear sky is, to a plain phase correlation, the
only structure in the frame, and its velocity would be taken for the camera's: the registered background would then
follow the drones and mute them. So before the DFT every warm blob is replaced by its surroundings
(:func:`mask_targets`, on by default, ``mask_targets=True``): the white top-hat of the small frame (an opening with a
``target_side`` px kernel), its pixels above ``target_sigma`` local robust sigmas, grown by ``target_grow`` px (video
codecs move the noise of a target's macroblocks with it), take the opened frame plus the local median top-hat. What
is left to correlate is the background: sky gradient, clouds, horizon, ground texture, sensor fixed pattern. The
frame mean is removed before the window, so the window's own edge does not pull the estimate towards 0.

An estimate is not trusted, and the motion is 0 with :attr:`reliable` False, where the background has nothing to
correlate or the scene changed: its ``response`` (the correlation mass in the 5x5 neighbourhood of the peak, 1 for a
perfect match) is below ``min_response``, its ``significance`` (the peak over the correlation surface's standard
deviation; about 4-5 for two frames of independent noise, up to ``sqrt(H * W)`` for a perfect match) is below
``min_significance``, or it is larger than ``max_shift``. A formation over featureless sky with a static camera
therefore gives 0, not the formation's velocity.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .normalize import block_levels

__all__ = ("PhaseCorrelationMotion", "mask_targets", "packed_lowpass", "translate", "unit_spectrum")

AUTO_SIDE = 256  # automatic downscale: the short side of the frame the correlation runs on stays at least this
# the low-passed estimate replaces the full-band one when it is at least LOW_MIN px, the full-band one at most half
# of it, and they differ by more than AGREE px (a static camera's low band wanders by a few tenths of a pixel)
AGREE = 0.15
LOW_MIN = 0.3


class PhaseCorrelationMotion:
    """``motion(frame) -> (dx, dy)``: the shift (px) that maps the previous frame onto this one (0 on the first)."""

    def __init__(self, downscale: int = 0, min_response: float = 0.05, max_shift: float = 40.0,
                 taper: float = 0.1, mask_targets: bool = True, min_significance: float = 8.0, target_side: int = 48,
                 target_sigma: float = 4.0, target_grow: int = 16, lowpass: float = 0.07) -> None:
        if downscale < 0:
            raise ValueError(f"downscale must be >= 1, or 0 for automatic, got {downscale}")
        if not 0 < taper <= 0.5:
            raise ValueError(f"taper must be in (0, 0.5], got {taper}")
        if not 0 < lowpass <= 1:
            raise ValueError(f"lowpass must be in (0, 1] cycles per pixel, got {lowpass}")
        if target_side < 3 or target_sigma <= 0 or target_grow < 0 or min_significance < 0:
            raise ValueError(f"need target_side >= 3, target_sigma > 0, target_grow >= 0 and min_significance >= 0; "
                             f"got {target_side}, {target_sigma}, {target_grow}, {min_significance}")
        self.downscale, self.min_response, self.max_shift, self.taper = downscale, min_response, max_shift, taper
        self.mask_targets, self.min_significance, self.lowpass = mask_targets, min_significance, lowpass
        self.agree = AGREE
        self.lowpassed = False  # whether the last estimate is the low-passed one
        self._weight: np.ndarray | None = None  # G in the packed layout of the small frame's spectrum
        self.target_side, self.target_sigma, self.target_grow = target_side, target_sigma, target_grow
        self._prev: tuple[np.ndarray, np.ndarray] | None = None  # the previous (small) frame and its unit spectrum
        self._window: np.ndarray | None = None
        self.reliable = True
        self.response = 1.0
        self.significance = math.inf
        self.masked = 0.0  # the fraction of the last frame taken for targets and left out

    def reset(self) -> None:
        """Forget the previous frame."""
        self._prev = None

    def __call__(self, gray: np.ndarray) -> tuple[float, float]:
        """Shift of the (H, W) float32 frame against the previous one, in full-resolution pixels."""
        d = self.downscale or max(1, min(gray.shape) // AUTO_SIDE)
        small = gray if d == 1 else cv2.resize(gray, (gray.shape[1] // d, gray.shape[0] // d),
                                               interpolation=cv2.INTER_AREA)
        if self._window is None or self._window.shape != small.shape:
            self._window = np.outer(_tukey(small.shape[0], self.taper), _tukey(small.shape[1], self.taper))
            self._window = self._window.astype(np.float32)
            self._weight = packed_lowpass(*small.shape, self.lowpass)
        if self.mask_targets:
            side = max(3, round(self.target_side / d) | 1)
            small, self.masked = mask_targets(small, side, self.target_sigma, math.ceil(self.target_grow / d))
        else:
            small, self.masked = small.copy() if small is gray else small, 0.0
        small -= np.float32(cv2.mean(small)[0])  # (a copy: the caller's frame is left as it was)
        spectrum = unit_spectrum(small * self._window)
        prev, self._prev = self._prev, (small, spectrum)
        if prev is None or prev[0].shape != small.shape:
            self.reliable, self.response, self.significance = True, 1.0, math.inf
            return 0.0, 0.0
        (dx, dy), self.response, self.significance = _correlation_peak(prev[1], spectrum, None, True)
        (wx, wy), w_response, w_significance = _correlation_peak(prev[1], spectrum, self._weight, True)
        # the low band reads a shift, the full band under half of it: the sensor's fixed pattern held the full band
        full, low = max(abs(dx), abs(dy)) * d, max(abs(wx), abs(wy)) * d
        self.lowpassed = low >= LOW_MIN and full <= low / 2 and max(abs(wx - dx), abs(wy - dy)) * d > self.agree
        if self.lowpassed:
            (dx, dy), self.response, self.significance = (wx, wy), w_response, w_significance
        if max(abs(dx), abs(dy)) > 0.25:
            aligned = unit_spectrum(translate(prev[0], dx, dy) * self._window)
            (rx, ry), _ = _correlation_peak(aligned, spectrum, self._weight if self.lowpassed else None)
            dx, dy = dx + rx, dy + ry
        dx, dy = dx * d, dy * d
        self.reliable = (self.response >= self.min_response and self.significance >= self.min_significance
                         and max(abs(dx), abs(dy)) <= self.max_shift)
        return (float(dx), float(dy)) if self.reliable else (0.0, 0.0)


def mask_targets(small: np.ndarray, side: int, sigmas: float, grow: int, tile: int = 32) -> tuple[np.ndarray, float]:
    """``small`` with its warm blobs replaced by their surroundings, and the fraction of pixels replaced.

    The white top-hat ``T = small - open(small, side x side)``; pixels with ``T`` above its local median plus
    ``sigmas`` local sigmas (``1.4826 MAD + 1`` grey level per ``tile`` block and its neighbours, :func:`block_levels`:
    a blob stands out of flat sky, while textured ground, judged against its own texture, stays to be correlated),
    grown by ``grow`` px, take ``open(small)`` plus the local median of ``T``: the local background, with no structure
    of the blob left to correlate.
    """
    h, w = small.shape
    opened = cv2.morphologyEx(small, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_RECT, (side, side)))
    top = cv2.subtract(small, opened)
    med, sigma = (cv2.resize(m, (w, h), interpolation=cv2.INTER_NEAREST) for m in block_levels(top, tile, 1.0))
    hot = cv2.compare(top, cv2.scaleAdd(sigma, sigmas, med), cv2.CMP_GT)
    if grow:
        hot = cv2.dilate(hot, cv2.getStructuringElement(cv2.MORPH_RECT, (2 * grow + 1, 2 * grow + 1)))
    out = small.copy()
    cv2.add(opened, med, dst=out, mask=hot)
    return out, float(cv2.countNonZero(hot)) / hot.size


def unit_spectrum(image: np.ndarray) -> np.ndarray:
    """The real DFT of a (H, W) float32 image in OpenCV's packed (CCS) layout, every complex entry of unit modulus.

    In the packed layout the complex entries are (re, im) pairs along the rows, columns (1, 2), (3, 4), ...; column 0,
    and for an even width column W - 1, hold real DFT columns packed the same way down the rows, with real entries at
    row 0 and, for an even height, row H - 1. The modulus is formed per pair and written to both slots.
    """
    spec = cv2.dft(image, flags=cv2.DFT_REAL_OUTPUT)
    h, w = spec.shape
    sq = cv2.multiply(spec, spec)
    mod = np.empty_like(spec)
    end = w - 1 if w % 2 == 0 else w
    mod[:, 1:end:2] = mod[:, 2:end:2] = sq[:, 1:end:2] + sq[:, 2:end:2]
    rows = h - 1 if h % 2 == 0 else h
    for c in (0, w - 1) if w % 2 == 0 and w > 1 else (0,):
        mod[0, c] = sq[0, c]
        mod[1:rows:2, c] = mod[2:rows:2, c] = sq[1:rows:2, c] + sq[2:rows:2, c]
        if h % 2 == 0 and h > 1:
            mod[h - 1, c] = sq[h - 1, c]
    cv2.sqrt(mod, mod)
    np.maximum(mod, np.float32(1e-30), out=mod)
    return cv2.divide(spec, mod)


def packed_lowpass(h: int, w: int, f0: float) -> np.ndarray:
    """(h, w) float32 ``exp(-f^2 / (2 f0^2))`` per entry of the packed (CCS) real-DFT layout (:func:`unit_spectrum`).

    Both slots of a complex entry hold its frequency's weight, so multiplying a packed spectrum by it weights each
    frequency ``f = sqrt(fx^2 + fy^2)`` (cycles per pixel).
    """
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.arange(w // 2 + 1)[None, :] / w
    g = np.exp(-0.5 * (fx**2 + fy**2) / f0**2)  # (h, w // 2 + 1): the complex DFT's columns u = 0 .. w // 2
    out = np.empty((h, w), np.float32)
    end = w - 1 if w % 2 == 0 else w
    k = np.arange(1, (end + 1) // 2)
    out[:, 2 * k - 1] = out[:, 2 * k] = g[:, k]
    for c, u in [(0, 0)] + ([(w - 1, w // 2)] if w % 2 == 0 and w > 1 else []):
        col = g[:, u]  # this column's DFT, packed down the rows like the row DFTs along a row
        out[0, c] = col[0]
        j = np.arange(1, (h + 1) // 2)
        out[2 * j - 1, c] = out[2 * j, c] = col[j]
        if h % 2 == 0 and h > 1:
            out[h - 1, c] = col[h // 2]
    return out


def _correlation_peak(prev: np.ndarray, cur: np.ndarray, weight: np.ndarray | None = None,
                      significance: bool = False):
    """``((dx, dy), response)`` of the current frame against the previous one from their unit spectra.

    ``weight``: the packed low-pass :func:`packed_lowpass` (None: unweighted). With ``significance``, ``((dx, dy),
    response, significance)``: also the peak's height above the surface's mean in units of its standard deviation
    (0 for a flat surface).
    """
    product = cv2.mulSpectrums(prev, cur, 0, conjB=True)
    if weight is not None:
        product = cv2.multiply(product, weight)
    corr = cv2.idft(product, flags=cv2.DFT_REAL_OUTPUT)
    _, top, _, (px, py) = cv2.minMaxLoc(corr)
    shift, response = _correlation_peak_at(corr, px, py, gaussian=weight is not None)
    if not significance:
        return shift, response
    mean, std = (float(v[0][0]) for v in cv2.meanStdDev(corr))
    return shift, response, (top - mean) / std if std > 0 else 0.0


def _correlation_peak_at(corr: np.ndarray, px: int, py: int, gaussian: bool = False) -> tuple[tuple[float, float],
                                                                                              float]:
    """The sub-pixel shift and the response of the correlation surface ``corr`` around its peak ``(px, py)``.

    The 3x3 centroid of the positive part, or with ``gaussian`` (a low-passed surface, whose peak is a sampled
    Gaussian) the 3-point Gaussian fit along each axis where the three values are positive.
    """
    h, w = corr.shape
    ys, xs = np.arange(py - 2, py + 3), np.arange(px - 2, px + 3)
    around = corr[np.ix_(ys % h, xs % w)].astype(np.float64)  # 5x5, wrapping around the edges like the DFT
    core = np.maximum(around[1:4, 1:4], 0.0)
    mass = core.sum()
    if not mass > 0:  # a flat frame: no peak
        return (0.0, 0.0), 0.0
    cx, cy = (core.sum(0) @ xs[1:4]) / mass, (core.sum(1) @ ys[1:4]) / mass
    if gaussian:
        fx, fy = _gaussian_offset(around[2, 1:4]), _gaussian_offset(around[1:4, 2])
        cx, cy = px + fx if fx is not None else cx, py + fy if fy is not None else cy
    shift = ((-cx + w / 2) % w - w / 2, (-cy + h / 2) % h - h / 2)  # the peak sits at minus the shift (mod size)
    return shift, float(around.sum()) / (h * w)


def _gaussian_offset(v: np.ndarray) -> float | None:
    """Sub-pixel offset of the peak of a sampled Gaussian through ``v = (left, peak, right)``; None unless all > 0."""
    if not (v > 0).all():
        return None
    a, b, c = np.log(v)
    den = a - 2 * b + c
    return float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) if den < 0 else None


def translate(image: np.ndarray, dx: float, dy: float, out: np.ndarray | None = None) -> np.ndarray:
    """(H, W) float32 ``image`` moved by (dx, dy) px: ``out(x, y) = image(x - dx, y - dy)``, bilinear, edges replicated.

    The same result as ``cv2.warpAffine`` with a translation, ``INTER_LINEAR`` and ``BORDER_REPLICATE``, but with
    exact weights (``warpAffine`` rounds them to 1/32 px) and about 6x faster: one 2x2 ``filter2D`` with the four
    bilinear weights, on a whole-pixel crop of the edge-padded image when the shift reaches a pixel or more.
    ``out``: an array like ``image`` (not ``image`` itself) to write the result into under a pixel each way; else,
    and for larger shifts, the result is a new array.
    """
    h, w = image.shape
    ix, iy = math.floor(-dx), math.floor(-dy)
    fx, fy = -dx - ix, -dy - iy
    weights = np.float32([[(1 - fx) * (1 - fy), fx * (1 - fy)], [(1 - fx) * fy, fx * fy]])
    if ix in (-1, 0) and iy in (-1, 0):  # under a pixel each way: one filter2D, its replicated border is the edge's
        return cv2.filter2D(image, -1, weights, dst=out, anchor=(-ix, -iy), borderType=cv2.BORDER_REPLICATE)
    px, py = abs(ix) + 1, abs(iy) + 1
    padded = cv2.copyMakeBorder(image, py, py, px, px, cv2.BORDER_REPLICATE)
    window = padded[py + iy: py + iy + h + 1, px + ix: px + ix + w + 1]
    out = cv2.filter2D(window, -1, weights, anchor=(0, 0), borderType=cv2.BORDER_REPLICATE)
    return np.ascontiguousarray(out[:h, :w])


def _tukey(n: int, taper: float) -> np.ndarray:
    """(n,) Tukey window: 1 in the middle, a half-cosine rise over ``taper * n`` samples at each end."""
    m = max(int(taper * n), 1)
    w = np.ones(n)
    ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(m) + 0.5) / m)
    w[:m], w[n - m:] = ramp, ramp[::-1]
    return w
