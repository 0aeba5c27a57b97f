"""The thermal detector on synthetic clips with known answers, and its parts (normalise, motion, calibration)."""

import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest

from akkf_plugin.detectors import ThermalDetector, load_detector, model_kind
from akkf_plugin.detectors.thermal import (
    BoxCalibration,
    DwellMap,
    FrameNormalizer,
    PhaseCorrelationMotion,
    RegisteredBackground,
    ThermalParams,
    fit_box_calibration,
)
from akkf_plugin.detectors.thermal.motion import translate

H, W = 256, 320


def scene(rng, pan=0.0, t=0):
    """A wide static world: sky gradient, a textured warm tree line (static clutter), noise; the view pans by ``pan``
    px per frame to the right (the world moves left in the image)."""
    world_w = W + 200
    y = np.arange(H)[:, None]
    world = np.broadcast_to(60 + 0.1 * y, (H, world_w)).astype(np.float32).copy()
    tex = cv2_blur(np.random.default_rng(7).normal(0, 60, (60, world_w)).astype(np.float32), 1.0)
    world[190:250] += 60 + tex  # tree line: warm, textured
    x0 = int(round(pan * t))
    view = world[:, x0:x0 + W] + rng.normal(0, 1.5, (H, W)).astype(np.float32)
    return view


def add_target(frame, cx, cy, w, h, heat=60.0):
    x1, y1 = int(cx - w / 2), int(cy - h / 2)
    frame[y1:y1 + h, x1:x1 + w] += heat
    return frame


def centres(det):
    return (det[:, :2] + det[:, 2:4]) / 2


def near(det, cx, cy, tol):
    return len(det) and np.min(np.hypot(*(centres(det) - [cx, cy]).T)) <= tol


def test_model_names():
    assert model_kind(None) == "hotspot" and model_kind("hotspot") == "hotspot" and model_kind("tophat") == "tophat"
    assert isinstance(load_detector("hotspot"), ThermalDetector)
    with pytest.raises(ValueError, match="unknown thermal detector parameter"):
        load_detector("hotspot", kernal=3)


def test_panning_clip_target_found_clutter_not():
    rng = np.random.default_rng(0)
    det = ThermalDetector()
    shifts = []
    for t in range(60):  # camera pans 1.5 px/frame; target flies left to right across the sky
        f = scene(rng, pan=1.5, t=t)
        cx, cy = 40 + 3 * t, 80 + 0.5 * t
        out = det(add_target(f, cx, cy, 8, 6).clip(0, 255).astype(np.uint8), conf=0.25)
        shifts.append(det.last_shift[0])
        if t >= 10:  # after warm-up
            assert near(out, cx, cy, 4), t
            in_trees = out[centres(out)[:, 1] > 185] if len(out) else out
            assert len(in_trees) == 0, (t, in_trees)
    assert np.mean(shifts[1:]) == pytest.approx(-1.5, abs=0.3)  # the world moves left in the image


def test_hovering_target_stays_detected_for_the_hold_time():
    """A target that stops keeps a track-continuing score for the documented hold time, then fades like clutter.

    A faint one (local contrast about 17 sigmas), whose hold time is short enough to watch it end; the hold time grows
    with the contrast (docs/detectors.md)."""
    rng = np.random.default_rng(1)
    det = ThermalDetector()
    hover_from, scores, snrs = 40, [], []
    for t in range(400):
        cx = 60 + 2 * min(t, hover_from)  # moves for 40 frames, then hovers
        c = det.candidates(add_target(scene(rng), cx, 90, 8, 6, heat=20.0).clip(0, 255).astype(np.uint8))
        k = int(np.argmin(np.hypot(*(centres(c["xyxy"]) - [cx, 90]).T)))
        assert near(c["xyxy"], cx, 90, 4), t
        scores.append(float(det.confidence(c["snr"][k], c["z"][k], c["dwell"][k])))
        snrs.append(c["snr"][k])
        if 5 <= t < hover_from:  # (the first frames carry the stream's first-frame credit, dwell_start)
            assert c["dwell"][k] < 8, t  # moving 2 px a frame: its 8 px core leaves its pixels within 4 frames
    scores = np.array(scores)
    hold = det.hold_frames(float(np.median(snrs[hover_from:])), 0.25)
    assert 20 < hold < 300  # finite: a warm spot that never moves is not kept for ever
    assert scores[hover_from:hover_from + int(0.8 * hold)].min() >= 0.25  # above track_high_thresh of akkf.yaml
    assert scores[hover_from + int(1.5 * hold):].max() < 0.25 and scores[-1] < scores[hover_from]


def test_static_warm_spot_fades_while_a_slow_target_does_not():
    """A compact warm cloud in view from the first frame loses its score; a drone drifting 0.5 px a frame keeps it."""
    rng = np.random.default_rng(3)
    det = ThermalDetector()
    cloud, slow = [], []
    for t in range(300):
        f = add_target(scene(rng), 250, 60, 22, 9, heat=20.0)  # the static warm spot, about 17 sigmas
        sx = 40 + 0.5 * t
        c = det(add_target(f, sx, 120, 8, 6).clip(0, 255).astype(np.uint8), conf=0.0)
        d = np.hypot(*(centres(c) - [250, 60]).T)
        cloud.append(c[np.argmin(d), 4] if len(c) and d.min() < 6 else 0.0)
        d = np.hypot(*(centres(c) - [sx, 120]).T)
        slow.append(c[np.argmin(d), 4] if len(c) and d.min() < 6 else 0.0)
    cloud, slow = np.array(cloud), np.array(slow)
    assert cloud[:20].min() > 0.25  # before the hold time it scores like a target
    assert cloud[250:].max() < 0.1  # then below track_low_thresh: no track is kept on it
    assert slow[10:].min() > 0.25


def test_first_frame_dwell_credit_fades_static_clutter_sooner_and_spares_later_targets():
    """``dwell_start``: a warm spot in view from the first frame starts with that dwell, so it fades that many frames
    sooner; a target that appears later and hovers scores exactly as without the credit; one moving from the first
    frame loses the credit within a few frames."""
    def run(start):
        rng = np.random.default_rng(3)
        det = ThermalDetector(ThermalParams(dwell_start=start))
        spot, late, mover = [], [], []
        for t in range(250):
            f = add_target(scene(rng), 250, 60, 22, 9, heat=17.0)  # static, in view from frame 1
            if t >= 10:
                f = add_target(f, 120, 60, 8, 6)  # appears at frame 11 and hovers
            mx = 40 + 1.2 * t  # moves 1.2 px a frame from frame 1
            c = det(add_target(f, mx, 120, 8, 6).clip(0, 255).astype(np.uint8), conf=0.0)
            for out, (x, y) in ((spot, (250, 60)), (late, (120, 60)), (mover, (mx, 120))):
                d = np.hypot(*(centres(c) - [x, y]).T) if len(c) else np.array([np.inf])
                out.append(c[np.argmin(d), 4] if d.min() < 6 else 0.0)
        return np.array(spot), np.array(late), np.array(mover)

    (spot0, late0, mover0), (spot1, late1, mover1) = run(0.0), run(60.0)
    np.testing.assert_array_equal(late1, late0)  # not in the first frame: no credit
    # the spot falls below track_high_thresh (0.25) about 60 frames sooner (and stays below, past the frame noise)
    fade0, fade1 = (int(np.argmax(x < 0.25)) for x in (spot0, spot1))
    assert spot0[:20].min() > 0.25 and 0 < fade1 <= fade0 - 50 and spot1[fade1 + 10:].max() < 0.25
    in_view = slice(6, 200)  # it leaves the frame at about frame 230
    assert mover1[in_view].min() > 0.25
    assert mover1[in_view].tolist() == pytest.approx(mover0[in_view].tolist(), abs=1e-6)
    with pytest.raises(ValueError, match="dwell_start"):
        ThermalParams(dwell_start=-1.0)


def test_dwell_map_credits_the_first_frame_of_a_stream():
    dwell = DwellMap(start=10.0)
    mask = np.zeros((20, 30), bool)
    mask[5:8, 10:14] = True
    out = dwell.update(mask)
    assert out[6, 11] == 11 and out[0, 0] == 0  # the credit, plus this frame; nothing outside the cores
    assert dwell.update(mask)[6, 11] == 12
    assert dwell.update(np.roll(mask, 5, axis=1))[6, 17] == 1  # pixels first covered later: no credit
    dwell.reset()
    assert dwell.update(mask)[6, 11] == 11  # a new stream starts with the credit again


def test_dwell_excess_and_hold_frames_hand_computed():
    det = ThermalDetector(ThermalParams(c0=-2.0, c_s=1.0, c_m=0.5, c_d=-2.0, dwell_hold=30))
    assert det.dwell_excess(np.array([0.0, 30.0, 61.0])).tolist() == pytest.approx([0.0, 0.0, np.log(2.0)])
    # snr e^3, z 0: logit 1 at dwell <= 30; 1 - 2 ln((1 + d) / 31) = logit(0.5) = 0 at d = 31 e^0.5 - 1
    assert det.hold_frames(np.e ** 3, 0.5) == pytest.approx(31 * np.exp(0.5) - 1)
    assert det.confidence(np.e ** 3, 0.0, 31 * np.exp(0.5) - 1) == pytest.approx(0.5)
    assert det.hold_frames(np.e, 0.5) == 0.0  # starts below
    assert ThermalDetector(ThermalParams(c_d=0.0)).hold_frames(50.0, 0.25) == np.inf
    with pytest.raises(ValueError, match="dwell_hold"):
        ThermalParams(dwell_hold=-1)


@pytest.mark.parametrize("size", [(26, 20), (44, 30), (60, 40)])
def test_large_target_detected(size):
    rng = np.random.default_rng(2)
    det = ThermalDetector()
    for t in range(20):
        cx = 80 + 4 * t
        out = det(add_target(scene(rng), cx, 100, *size).clip(0, 255).astype(np.uint8), conf=0.25)
    assert near(out, cx, 100, 4)
    i = np.argmin(np.hypot(*(centres(out) - [cx, 100]).T))
    assert out[i, 2] - out[i, 0] >= 0.7 * size[0]


def test_box_level_keeps_the_core_of_a_blob_with_a_halo():
    """A hot 8x6 core inside a faint 16x14 halo over noise: the whole component's box spans the halo; with
    ``box_level`` 0.5 and ``box_moments`` off the box is the core's pixels, those above half the peak contrast."""
    rng = np.random.default_rng(12)
    frame = rng.normal(60, 1.0, (96, 128)).astype(np.float32)
    frame[41:55, 56:72] += 12  # halo, rows 41-54, cols 56-71
    frame[45:51, 60:68] += 60  # core, rows 45-50, cols 60-67
    frame = frame.clip(0, 255).astype(np.uint8)
    whole, core = (ThermalDetector(ThermalParams(blur=0, box_level=level, box_moments=False)).candidates(frame)["xyxy"]
                   for level in (0.0, 0.5))
    assert len(whole) == len(core) == 1
    assert (whole[0, :2] <= (56, 41)).all() and (whole[0, 2:] >= (72, 55)).all()  # reaches past the halo
    np.testing.assert_allclose(core[0], (60, 45, 68, 51), atol=1)
    with pytest.raises(ValueError, match="box_level"):
        ThermalParams(box_level=1.0)


def gaussian_drones(boxes, shape=(128, 160), amp=60.0, noise=1.0, seed=3):
    """A noisy sky with one Gaussian blob per ``(cx, cy, w, h)`` box, whose extent above 40 % of the peak is the box
    (as :mod:`akkf_plugin.eval.render` draws tight-labelled drones); uint8."""
    from akkf_plugin.eval.render import _SPAN, _add_blob

    frame = np.random.default_rng(seed).normal(60, noise, shape).astype(np.float32)
    for cx, cy, w, h in boxes:
        _add_blob(frame, cx, cy, w / _SPAN, h / _SPAN, amp)
    return frame.clip(0, 255).astype(np.uint8)


@pytest.mark.parametrize("w, h", [(5.0, 4.0), (9.0, 6.5), (18.0, 13.0)])
def test_moment_box_recovers_a_gaussian_drones_box_to_a_fraction_of_a_pixel(w, h):
    """A Gaussian drone at a sub-pixel position: the moment box (default) has its centre within 0.15 px and its sides
    within 8 % of the blob's 40 % extent, the pre-smoothing taken out; the pixel extent of the core (``box_moments``
    off) is a whole number of pixels and off by more."""
    cx, cy = 70.3, 60.7
    frame = gaussian_drones([(cx, cy, w, h)])
    moments, pixels = (ThermalDetector(ThermalParams(box_moments=on)).candidates(frame)["xyxy"] for on in (True, False))
    assert len(moments) == len(pixels) == 1
    b = moments[0]
    np.testing.assert_allclose([(b[0] + b[2]) / 2, (b[1] + b[3]) / 2], [cx, cy], atol=0.15)
    np.testing.assert_allclose([b[2] - b[0], b[3] - b[1]], [w, h], rtol=0.08)
    assert np.array_equal(pixels[0], np.round(pixels[0]))  # pixel edges
    err = lambda box: np.abs(box - [cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]).sum()  # noqa: E731
    assert err(b) < err(pixels[0])


def test_moment_variance_is_that_of_a_gaussian_above_the_level():
    """The closed form against a numerical integral of the weights (exp(-r^2 / 2) - level)+ over the plane."""
    from akkf_plugin.detectors.thermal.detector import moment_variance

    for level in (0.2, 0.4, 0.6):
        g = np.linspace(-4, 4, 801)
        x, y = np.meshgrid(g, g)
        weight = np.maximum(np.exp(-(x * x + y * y) / 2) - level, 0)
        assert moment_variance(level) == pytest.approx((weight * x * x).sum() / weight.sum(), rel=2e-3)


def test_split_separates_drones_whose_halos_touch():
    """Two bright drones 7 px apart form one hysteresis component: without ``split`` one merged detection, with it
    one each, their boxes about their own blobs; a single wide drone (one peak over noise) stays whole."""
    pair = gaussian_drones([(60.0, 60.0, 6.0, 6.0), (67.0, 61.0, 6.0, 6.0)], amp=80.0)
    merged, split = (ThermalDetector(ThermalParams(split=s)).candidates(pair)["xyxy"] for s in (0.0, 3.0))
    assert len(merged) == 1 and len(split) == 2
    centres = np.sort((split[:, 0] + split[:, 2]) / 2)
    np.testing.assert_allclose(centres, [60.0, 67.0], atol=0.6)
    assert (split[:, 2] - split[:, 0] > 5.0).all()  # each keeps its whole blob, not an eroded part
    wide = gaussian_drones([(80.0, 64.0, 20.0, 14.0)], amp=20.0, noise=1.5)
    assert len(ThermalDetector(ThermalParams(split=3.0)).candidates(wide)["xyxy"]) == 1
    with pytest.raises(ValueError, match="split"):
        ThermalParams(split=-1.0)


def drone_above_band_found(det, band_top, drone_y, seed=13):
    """Whether ``det`` finds (score >= 0.25) a faint 5x4 drone over flat sky at row ``drone_y``, flying right for 12
    frames above a 50 px textured warm band from row ``band_top``."""
    rng = np.random.default_rng(seed)
    band = 60 + cv2_blur(np.random.default_rng(7).normal(0, 40, (50, W)).astype(np.float32), 1.0)
    for t in range(12):
        f = rng.normal(60, 1.0, (H, W)).astype(np.float32)
        f[band_top:band_top + 50] += band
        cx = 100 + 2 * t
        out = det(add_target(f, cx, drone_y, 5, 4, heat=14.0).clip(0, 255).astype(np.uint8), conf=0.25)
    return bool(near(out, cx, drone_y, 4))


def test_fine_noise_scale_finds_a_drone_above_clutter():
    """The drone 44 px above the band: the 64 px blocks (and their neighbours) judge it against the band's texture and
    miss it; with the 32 px scale it is judged against the sky."""
    found = {fine: drone_above_band_found(ThermalDetector(ThermalParams(fine_tile=fine)), 150, 106) for fine in (0, 32)}
    assert found == {0: False, 32: True}


def test_finest_noise_scale_finds_a_drone_26_px_above_clutter():
    """The drone 26 px above the band (the real case: a drone just above a cloud bank): the neighbours of its 32 px
    block reach the band's edge and miss it; the 16 px blocks (the default ``fine_tile``) and their neighbours end
    above the band and find it."""
    found = {32: drone_above_band_found(ThermalDetector(ThermalParams(fine_tile=32)), 160, 134),
             16: drone_above_band_found(ThermalDetector(), 160, 134)}
    assert found == {32: False, 16: True}


def test_fine_kernel_finds_a_small_drone_in_front_of_a_cloud():
    """A 5x4 drone 14 noise sigmas warm, flying over a rendered cloud (the swarm videos' clouds): the 62 px top-hat
    keeps the cloud's structure, whose spread hides the drone; the 9 px top-hat drops it and finds the drone."""
    from akkf_plugin.eval.render import _clouds

    cloud = _clouds(np.random.default_rng(3), (H, W))
    found = {}
    for fine in (0, 9):
        det, rng = ThermalDetector(ThermalParams(fine_kernel=fine)), np.random.default_rng(13)
        for t in range(12):
            f = rng.normal(60, 1.0, (H, W)).astype(np.float32) + cloud
            out = det(add_target(f, 100 + 2 * t, 128, 5, 4, heat=14.0).clip(0, 255).astype(np.uint8), conf=0.25)
        found[fine] = bool(near(out, 100 + 2 * 11, 128, 4))
    assert cloud[126:131, 95:130].mean() > 2  # the drone's path is in the cloud
    assert found == {0: False, 9: True}


@pytest.mark.parametrize("fine", [1, 4, -3])
def test_fine_kernel_must_be_odd_and_at_least_3(fine):
    with pytest.raises(ValueError, match="fine_kernel"):
        ThermalParams(fine_kernel=fine)


def test_uint16_equals_uint8_rescaled():
    rng = np.random.default_rng(3)
    d8, d16 = ThermalDetector(), ThermalDetector()
    for t in range(15):
        f8 = add_target(scene(rng), 50 + 3 * t, 70, 7, 5).clip(0, 255).astype(np.uint8)
        f16 = (f8.astype(np.uint16) * 257 + 3000).astype(np.uint16)  # a radiometric-like range
        a, b = d8(f8), d16(f16)
        np.testing.assert_allclose(a, b, atol=1e-3)
    assert len(a)


def test_bgr_and_grey_same():
    rng = np.random.default_rng(4)
    dg, dc = ThermalDetector(), ThermalDetector()
    for t in range(12):
        f = add_target(scene(rng), 50 + 3 * t, 70, 7, 5).clip(0, 255).astype(np.uint8)
        np.testing.assert_allclose(dg(f), dc(np.repeat(f[..., None], 3, 2)), atol=1e-4)


def test_frame_size_change_resets_with_warning():
    det = ThermalDetector()
    det(np.full((64, 80), 50, np.uint8))
    det(np.full((64, 80), 50, np.uint8))
    with pytest.warns(UserWarning, match="frame size changed"):
        out = det(np.full((96, 128), 50, np.uint8))
    assert out.shape == (0, 6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        det(np.full((96, 128), 50, np.uint8))  # same size again: no warning


def test_bad_frames_are_named():
    det = ThermalDetector()
    with pytest.raises(ValueError, match="shape"):
        det(np.zeros((4, 5, 2), np.uint8))
    with pytest.raises(ValueError, match="uint8, uint16 or float"):
        det(np.zeros((4, 5), np.int64))
    with pytest.raises(ValueError, match="NaN"):
        det(np.full((4, 5), np.nan, np.float32))


def test_box_calibration_hand_computed():
    cal = BoxCalibration(a_w=1.5, b_w=2.0, a_h=1.2, b_h=1.0, d_x=1.0, d_y=-0.5)
    # blob (10, 20)-(18, 26): centre (14, 23), size 8 x 6 -> size 14 x 8.2, centre (15, 22.5)
    np.testing.assert_allclose(cal(np.array([[10, 20, 18, 26]])), [[8.0, 18.4, 22.0, 26.6]], atol=1e-5)
    np.testing.assert_allclose(BoxCalibration()(np.array([[1, 2, 5, 9]])), [[1, 2, 5, 9]])
    with pytest.raises(ValueError):
        BoxCalibration(a_w=0)


def test_fit_box_calibration_recovers_model():
    rng = np.random.default_rng(5)
    blob = np.column_stack([rng.uniform(0, 100, 50), rng.uniform(0, 100, 50)])
    blob = np.column_stack([blob, blob + rng.uniform(4, 30, (50, 2))])
    truth = BoxCalibration(1.3, 4.0, 0.8, 3.0, 1.0, 0.5)
    fit = fit_box_calibration(blob, truth(blob))
    assert (fit.a_w, fit.b_w, fit.a_h, fit.b_h, fit.d_x, fit.d_y) == pytest.approx((1.3, 4.0, 0.8, 3.0, 1.0, 0.5),
                                                                                    abs=1e-4)
    with pytest.raises(ValueError):
        fit_box_calibration(blob[:1], blob[:1])


def test_normalizer_is_affine_invariant():
    rng = np.random.default_rng(6)
    g = rng.uniform(0, 255, (40, 50)).astype(np.float32)
    a, b = FrameNormalizer(), FrameNormalizer()
    np.testing.assert_allclose(a(g), b(g * 200 + 7000), atol=1e-3)


def test_phase_correlation_shift():
    rng = np.random.default_rng(8)
    world = cv2_blur(rng.normal(0, 20, (300, 400)).astype(np.float32))
    m = PhaseCorrelationMotion()
    m(world[20:276, 20:340])
    dx, dy = m(world[23:279, 15:335])  # view moved 5 px left and 3 px down: the scene moves +5, -3 in the image
    assert (dx, dy) == pytest.approx((5, -3), abs=0.5)


def bilinear_reference(image, dx, dy):
    """``out(x, y) = image(x - dx, y - dy)`` by the four-neighbour formula on an edge-padded float64 copy."""
    h, w = image.shape
    ix, iy = int(np.floor(-dx)), int(np.floor(-dy))
    fx, fy = -dx - ix, -dy - iy
    pad = 64
    padded = np.pad(image.astype(np.float64), pad, mode="edge")
    yy, xx = np.mgrid[0:h, 0:w]

    def at(oy, ox):
        return padded[pad + yy + iy + oy, pad + xx + ix + ox]

    return (1 - fx) * (1 - fy) * at(0, 0) + fx * (1 - fy) * at(0, 1) + (1 - fx) * fy * at(1, 0) + fx * fy * at(1, 1)


@pytest.mark.parametrize("dx, dy", [(0.3, 0.2), (-0.4, 0.7), (0.99, -0.99), (1.0, 0.0), (-1.0, 0.0), (2.6, -3.3),
                                    (-7.2, 0.1), (0.5, -12.25), (50.5, 0.5)])
def test_translate_is_exact_bilinear(dx, dy):
    image = np.random.default_rng(11).normal(100, 20, (37, 45)).astype(np.float32)
    np.testing.assert_allclose(translate(image, dx, dy), bilinear_reference(image, dx, dy), atol=1e-4)


@pytest.mark.parametrize("shape", [(256, 320), (255, 321), (512, 640)])
def test_phase_correlation_subpixel(shape):
    """Known sub-pixel shifts of a textured scene: the 3x3 centroid with one refinement is within 0.15 px (0.3 px on
    the 2x-reduced correlation at 640x512); one ``cv2.phaseCorrelate`` call (5x5 centroid) misses by up to 0.5 px."""
    h, w = shape
    rng = np.random.default_rng(8)
    world = cv2_blur(rng.normal(0, 20, (h + 40, w + 40)).astype(np.float32))
    base = world[20:20 + h, 20:20 + w]
    errors = []
    for dx, dy in rng.uniform(-4, 4, (10, 2)):
        m = PhaseCorrelationMotion()
        m(base)
        errors.append(np.subtract(m(translate(world, dx, dy)[20:20 + h, 20:20 + w]), (dx, dy)))
        assert m.reliable and m.response > 0.3
    assert np.abs(errors).max() < (0.3 if min(shape) >= 512 else 0.15)


def test_motion_does_not_touch_the_frame():
    """``cv2.phaseCorrelate`` multiplies its inputs by the window in place; the detector's frames must stay as read."""
    rng = np.random.default_rng(3)
    frames = [cv2_blur(rng.normal(100, 20, (64, 80)).astype(np.float32)) for _ in range(3)]
    copies = [f.copy() for f in frames]
    m = PhaseCorrelationMotion()
    for f in frames:
        m(f)
    for f, c in zip(frames, copies, strict=True):
        np.testing.assert_array_equal(f, c)


def test_flat_frames_have_no_reliable_motion():
    m = PhaseCorrelationMotion()
    m(np.zeros((32, 40), np.float32))
    assert m(np.zeros((32, 40), np.float32)) == (0.0, 0.0)
    assert not m.reliable


def cv2_blur(a, sigma=2.0):
    import cv2

    return cv2.GaussianBlur(a, (0, 0), sigma)


def test_background_hold_time():
    assert RegisteredBackground.hold_frames(0.02, 0.5) == pytest.approx(34.3, abs=0.1)
    with pytest.raises(ValueError, match="rate"):
        RegisteredBackground(rate=1.5)


def test_dwell_map_counts_frames_in_place_registered_to_the_camera():
    dwell = DwellMap()
    mask = np.zeros((20, 30), bool)
    mask[5:8, 10:14] = True
    for _ in range(4):
        out = dwell.update(mask)
    assert out[6, 11] == 4 and out[0, 0] == 0
    # the camera pans 2 px left (the scene moves 2 px right in the image): the same blob, registered, keeps counting
    moved = np.roll(mask, 2, axis=1)
    out = dwell.update(moved, (2.0, 0.0))
    assert out[6, 13] == 5 and out[6, 10] == 0  # (10 is left of the moved blob)
    # an unregistered blob at the old place starts again; one frame without the blob resets it
    assert dwell.update(mask)[6, 11] == 1
    assert dwell.update(np.zeros_like(mask))[6, 11] == 0
    # pixels a pan brings into view start at 0, not a copy of the edge
    edge = np.zeros((20, 30), bool)
    edge[:, :3] = True
    dwell.reset()
    dwell.update(edge)
    assert dwell.update(edge, (3.0, 0.0))[10, :3].tolist() == [1.0, 1.0, 1.0]


@pytest.mark.parametrize("args", [{}, {"fine_kernel": 9, "split": 2.0, "dwell_start": 0.0}])
def test_overlap_thread_gives_the_same_detections_and_state(args):
    """Camera motion and background (and the full-resolution top-hat, with ``fine_kernel``) on the second thread (the
    default) or on the caller's: the same detections, shifts and models frame by frame through a pan; a bad frame
    mid-stream raises before either model moves."""
    rng = np.random.default_rng(21)
    both, clean = ThermalDetector(ThermalParams(**args)), ThermalDetector(ThermalParams(**args, overlap=False))
    assert both.params.overlap
    for t in range(30):
        f = add_target(scene(rng, pan=1.5, t=t), 40 + 3 * t, 80, 8, 6).clip(0, 255).astype(np.uint8)
        if t == 15:
            with pytest.raises(ValueError, match="shape"):
                both(np.zeros((4, 5, 2), np.uint8))
        a, b = both(f), clean(f)
        assert np.array_equal(a, b) and both.last_shift == clean.last_shift, t
    assert np.array_equal(both.background._bg, clean.background._bg)
    assert np.array_equal(both.dwell._map, clean.dwell._map)
    assert both._pool is not None and clean._pool is None  # only the overlapping one started a thread


def test_detector_pickles_without_its_thread():
    import pickle

    rng = np.random.default_rng(22)
    det = ThermalDetector()
    frames = [add_target(scene(rng), 40 + 3 * t, 80, 8, 6).clip(0, 255).astype(np.uint8) for t in range(14)]
    for f in frames[:10]:
        det(f)
    copy = pickle.loads(pickle.dumps(det))
    assert copy._pool is None
    for f in frames[10:]:
        assert np.array_equal(copy(f), det(f))


@pytest.mark.parametrize("n", [255, 256, 1, 2])
def test_row_medians_equal_numpy(n):
    from akkf_plugin.detectors.thermal.normalize import _row_medians

    a = np.random.default_rng(n).normal(0, 3, (7, n)).astype(np.float32)
    a[0] = 2.0  # ties
    want = np.median(a, axis=1)
    got = _row_medians(a.copy())
    assert got.dtype == want.dtype and np.array_equal(got, want)


@pytest.mark.parametrize("shape, tiles", [((256, 320), (64, 32)), ((256, 320), (32, 64)), ((250, 300), (64, 32)),
                                          ((211, 333), (48, 16)), ((512, 640), (64, 32)), ((256, 320), (64, 0)),
                                          ((64, 80), (4, 2)), ((2, 80), (2, 0))])
def test_noise_sigma_is_the_per_pixel_minimum_of_the_block_maps(shape, tiles):
    """Whole power-of-two tiles take the minimum on the fine block grid: the same per pixel as resizing both block
    maps to the frame (how other sizes are done), on a top-hat with texture in one corner."""
    det = ThermalDetector(ThermalParams(tile=tiles[0], fine_tile=tiles[1]))
    rng = np.random.default_rng(5)
    spatial = np.abs(rng.normal(0, 1.0, shape)).astype(np.float32)
    spatial[: max(1, shape[0] // 3), : shape[1] // 4] *= 8.0
    spatial[::7, ::5] = 0.0
    h, w = shape
    before = spatial.copy()
    want = np.minimum.reduce([cv2.resize(det.local_noise(spatial, t), (w, h), interpolation=cv2.INTER_NEAREST)
                              for t in tiles if t])
    got = det.noise_sigma(spatial)
    assert np.array_equal(spatial, before)  # the medians reorder copies, never the frame
    assert got.shape == shape and np.array_equal(got, want)
    if min(t for t in tiles if t) > 2:  # (a 2 px block has one sample: no spread)
        assert got.min() < got.max()  # the texture raised its blocks


def test_local_noise_hand_computed():
    """One 4x4 block (2x2 samples at stride 2): median of {0, 2, 4, 10} = 3, MAD = median{3, 1, 1, 7} = 2."""
    det = ThermalDetector(ThermalParams(tile=4, fine_tile=0, noise_floor=0.5))
    s = np.zeros((4, 4), np.float32)
    s[0, 0], s[0, 2], s[2, 0], s[2, 2] = 0, 2, 4, 10
    s[1, 1] = 99.0  # not a sample
    assert det.local_noise(s).tolist() == [[pytest.approx(1.4826 * 2 + 0.5)]]


def _detect_in_child(det, frame, want, out):
    out.put(bool(np.array_equal(det(frame), want)))


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs fork")
def test_detector_in_a_forked_process_starts_its_own_thread():
    """The worker thread does not survive a fork: a detector used before the fork still works in the child."""
    import multiprocessing as mp

    rng = np.random.default_rng(23)
    frames = [add_target(scene(rng), 40 + 3 * t, 80, 8, 6).clip(0, 255).astype(np.uint8) for t in range(12)]
    det, twin = ThermalDetector(), ThermalDetector()
    for f in frames[:-1]:
        det(f), twin(f)
    want = twin(frames[-1])
    ctx = mp.get_context("fork")
    out = ctx.Queue()
    child = ctx.Process(target=_detect_in_child, args=(det, frames[-1], want, out))
    child.start()
    child.join(timeout=20)
    alive = child.is_alive()
    if alive:
        child.kill()
    assert not alive, "the forked detector hung on its parent's thread"
    assert child.exitcode == 0 and out.get(timeout=5)


def test_presets_swarm_sky_splits_touching_drones_and_svanstrom_keeps_its_fitted_box():
    """``swarm_sky`` (the preset for swarms against the sky) gives two touching drones one detection each, where the
    default detector merges them; ``svanstrom_ir`` keeps the pixel extent of the core that its calibration was fitted
    on, so its boxes are the fitted affine map of whole-pixel blob sides."""
    pair = gaussian_drones([(60.0, 60.0, 6.0, 6.0), (67.0, 61.0, 6.0, 6.0)], amp=80.0)
    assert len(ThermalDetector()(pair)) == 1
    assert len(ThermalDetector.from_config("swarm_sky")(pair)) == 2
    svan = ThermalDetector.from_config("svanstrom_ir")
    single = gaussian_drones([(70.3, 60.7, 9.0, 6.5)])
    box = svan(single)[0]
    side = box[2] - box[0]
    blob = (side - svan.params.b_w) / svan.params.a_w
    assert blob == pytest.approx(round(blob), abs=1e-3)



def test_on_8bit_compressed_video_no_channel_reports_codec_specks_as_drones():
    """The demo's 8-bit mp4 swarm clip (35 drones at frame 20): the top-hats of its codec-flattened sky are mostly
    exactly 0, their MAD 0; with a grey level's rounding noise as the floor of every channel's sigma, neither the
    default nor ``fine_kernel`` reports more blobs than there are drones (without the floor: 48 and 285 a frame, every
    one-level speck), and the 9 px top-hat finds more of the drones than the default."""
    from akkf_plugin.eval.video import read_frames

    seq = Path(__file__).resolve().parents[1] / "akkf_plugin" / "data" / "swarm_multiuav" / "MultiUAV-054-sky"
    frames = [f for _, f in zip(range(20), read_frames(seq), strict=False)]
    gt = np.loadtxt(seq / "gt" / "gt.txt", delimiter=",")
    drones = int((gt[:, 0] == 20).sum())
    counts = {}
    for fine in (0, 9):
        det = ThermalDetector(ThermalParams(fine_kernel=fine))
        counts[fine] = [len(det(f, conf=0.25)) for f in frames][-1]
    assert det.normalizer.quantum == pytest.approx(det.normalizer.scale) and det.normalizer.quantum > 1
    assert drones == 35 and 0.4 * drones <= counts[0] < counts[9] <= drones


def test_frame_scratch_keeps_one_array_per_name_shape_and_dtype():
    from akkf_plugin.detectors.thermal.scratch import FrameScratch

    ws = FrameScratch()
    a = ws.get("a", (4, 5))
    assert a.dtype == np.float32 and ws.get("a", (4, 5)) is a  # the same memory next frame
    assert ws.get("b", (4, 5)) is not a  # another name
    b = ws.get("a", (4, 6))
    assert b.shape == (4, 6) and ws.get("a", (4, 6)) is b  # another size: a new array, kept from then on
    c = ws.get("a", (4, 6), np.uint8)
    assert c.dtype == np.uint8 and c is not b
    spare = np.zeros((2, 2), np.float32)
    ws.put("spare", spare)
    assert ws.get("spare", (2, 2)) is spare


def test_intermediates_written_into_given_arrays_equal_new_ones():
    """``spatial_contrast``, ``fine_contrast``, ``noise_levels`` and ``translate`` with ``out``: the same values as
    without, written into the arrays given (no new frame-size arrays per frame)."""
    rng = np.random.default_rng(3)
    frame = (scene(rng) + 0).astype(np.float32)
    add_target(frame, 100, 60, 6, 5)
    det = ThermalDetector(ThermalParams(fine_kernel=9))
    out = np.full_like(frame, np.nan)
    assert det.spatial_contrast(frame, out) is out and np.array_equal(out, det.spatial_contrast(frame))
    fine = np.full_like(frame, np.nan)
    assert det.fine_contrast(frame, fine) is fine and np.array_equal(fine, det.fine_contrast(frame))
    level, sigma = np.full_like(frame, np.nan), np.full_like(frame, np.nan)
    got = det.noise_levels(out, 1.5, (level, sigma))
    want = det.noise_levels(out, 1.5)
    assert got[0] is level and got[1] is sigma
    assert np.array_equal(level, want[0]) and np.array_equal(sigma, want[1])
    moved = np.full_like(frame, np.nan)
    assert translate(frame, 0.3, -0.6, moved) is moved and np.array_equal(moved, translate(frame, 0.3, -0.6))
    assert np.array_equal(translate(frame, 2.5, 1.0, moved), translate(frame, 2.5, 1.0))  # a new array past 1 px


@pytest.mark.parametrize("args", [{}, {"fine_kernel": 9, "split": 2.0}])
def test_a_new_frame_size_mid_stream_detects_as_a_new_detector(args):
    """The kept arrays follow the frame size: after a stream at 320x256, one at 256x192 gives a fresh detector's
    detections and candidates, and so does a third stream at the first size again."""
    rng = np.random.default_rng(8)
    streams = []
    for h, w in ((H, W), (192, 256), (H, W)):
        frames = []
        for t in range(8):
            f = rng.normal(60, 2, (h, w)).astype(np.float32)
            add_target(f, 40 + 3 * t, 60, 7, 5)
            add_target(f, 120 - 2 * t, 90, 5, 5, heat=40.0)
            frames.append(f.clip(0, 255).astype(np.uint8))
        streams.append(frames)
    det = ThermalDetector(ThermalParams(**args))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the size-change warning
        for frames in streams:
            fresh = ThermalDetector(ThermalParams(**args))
            for f in frames[:-1]:
                assert np.array_equal(det(f), fresh(f))
            got, want = det.candidates(frames[-1]), fresh.candidates(frames[-1])
            assert len(want["xyxy"]) == 2 and all(np.array_equal(got[k], want[k]) for k in want)


def test_core_extents_hand_computed():
    from akkf_plugin.detectors.thermal.detector import core_extents

    blob, rows, cols = np.array([0, 0, 1, 0, 1]), np.array([2, 3, 0, 5, 1]), np.array([4, 1, 0, 2, 7])
    assert core_extents(blob, rows, cols, 2).tolist() == [[1, 2, 5, 6], [0, 0, 8, 2]]


def test_moment_boxes_of_several_blobs_equal_each_alone():
    """The row and column sums of a core's weights (multiples of its level's float32 spacing) are exact in any order:
    blobs measured together give each one's box alone to the bit; a flat core (all weights 0) gets its pixel extent,
    and a Gaussian blob's centre is its centroid."""
    from akkf_plugin.detectors.thermal.detector import moment_boxes

    rng = np.random.default_rng(5)
    blobs = []
    for w, h in ((7, 5), (12, 9), (3, 3), (20, 14)):
        yy, xx = np.mgrid[:h, :w]
        contrast = (40 * np.exp(-((xx - w / 2 + 0.3) ** 2 + (yy - h / 2) ** 2) / 6) + rng.normal(0, 1, (h, w)))
        contrast = np.abs(contrast).astype(np.float32)
        level = np.float32(0.4) * contrast.max()
        rows, cols = np.nonzero(contrast >= level)
        blobs.append((rows, cols, contrast[rows, cols] - level, (w, h)))
    blobs.append((np.array([1, 1, 2]), np.array([0, 3, 2]), np.zeros(3, np.float32), (4, 3)))  # flat
    alone = np.vstack([moment_boxes(np.zeros(len(r), np.intp), r, c, v, np.array([s]), 0.4, 0.8)
                       for r, c, v, s in blobs])
    cat = [np.concatenate(parts) for parts in zip(*[b[:3] for b in blobs], strict=True)]
    blob = np.repeat(np.arange(len(blobs)), [len(b[0]) for b in blobs])
    order = rng.permutation(len(blob))  # any order of the pixels
    together = moment_boxes(blob[order], *(a[order] for a in cat), np.array([b[3] for b in blobs]), 0.4, 0.8)
    assert together.dtype == np.float32 and np.array_equal(together, alone)
    assert together[-1].tolist() == [0, 1, 4, 3]
    b = together[1]
    assert abs((b[0] + b[2]) / 2 - (12 / 2 - 0.3 + 0.5)) < 0.3 and abs((b[1] + b[3]) / 2 - (9 / 2 + 0.5)) < 0.3


def test_split_components_relabels_in_place():
    """Two touching drones: the split writes the new label into the caller's label image (no frame-size copy)."""
    from akkf_plugin.detectors.thermal.detector import split_components

    snr = np.zeros((20, 30), np.float32)
    yy, xx = np.mgrid[:20, :30]
    for cx in (10, 15):
        snr += 20 * np.exp(-((xx - cx) ** 2 + (yy - 10) ** 2) / 4).astype(np.float32)
    grown = (snr > 3).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(grown, connectivity=8)
    assert n == 2
    seed = np.flatnonzero(snr > 6)
    n2, labels2, stats2 = split_components(labels, stats, snr, seed, 2.0)
    assert n2 == 3 and labels2 is labels
    assert labels[10, 10] == 1 and labels[10, 15] == 2 and stats2[1, 4] + stats2[2, 4] == stats[1, 4]



@pytest.mark.parametrize("shape", [(256, 320), (250, 300)])
def test_snr_maps_on_the_block_grid_equal_the_per_pixel_maps(shape):
    """Frames that the tiles divide take the block-grid path, others the per-pixel maps: both give ``S / sigma`` and
    ``S / sigma - level / sigma`` of :meth:`noise_levels` to the bit, written into the arrays given."""
    rng = np.random.default_rng(11)
    image = np.abs(rng.normal(0, 3, shape)).astype(np.float32)
    image[40:60, 50:80] += 30  # a target that fills blocks
    det = ThermalDetector()
    level, sigma = det.noise_levels(image, 1.5)
    snr, grow = np.full_like(image, np.nan), np.full_like(image, np.nan)
    got = det._snr_maps(image, 1.5, "test", (snr, grow))
    assert got[0] is snr and got[1] is grow
    assert np.array_equal(snr, image / sigma) and np.array_equal(grow, image / sigma - level / sigma)
    inplace = image.copy()
    assert np.array_equal(det._snr_maps(inplace, 1.5, "test", (inplace, np.empty_like(image)))[0], snr)
