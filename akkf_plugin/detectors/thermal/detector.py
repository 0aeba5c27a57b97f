"""The thermal drone detector: spatial contrast, motion against a registered background, calibrated boxes.

Per frame (OpenCV and NumPy, no weights):

1. normalise the frame (uint8 or uint16, grey or BGR) with the stream's fixed affine map (:mod:`.normalize`);
2. estimate the camera shift against the previous frame (:mod:`.motion`: from the background, the warm blobs masked
   out, so a formation of drones cannot drag it; 0 where the background has no texture to correlate) and register the
   background to it; the motion z-score (:mod:`.background`) is near 0 on static clutter, whatever its temperature;
3. spatial contrast by a white top-hat ``S = I - open(I, K)`` whose opening runs on a 2x min-pooled frame, so the
   kernel spans targets up to about 60 px at the cost of a small one; with ``fine_kernel`` (off by default) also a
   full-resolution top-hat with that small square kernel, on which components may seed and grow as well and whose
   contrast counts when it is the larger: texture wider than the kernel (the structure of a cloud) drops out of it, so
   a small drone in front of a cloud keeps its contrast. On real footage it also raises compact ground clutter
   (docs/detectors.md), so it is a setting for swarms against the sky, not the default;
4. the local contrast ``snr = S / sigma_local``, ``sigma_local`` a robust (MAD) noise of ``S`` per 64 px block and
   its neighbours plus ``noise_floor`` (at least one input grey level's rounding noise, so the codec specks of a
   quantised sky are not drones), or the same per 16 px block where that is smaller: a blob over flat sky
   scores high, the same blob inside tree-line texture low, and a drone 20-30 px above a cloud bank is judged against
   the sky, while a 60 px target, which fills its 16 px blocks, still is against its 64 px surroundings;
   hysteresis components of ``snr`` (grow at ``k_grow``, a seed above ``k_seed``), with area and side limits;
5. per component its peak ``snr``, its peak motion z-score ``z`` and its ``dwell``, the frames its core pixels have
   been inside a detection core in a row, registered to the camera motion (:mod:`.background`), and a confidence
   ``conf = sigmoid(c0 + c_s * log(snr) + c_m * clip(z, -m_cap, m_cap) + c_d * max(0, log((1 + dwell) / (1 +
   dwell_hold))))``, a logistic regression fitted on the train videos (``benchmarks/fit_thermal_detector.py``):
   isolated warm blobs that move score high, static clutter low; a blob in place for longer than ``dwell_hold``
   frames loses confidence. The motion z-score is weak on real footage, where far drones move under 1 px a
   frame and the background takes them in; the dwell is not: a drone moving even 0.2 px a frame relative to the scene
   leaves its core pixels within a few tens of frames, while a compact warm cloud stays for the whole video. A drone
   that hovers therefore fades too, after the hold time in ``docs/detectors.md``. The blobs of a stream's first frame
   start with ``dwell_start`` frames of dwell: static clutter in view from the start (a tree top, a roof) fades that
   much sooner, a drone moving in the first frames loses the credit within a few frames, one hovering from the
   start fades sooner too;
6. the blob box, from the component's core, its pixels above ``box_level`` of its peak contrast ``S`` (the
   hysteresis component over clean sky also takes in the faint halo around a drone, which labels leave out; ``S``
   rather than ``snr``, whose noise differs between the blocks a wide target covers). By default (``box_moments``)
   the box is the extent a Gaussian blob of the core's weighted moments has above ``box_level`` of its peak: the
   centre and side to a fraction of a pixel, with the detector's own pre-smoothing (``blur``) taken out of the side
   (:func:`moment_boxes`). A 5 px drone's box is then no longer a whole number of pixels that the noise at its edge
   pixels moves by one; with ``box_moments`` off it is the pixel extent of the core, as before. With ``split``
   (off by default) a component holding several peaks, each more prominent than ``split`` sigmas against the
   saddle towards a higher one, is split between them, each pixel to its nearest peak (:func:`split_components`):
   drones of a dense swarm whose halos touch become one detection each instead of one merged blob. The box is then
   calibrated to the labelled extent (:mod:`.calibration`): by default the box as it is (tight labels), or the
   calibration ``akkf calibrate`` fitted to a dataset's labels (preset ``svanstrom_ir`` for that dataset's loose
   labels, on the pixel extent it was fitted on; preset ``swarm_sky`` for dense swarms against the sky, no ground
   in view, docs/detectors.md).

Frames in: (H, W, 3) BGR or (H, W) grey, uint8 or uint16. Out: (N, 6) float32 ``x1, y1, x2, y2, conf, cls``, class
0 (``"drone"``), pixel-edge boxes. The detector has state (background, motion): one instance per stream; call
:meth:`ThermalDetector.reset` between unrelated sequences (``TrackedDetector`` does at each new video).
"""

from __future__ import annotations

import math
import os
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..base import empty_detections, params_from_kwargs
from .background import DwellMap, RegisteredBackground
from .calibration import BoxCalibration
from .motion import PhaseCorrelationMotion
from .normalize import FrameNormalizer, block_levels
from .scratch import FrameScratch

__all__ = ("ThermalDetector", "ThermalParams")


@dataclass(frozen=True)
class ThermalParams:
    """Parameters of :class:`ThermalDetector` (pixels; contrasts in robust sigmas)."""

    blur: float = 0.8  # Gaussian pre-smoothing sigma (0: none)
    kernel: int = 31  # top-hat kernel side on the 2x min-pooled frame (covers ~2*kernel px at full resolution)
    fine_kernel: int = 0  # also a full-resolution top-hat with this square kernel (odd px; 0: off), see candidates()
    k_seed: float = 6.0  # a component needs a pixel of local spatial contrast above k_seed sigmas
    k_grow: float = 3.0  # component pixels: local spatial contrast above k_grow sigmas
    min_area: int = 4  # smallest component (px)
    box_level: float = 0.4  # blob box: the component's pixels above this fraction of its peak contrast (0: all)
    box_moments: bool = True  # the box of the core's Gaussian moments (sub-pixel, blur taken out; box_level > 0)
    split: float = 0.0  # split components between peaks this prominent (sigmas of snr), pixel to nearest (0: off)
    max_side: int = 64  # largest box side (px) before calibration
    tile: int = 64  # block side (px, even) of the local noise estimate
    fine_tile: int = 16  # also at this block side (px, even), the smaller sigma kept (0: off)
    noise_floor: float = 1.5  # added to every local sigma (normalised grey levels, 255 = the stream's range)
    snr_centre: bool = True  # components grow and seed on (S - local median) / sigma, not S / sigma (a noisy sky)
    bg_rate: float = 0.02  # background learning rate a (background.py: how fast a hovering target's z fades)
    motion_downscale: int = 0  # phase correlation on a frame this many times smaller (0: automatic, motion.py)
    motion_mask: bool = True  # camera motion from the background only, warm blobs masked out (motion.py)
    motion_significance: float = 8.0  # camera motion taken as 0 where its correlation peak is weaker (sigmas)
    c0: float = -11.7591  # confidence logistic (fitted on train, benchmarks/fit_thermal_detector.py): intercept
    c_s: float = 5.1243  # ... weight of log(snr)
    c_m: float = 0.0368  # ... weight of clip(z, -m_cap, m_cap)
    m_cap: float = 12.0  # motion z-scores beyond this add no confidence
    c_d: float = -4.0  # ... weight of max(0, log((1 + dwell) / (1 + dwell_hold))), dwell: frames the core stayed
    #                    in place (chosen by tracking on train; the frame-level fit gives -2.36, docs/detectors.md)
    dwell_hold: float = 30.0  # frames a blob may stay in place before its dwell lowers its confidence
    dwell_start: float = 60.0  # frames of dwell credited to the blobs of a stream's first frame (0: off)
    # box calibration w' = a_w * w + b_w, h' = a_h * h + b_h, centre moved by (d_x, d_y) px (calibration.py): by
    # default none, the box is the blob's core, as tight labels of tiny drones draw it; a dataset's own labelling is
    # fitted by `akkf calibrate` (the loose svanstrom_ir labels: preset "svanstrom_ir", presets.py)
    a_w: float = 1.0
    b_w: float = 0.0
    a_h: float = 1.0
    b_h: float = 0.0
    d_x: float = 0.0
    d_y: float = 0.0
    max_detections: int = 300  # keep at most this many, highest confidence first
    overlap: bool = True  # camera motion + background on a second thread beside the spatial contrast (same output)

    def __post_init__(self) -> None:
        if self.kernel < 3 or self.kernel % 2 == 0:
            raise ValueError(f"kernel must be an odd integer >= 3, got {self.kernel}")
        if self.fine_kernel and (self.fine_kernel < 3 or self.fine_kernel % 2 == 0):
            raise ValueError(f"fine_kernel must be 0 (off) or an odd integer >= 3, got {self.fine_kernel}")
        if not 0 < self.k_grow <= self.k_seed:
            raise ValueError(f"need 0 < k_grow <= k_seed, got k_grow={self.k_grow}, k_seed={self.k_seed}")
        if self.min_area < 1 or self.max_side < 1:
            raise ValueError(f"need min_area >= 1 and max_side >= 1, got {self.min_area}, {self.max_side}")
        if not 0 < self.bg_rate < 1:
            raise ValueError(f"bg_rate must be in (0, 1), got {self.bg_rate}")
        if self.tile < 2 or self.tile % 2 or self.fine_tile < 0 or self.fine_tile % 2:
            raise ValueError(f"tile and fine_tile must be even (fine_tile 0: off), got {self.tile}, {self.fine_tile}")
        if not 0 <= self.box_level < 1:
            raise ValueError(f"box_level must be in [0, 1), got {self.box_level}")
        if not self.split >= 0:
            raise ValueError(f"split must be >= 0 (0: off), got {self.split}")
        if self.motion_significance < 0:
            raise ValueError(f"motion_significance must be >= 0, got {self.motion_significance}")
        if self.blur < 0 or self.motion_downscale < 0 or self.m_cap <= 0 or self.dwell_hold < 0 or self.dwell_start < 0:
            raise ValueError("need blur >= 0, motion_downscale >= 0 (0: automatic), m_cap > 0, dwell_hold >= 0 and "
                             "dwell_start >= 0")
        BoxCalibration(self.a_w, self.b_w, self.a_h, self.b_h, self.d_x, self.d_y)  # validates the calibration


@dataclass
class ThermalDetector:
    """Weight-free thermal drone detector with a motion-registered background; ``detector(frame) -> (N, 6)``.

    Example:
        >>> import numpy as np
        >>> rng = np.random.default_rng(0)
        >>> det = ThermalDetector()
        >>> for t in range(12):  # a warm 8x6 blob moving right over noise
        ...     f = rng.normal(60, 2, (96, 128)).astype(np.float32)
        ...     f[40:46, 20 + 3 * t:28 + 3 * t] += 40
        ...     out = det(f.clip(0, 255).astype(np.uint8))
        >>> len(out), bool(out[0, 4] > 0.5)
        (1, True)
    """

    params: ThermalParams = field(default_factory=ThermalParams)
    names: dict[int, str] = field(default_factory=lambda: {0: "drone"})

    def __post_init__(self) -> None:
        p = self.params
        self.normalizer = FrameNormalizer()
        self.motion = PhaseCorrelationMotion(downscale=p.motion_downscale, mask_targets=p.motion_mask,
                                             min_significance=p.motion_significance)
        self.background = RegisteredBackground(rate=p.bg_rate)
        self.dwell = DwellMap(start=p.dwell_start)
        self.calibration = BoxCalibration(p.a_w, p.b_w, p.a_h, p.b_h, p.d_x, p.d_y)
        self._kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (p.kernel, p.kernel))
        self._fine_kernel = np.ones((p.fine_kernel, p.fine_kernel), np.uint8) if p.fine_kernel else None
        self.last_shift = (0.0, 0.0)
        self._pool: ThreadPoolExecutor | None = None
        self._pool_pid = 0
        self._scratch = FrameScratch()  # the frame-size arrays of candidates(), kept for the next frame

    @classmethod
    def from_kwargs(cls, **kwargs) -> ThermalDetector:
        """Build with :class:`ThermalParams` fields as keyword arguments (unknown keys are an error)."""
        return cls(params_from_kwargs(ThermalParams, "thermal detector", kwargs))

    @classmethod
    def from_config(cls, config, **overrides) -> ThermalDetector:
        """Build from a detector config (a preset name, a ``.json`` path or a dict, :mod:`.presets`) and overrides."""
        from .presets import detector_config

        return cls.from_kwargs(**{**detector_config(config), **overrides})

    def reset(self) -> None:
        """Start a new stream: forget the background, the previous frame and the intensity map."""
        self.normalizer.reset()
        self.motion.reset()
        self.background.reset()
        self.dwell.reset()

    def spatial_contrast(self, gray: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """White top-hat ``S = I - open(I)``, the opening on a 2x min-pooled frame upsampled back.

        ``out``: a (H, W) float32 array to write ``S`` into (and to use on the way), else a new one.
        """
        h, w = gray.shape
        out = np.empty_like(gray) if out is None else out
        small = cv2.erode(gray, np.ones((2, 2), np.uint8), dst=out)[::2, ::2]
        opened = cv2.morphologyEx(small, cv2.MORPH_OPEN, self._kernel)
        out = cv2.resize(opened, (w, h), dst=out, interpolation=cv2.INTER_LINEAR)
        return np.subtract(gray, np.minimum(out, gray, out=out), out=out)

    def fine_contrast(self, gray: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """White top-hat at full resolution with the ``fine_kernel`` square: only structures narrower than it stay.

        ``out``: a (H, W) float32 array to write it into, else a new one.
        """
        opened = cv2.morphologyEx(gray, cv2.MORPH_OPEN, self._fine_kernel, dst=out)
        return np.subtract(gray, np.minimum(opened, gray, out=opened), out=opened)

    def local_noise(self, spatial: np.ndarray, tile: int | None = None, floor: float | None = None) -> np.ndarray:
        """Robust noise sigma of ``S`` per ``tile`` x ``tile`` block, (ceil(H / tile), ceil(W / tile)).

        Per block (every 2nd pixel) ``1.4826 * MAD + noise_floor``, the largest over the 3x3 neighbouring blocks, so a
        blob inside texture (tree lines, roofs) is judged against that texture and one over sky against the sky; MAD
        ignores up to half a block of target.
        """
        return self._block_levels(spatial, tile, floor)[1]

    def _block_levels(self, spatial: np.ndarray, tile: int | None = None,
                      floor: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Per ``tile`` block, the median of ``S`` and its sigma (:meth:`local_noise`), each the 3x3 blocks' largest."""
        return block_levels(spatial, tile or self.params.tile, self.params.noise_floor if floor is None else floor)

    def noise_sigma(self, spatial: np.ndarray, tile_sigma: np.ndarray | None = None,
                    floor: float | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """Per pixel, the smaller of the ``tile`` and ``fine_tile`` block sigmas (:meth:`local_noise`), (H, W).

        Each block sigma covers its block's pixels as ``cv2.resize`` with ``INTER_NEAREST`` maps them. Where both
        tiles are powers of two that divide the frame, that mapping is exactly tile membership, so the minimum is
        taken on the fine block grid and resized once. ``tile_sigma``: the ``tile`` block sigmas of ``spatial``
        when the caller has them already (:meth:`noise_levels`), so they are not computed again. ``out``: a (H, W)
        float32 array to write the sigmas into, else a new one.
        """
        p = self.params
        h, w = spatial.shape
        side = self._grid_side(spatial.shape)
        if side:
            grid = self._sigma_grid(spatial, tile_sigma, floor, side)
            return cv2.resize(grid, (w, h), dst=out, interpolation=cv2.INTER_NEAREST)
        tiles = [t for t in (p.tile, p.fine_tile) if t]
        maps = [tile_sigma if t == p.tile and tile_sigma is not None else self.local_noise(spatial, t, floor)
                for t in tiles]
        return np.minimum.reduce([cv2.resize(m, (w, h), interpolation=cv2.INTER_NEAREST) for m in maps], out=out)

    def _grid_side(self, shape: tuple[int, int]) -> int:
        """The smaller tile where both tiles are powers of two that divide a frame of ``shape``, else 0.

        There ``cv2.resize`` with ``INTER_NEAREST`` maps each block value to exactly its block's pixels, so every
        block of the smaller tile has one level and one sigma (:meth:`noise_levels`).
        """
        p, (h, w) = self.params, shape
        tiles = (p.tile, p.fine_tile)
        ok = p.fine_tile and all(t & (t - 1) == 0 and h % t == 0 and w % t == 0 for t in tiles)
        return min(tiles) if ok else 0

    def _sigma_grid(self, spatial: np.ndarray, tile_sigma: np.ndarray | None, floor: float | None,
                    side: int) -> np.ndarray:
        """:meth:`noise_sigma` on the block grid of the smaller tile ``side`` (:meth:`_grid_side`)."""
        p = self.params
        tile_sigma = self.local_noise(spatial, p.tile, floor) if tile_sigma is None else tile_sigma
        return np.minimum(_repeat_blocks(tile_sigma, p.tile // side),
                          _repeat_blocks(self.local_noise(spatial, p.fine_tile, floor), p.fine_tile // side))

    def noise_levels(self, spatial: np.ndarray, floor: float | None = None,
                     out: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Per pixel ``(level, sigma)``, (H, W) each: the local median of ``S`` and its noise (:meth:`noise_sigma`).

        Components grow and seed on ``(S - level) / sigma`` (``snr_centre``): the top-hat of pure noise is positive,
        its median about as large as its spread, so on ``S / sigma`` a noisy sky scores near ``k_grow`` everywhere and
        its components merge into one frame-wide component with the drones in it.
        The level is the smallest median of ``S`` over the ``tile`` block and its 8 neighbours: a large target that
        fills a block does not lift the level it is measured from. ``out``: two (H, W) float32 arrays to write the
        level and the sigma into, else new ones.
        """
        h, w = spatial.shape
        level_out, sigma_out = out or (None, None)
        median, tile_sigma = self._block_levels(spatial, self.params.tile, floor)  # one pass over the blocks for both
        level = cv2.resize(median, (w, h), dst=level_out, interpolation=cv2.INTER_NEAREST)
        return level, self.noise_sigma(spatial, tile_sigma, floor, sigma_out)

    def _snr_maps(self, image: np.ndarray, floor: float, key: str,
                  out: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """``(snr, grow)``, (H, W) each, written into ``out``: ``image / sigma`` and ``snr - level / sigma``.

        ``level`` and ``sigma`` as :meth:`noise_levels` gives them. Where both are constant over each block of the
        smaller tile (:meth:`_grid_side`), they stay on that block grid: ``level / sigma`` is taken per block and the
        image divided and shifted block by block, the same float32 values without two per-pixel maps. ``out[0]`` may
        be ``image`` (divided in place); ``key`` names the per-pixel maps kept for other frame sizes
        (:class:`FrameScratch`).
        """
        p, ws = self.params, self._scratch
        (h, w), (snr, grow) = image.shape, out
        side = self._grid_side(image.shape)
        if side:
            median, tile_sigma = self._block_levels(image, p.tile, floor)
            sigma = self._sigma_grid(image, tile_sigma, floor, side)
            shift = (_repeat_blocks(median, p.tile // side) / sigma)[:, None, :, None]
            blocks = (h // side, side, w // side, side)
            np.divide(image.reshape(blocks), sigma[:, None, :, None], out=snr.reshape(blocks))
            np.subtract(snr.reshape(blocks), shift, out=grow.reshape(blocks))
            return snr, grow
        level, sigma = self.noise_levels(image, floor, (ws.get(f"{key}_level", image.shape),
                                                        ws.get(f"{key}_sigma", image.shape)))
        snr = cv2.divide(image, sigma, dst=snr)
        return snr, cv2.subtract(snr, cv2.divide(level, sigma, dst=level), dst=grow)

    def _register(self, gray: np.ndarray, smooth: np.ndarray) -> np.ndarray:
        """Camera shift of ``gray`` against the previous frame, then the background's motion z-score of ``smooth``."""
        self.last_shift = self.motion(gray)
        return self.background.update(smooth, self.last_shift)

    def _worker(self) -> ThreadPoolExecutor:
        """This detector's one worker thread (started on first use; it ends when the detector is collected).

        A process forked after the thread started has none (threads do not survive a fork): it starts its own.
        """
        if self._pool is None or self._pool_pid != os.getpid():
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="akkf-thermal")
            self._pool_pid = os.getpid()
        return self._pool

    def __getstate__(self) -> dict:
        """Pickle without the worker thread (a copy starts its own)."""
        state = self.__dict__.copy()
        state["_pool"] = None
        state["_scratch"] = FrameScratch()
        return state

    def candidates(self, frame: np.ndarray) -> dict[str, np.ndarray]:
        """Components of one frame: blob boxes ``xyxy`` (N, 4) and their features.

        ``snr`` (local spatial contrast), ``z`` (motion), ``area``, ``dwell`` (frames in place, the mean over the
        blob's core; :class:`DwellMap`).
        """
        p = self.params
        gray = self.normalizer(frame)
        if self.normalizer.size_changed:
            self.motion.reset()
            self.background.reset()
            self.dwell.reset()
        smooth = cv2.GaussianBlur(gray, (0, 0), p.blur) if p.blur > 0 else gray
        # every channel's sigma is at least the rounding noise of the input's grey levels (a level / sqrt 12): on a
        # flat, quantised (8-bit, compressed) sky the contrast is mostly exactly 0, its MAD 0, and every one-level
        # speck of codec ringing would score as a drone (16-bit frames: far below noise_floor)
        floor = max(p.noise_floor, self.normalizer.quantum / math.sqrt(12.0))
        ws, shape = self._scratch, gray.shape
        pool = self._worker() if p.overlap else None
        # on the second thread, beside the spatial contrast: the full-resolution top-hat, then the camera motion and
        # the background (one chain); both read the frames only
        fine_job = (pool.submit(self.fine_contrast, smooth, ws.get("fine", shape))
                    if pool is not None and self._fine_kernel is not None else None)
        pending = pool.submit(self._register, gray, smooth) if pool is not None else None
        try:
            z = self._register(gray, smooth) if pending is None else None
            spatial, snr_map, grow_map = self._contrast_maps(smooth, floor, fine_job)
            grown = np.greater(grow_map, p.k_grow, out=ws.get("grown", shape, bool))
            # Grana's block-based labelling (BBDT): the same labels and stats as OpenCV's default (Spaghetti) one, in
            # about half its time on one thread (the default's own stats pass is slower)
            n, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
                grown.view(np.uint8), 8, cv2.CV_32S, cv2.CCL_BBDT, labels=ws.get("labels", shape, np.int32))
        finally:  # the models and the arrays are never left mid-update, also when this thread raised
            if pending is not None:
                wait([job for job in (fine_job, pending) if job is not None])
        if pending is not None:
            z = pending.result()
        # every component's pixels in raster order (flat, of a bool mask: a 2-D np.nonzero, or one of uint8, is 5-15x
        # as slow), and the seed pixels among them (k_seed >= k_grow)
        pix = np.flatnonzero(grown)
        seed = pix[grow_map.take(pix) > p.k_seed]
        if p.split > 0 and n > 1:
            n, labels, stats = split_components(labels, stats, snr_map, seed, p.split, out=ws.get("peaks", shape))
        empty = {"xyxy": np.zeros((0, 4), np.float32), "snr": np.zeros(0), "z": np.zeros(0), "area": np.zeros(0),
                 "dwell": np.zeros(0)}
        if n <= 1:
            self.dwell.update(np.zeros(labels.shape, bool), self.last_shift)
            return empty
        # peak snr over the seed pixels only: a component without one is dropped whatever its peak below k_seed
        peak = np.zeros(n)
        np.maximum.at(peak, labels.take(seed), snr_map.take(seed).astype(peak.dtype))
        x, y, w, h, area = (stats[:, i] for i in range(5))
        ok = (area >= p.min_area) & (w <= p.max_side) & (h <= p.max_side) & (peak > p.k_seed)
        ok[0] = False
        idx = np.flatnonzero(ok)
        if not len(idx):
            self.dwell.update(np.zeros(labels.shape, bool), self.last_shift)
            return empty
        # each kept component's core (its pixels above box_level of its peak) counts towards its dwell
        if p.box_level > 0 or len(idx) <= 32:  # over the kept components' own pixels (cheaper than the label image)
            xyxy, peak_z, dwell = self._cores(labels, stats, ok, idx, pix, spatial, z)
        else:  # many components, whole blobs: over the label image
            xyxy = np.column_stack([x[idx], y[idx], x[idx] + w[idx], y[idx] + h[idx]]).astype(np.float32)
            kept = ok[labels]
            peak_z = np.full(n, -np.inf)
            np.maximum.at(peak_z, labels[kept], z[kept].astype(peak_z.dtype))
            dwell_map = self.dwell.update(kept, self.last_shift)
            dwell = np.bincount(labels[kept], dwell_map[kept], n)[idx] / area[idx]
        return {"xyxy": xyxy, "snr": peak[idx], "z": peak_z[idx], "area": area[idx].astype(float), "dwell": dwell}

    def _contrast_maps(self, smooth: np.ndarray, floor: float,
                       fine_job: Future | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(S, snr, grow)`` of the smoothed frame: its spatial contrast, local ``snr`` and the map components grow on.

        Per pixel the smaller of the two scales' noise: texture counts only when it is within a fine block.
        Components grow and seed on the contrast above the local level (``snr_centre``); the confidence's feature is
        the peak of ``S / sigma``, as the logistic was fitted. With ``fine_kernel``, the larger of both channels'
        (``fine_job``: the second thread computing the full-resolution top-hat).
        """
        p, ws, shape = self.params, self._scratch, smooth.shape
        spatial = self.spatial_contrast(smooth, ws.get("spatial", shape))
        if p.snr_centre:
            snr_map, grow_map = self._snr_maps(spatial, floor, "coarse", (ws.get("snr", shape), ws.get("grow", shape)))
        else:
            sigma = self.noise_sigma(spatial, None, floor, ws.get("sigma", shape))
            snr_map = grow_map = np.divide(spatial, sigma, out=ws.get("snr", shape))
        if self._fine_kernel is not None:  # a component may seed and grow on either scale's contrast
            if grow_map is snr_map:  # they part from here
                grow_map = ws.get("grow", shape)
                np.copyto(grow_map, snr_map)
            fine = fine_job.result() if fine_job is not None else self.fine_contrast(smooth, ws.get("fine", shape))
            fine_snr, fine_grow = self._snr_maps(fine, floor, "fine", (fine, ws.get("fine_grow", shape)))
            np.maximum(grow_map, fine_grow, out=grow_map)
            np.maximum(snr_map, fine_snr, out=snr_map)
        return spatial, snr_map, grow_map

    def _cores(self, labels: np.ndarray, stats: np.ndarray, ok: np.ndarray, idx: np.ndarray, pix: np.ndarray,
               spatial: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(xyxy, peak_z, dwell)`` of the kept components ``idx`` from their pixels (``pix``, flat, raster order).

        The box from each one's core, its pixels above ``box_level`` of its peak contrast ``S`` (with ``box_level``
        0, the whole component and its stats box); its peak motion z-score (per component, ``-inf`` for the others);
        its dwell, the mean of the registered dwell map over the core after this frame's cores counted.
        """
        p, n = self.params, len(stats)
        x, y, w, h = (stats[:, i] for i in range(4))
        lab = labels.take(pix)
        mine = ok[lab]
        pix, lab = pix[mine], lab[mine]
        peak_z = np.full(n, -np.inf)
        np.maximum.at(peak_z, lab, z.take(pix).astype(peak_z.dtype))  # (one dtype: 20x as fast)
        if p.box_level > 0:  # the box: from the core, on the contrast (the noise varies by block)
            contrast = spatial.take(pix)
            top = np.full(n, -np.inf, np.float32)
            np.maximum.at(top, lab, contrast)
            level = (p.box_level * top)[lab]
            core = contrast >= level
            pix, lab = pix[core], lab[core]
            rows, cols = np.divmod(pix, labels.shape[1])
            rank = np.zeros(n, np.intp)
            rank[idx] = np.arange(len(idx))
            blob, rows, cols = rank[lab], rows - y[lab], cols - x[lab]  # each one's place in idx, its own box
            if p.box_moments:
                local = moment_boxes(blob, rows, cols, contrast[core] - level[core], np.column_stack([w[idx], h[idx]]),
                                     p.box_level, p.blur)
            else:
                local = core_extents(blob, rows, cols, len(idx))
            xyxy = local + np.column_stack([x[idx], y[idx]] * 2).astype(np.float32)
        else:  # the whole component: its stats box
            xyxy = np.column_stack([x[idx], y[idx], x[idx] + w[idx], y[idx] + h[idx]]).astype(np.float32)
        core_mask = self._scratch.get("core", labels.shape, bool)
        core_mask.fill(False)
        core_mask.ravel()[pix] = True
        dwell_map = self.dwell.update(core_mask, self.last_shift)
        # per blob, np.mean over its core in raster order (one sum over all blobs would round differently)
        values = dwell_map.take(pix[np.argsort(lab, kind="stable")])
        ends = np.cumsum(np.bincount(lab, minlength=n)[idx]).tolist()
        dwell = np.array([values[a:b].mean() for a, b in zip([0, *ends[:-1]], ends, strict=True)])
        return xyxy, peak_z, dwell

    def confidence(self, snr: np.ndarray, z: np.ndarray, dwell: np.ndarray | float = 0.0) -> np.ndarray:
        """``sigmoid(c0 + c_s log(snr) + c_m clip(z, -m_cap, m_cap) + c_d dwell_excess(dwell))`` per candidate."""
        p = self.params
        logit = (p.c0 + p.c_s * np.log(np.maximum(snr, 1e-6)) + p.c_m * np.clip(z, -p.m_cap, p.m_cap)
                 + p.c_d * self.dwell_excess(dwell))
        return 1.0 / (1.0 + np.exp(-logit))

    def hold_frames(self, snr: float, conf: float, z: float = 0.0) -> float:
        """Frames in place after which a blob of local contrast ``snr`` and motion ``z`` scores below ``conf``.

        The dwell at which the confidence crosses ``conf``: 0 if it starts below, ``inf`` if the dwell never takes it
        there (``c_d >= 0``). A hovering drone over sky has ``z`` near 0 once the background has taken it in.
        """
        p = self.params
        margin = p.c0 + p.c_s * math.log(max(snr, 1e-6)) + p.c_m * float(np.clip(z, -p.m_cap, p.m_cap))
        margin -= math.log(conf / (1.0 - conf))
        if margin <= 0:
            return 0.0
        if p.c_d >= 0:
            return math.inf
        return (1.0 + p.dwell_hold) * math.exp(margin / -p.c_d) - 1.0

    def dwell_excess(self, dwell: np.ndarray | float) -> np.ndarray:
        """``max(0, log((1 + dwell) / (1 + dwell_hold)))``: 0 up to ``dwell_hold`` frames in place, then log-growing."""
        return np.maximum(np.log1p(np.maximum(dwell, 0.0)) - np.log1p(self.params.dwell_hold), 0.0)

    def __call__(self, frame: np.ndarray, conf: float | None = None) -> np.ndarray:
        """Detect in one frame -> (N, 6) float32 ``x1, y1, x2, y2, conf, cls``; ``conf``: drop lower scores."""
        c = self.candidates(frame)
        if not len(c["xyxy"]):
            return empty_detections()
        score = self.confidence(c["snr"], c["z"], c["dwell"])
        out = np.column_stack([self.calibration(c["xyxy"]), score, np.zeros(len(score))]).astype(np.float32)
        if conf is not None:
            out = out[out[:, 4] >= conf]
        if len(out) > self.params.max_detections:
            out = out[np.argsort(-out[:, 4], kind="stable")[: self.params.max_detections]]
        return out


def _repeat_blocks(blocks: np.ndarray, r: int) -> np.ndarray:
    """A block grid with each block repeated ``r`` x ``r`` times: the same values on a grid ``r`` times finer."""
    return np.repeat(np.repeat(blocks, r, axis=0), r, axis=1)


def core_extents(blob: np.ndarray, rows: np.ndarray, cols: np.ndarray, n: int) -> np.ndarray:
    """The pixel-edge boxes (n, 4) float32 ``x1, y1, x2, y2`` of ``n`` blobs' pixels ``(rows, cols)``, by ``blob``."""
    lo, hi = np.full((2, n), np.iinfo(np.intp).max), np.full((2, n), -1)
    for axis, v in enumerate((cols, rows)):
        np.minimum.at(lo[axis], blob, v)
        np.maximum.at(hi[axis], blob, v)
    return np.column_stack([lo[0], lo[1], hi[0] + 1, hi[1] + 1]).astype(np.float32)


def moment_variance(level: float) -> float:
    """``E[x^2] / sigma^2`` of a Gaussian blob weighted by its height above ``level`` of its peak (0 < level < 1).

    In 2-D, with ``R^2 = 2 ln(1 / level)`` the radius where the blob falls to ``level``, the weights ``(exp(-r^2 / 2)
    - level)+`` give ``(2 - (R^2 + 2) level - level R^4 / 4) / (2 (1 - level - level R^2 / 2))`` (0.281 at 0.4).
    """
    r2 = 2.0 * math.log(1.0 / level)
    return (2.0 - (r2 + 2.0) * level - level * r2 * r2 / 4.0) / (2.0 * (1.0 - level - level * r2 / 2.0))


def moment_boxes(blob: np.ndarray, rows: np.ndarray, cols: np.ndarray, weight: np.ndarray, sizes: np.ndarray,
                 box_level: float, blur: float) -> np.ndarray:
    """The boxes (n, 4) float32 ``x1, y1, x2, y2`` of ``n`` blobs' cores by their moments, each in its own box.

    Per core pixel: its blob ``blob`` (0 .. n - 1), its ``rows`` and ``cols`` within the blob's box and its
    ``weight``, the contrast above ``level`` (``box_level`` of the blob's peak); ``sizes`` (n, 2) the boxes' widths
    and heights. The weights' centroid is the box centre (pixel centres at ``i + 0.5``), their variance per axis that
    of a Gaussian blob (:func:`moment_variance`), less the pre-smoothing ``blur`` squared (a blob narrower than the
    blur keeps half its measured sigma), and the side the blob's extent above ``box_level`` of its peak, ``2 sqrt(2
    ln(1 / box_level)) sigma``: the extent a tight label of a Gaussian-looking drone has. A flat core (weights all 0)
    gets its pixel extent (:func:`core_extents`).

    The weights of a core are whole multiples of its level's float32 spacing, so their float64 sums per row and
    column, and the centroids, are exact in any order; the spread about the centroid is summed per blob.
    """
    n, side = len(sizes), int(sizes.max())
    weight = weight.astype(np.float64)
    wx = np.bincount(blob * side + cols, weight, n * side).reshape(n, side)  # per blob, its weight in each column
    wy = np.bincount(blob * side + rows, weight, n * side).reshape(n, side)  # ... and in each row
    total = np.bincount(blob, weight, n)
    flat = ~(total > 0)
    total[flat] = 1.0
    at = np.arange(side) + 0.5
    cx, cy = wx @ at / total, wy @ at / total
    var = np.array([(wx[i, :w] @ (at[:w] - cx[i]) ** 2, wy[i, :h] @ (at[:h] - cy[i]) ** 2)
                    for i, (w, h) in enumerate(sizes.tolist())]).reshape(n, 2)
    var = var / total[:, None] * (1.0 / moment_variance(box_level))
    half = math.sqrt(2.0 * math.log(1.0 / box_level)) * np.sqrt(np.maximum(var - blur * blur, var / 4.0))
    boxes = np.column_stack([cx - half[:, 0], cy - half[:, 1], cx + half[:, 0], cy + half[:, 1]]).astype(np.float32)
    if flat.any():
        boxes[flat] = core_extents(blob, rows, cols, n)[flat]
    return boxes


def split_components(labels: np.ndarray, stats: np.ndarray, snr_map: np.ndarray, seed: np.ndarray,
                     prominence: float, out: np.ndarray | None = None) -> tuple[int, np.ndarray, np.ndarray]:
    """Split the components that hold several prominent peaks between them; returns ``(n, labels, stats)``.

    A peak is a seed pixel (``seed``: the flat indices of the pixels above ``k_seed``, ascending) that is a 3x3
    maximum of ``snr_map``. Taken from the highest down, a peak is kept when, on the straight line to every higher
    kept peak of its component, ``snr_map`` dips more than ``prominence`` below it (two drones, not two noise maxima
    on one blob). A component with two or more kept peaks is cut between them, each pixel to its nearest kept peak:
    the highest keeps the component's label, the others get new ones. ``labels`` and ``stats`` are those of
    ``cv2.connectedComponentsWithStats``; ``labels`` is relabelled in place, and ``stats`` returned new when anything
    is split. ``out``: an array like ``snr_map`` to hold its 3x3 maxima on the way.
    """
    dilated = cv2.dilate(snr_map, np.ones((3, 3), np.uint8), dst=out)
    ys, xs = np.divmod(seed[snr_map.take(seed) >= dilated.take(seed)], snr_map.shape[1])
    comp = labels[ys, xs]
    n = len(stats)
    count = np.bincount(comp, minlength=n)
    several = np.flatnonzero(count[1:] >= 2) + 1
    if not len(several):
        return n, labels, stats
    order = np.argsort(comp, kind="stable")  # the peaks of each component together, in raster order
    ends = np.cumsum(count)
    extra = []
    for c in several.tolist():
        mine = order[ends[c] - count[c]: ends[c]]
        py, px = ys[mine], xs[mine]
        value = snr_map[py, px]
        rank = np.argsort(-value, kind="stable")
        kept = rank[:1].tolist()  # the highest peak is kept
        for i in rank[1:].tolist():  # all lines from peak i to the kept ones at once
            ly = np.rint(py[i] + _LINE[:, None] * (py[kept] - py[i])).astype(np.intp)
            lx = np.rint(px[i] + _LINE[:, None] * (px[kept] - px[i])).astype(np.intp)
            if (snr_map[ly, lx].min(0) < value[i] - prominence).all():
                kept.append(i)
        if len(kept) < 2:
            continue
        x, y, w, h = stats[c, :4]
        box = (slice(y, y + h), slice(x, x + w))
        rr, cc = np.nonzero(labels[box] == c)
        # each pixel to its nearest kept peak
        nearest = np.argmin((rr[:, None] + y - py[kept]) ** 2 + (cc[:, None] + x - px[kept]) ** 2, axis=1)
        sub = labels[box]
        for m in range(len(kept)):
            r, q = rr[nearest == m], cc[nearest == m]
            row = [x + q.min(), y + r.min(), q.max() - q.min() + 1, r.max() - r.min() + 1, len(r)]
            if m == 0:  # the highest peak keeps the component's label
                if not extra:
                    stats = stats.copy()
                stats[c] = row
            else:
                sub[r, q] = n + len(extra)
                extra.append(row)
    if extra:
        stats = np.vstack([stats, np.asarray(extra, stats.dtype)])
    return len(stats), labels, stats


_LINE = np.linspace(0.0, 1.0, 12)  # split_components: the points of the line between two peaks it looks at
