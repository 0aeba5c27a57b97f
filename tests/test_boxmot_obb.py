"""Oriented boxes (OBB) in BoxMOT ``akkf``: the filter, the tracker's behaviour, parity, and the real entry points.

1. The OBB filter is the AKKF filter on centre and size with the angle as BoxMOT carries it: with the AKKF terms off it
   is BoxMOT's ``KalmanFilterXYWH(ndim=5)``; with them on, its box block is :class:`AKKFKalmanFilter`'s.
2. With the AKKF terms and coasting off, BoxMOT ``akkf`` on OBB is BoxMOT ``botsort`` on OBB (CMC too).
3. Rotated targets keep their IDs and their angle through updates, coasting, equivalent box forms and the +-pi wrap.
4. Parity with Ultralytics AKKF on OBB results (same IDs, boxes and angles on the same detections).
5. ``create_tracker(TrackerSpec("akkf", geometry="obb"))`` in a fresh interpreter and ``boxmot track --geometry obb``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
torch = pytest.importorskip("torch")
os.environ.setdefault("YOLO_OFFLINE", "1")

from boxmot.motion.kalman_filters.xywh import KalmanFilterXYWH  # noqa: E402
from boxmot.structures import Detections, OrientedBoxes, Tracks  # noqa: E402
from boxmot.trackers import TrackerSpec, create_tracker  # noqa: E402
from boxmot.trackers.config import load_tracker_defaults  # noqa: E402

from akkf_plugin.config import ConfigError  # noqa: E402
from akkf_plugin.integrations.boxmot_tracker import (  # noqa: E402
    OBB_ANGLE,
    OBB_BOX,
    AKKFBotSort,
    BoxMOTAKKFFilter,
    BoxMOTAKKFOBBFilter,
)
from akkf_plugin.kalman import AKKFKalmanFilter  # noqa: E402

OFF = {"aamd": False, "pavb": False, "dmne": False, "size_noise": 0.05}  # the AKKF terms off: BoT-SORT's filter
ENV = {**os.environ, "YOLO_OFFLINE": "1", "AKKF_PLUGIN_AUTOLOAD": "1"}


def make(name: str = "akkf", **options):
    """An OBB tracker from BoxMOT's factory; no CMC and no appearance model unless asked (no images here)."""
    options = {"use_cmc": False, "use_embeddings": False, **options}
    return create_tracker(TrackerSpec(name, geometry="obb", options=tuple(sorted(options.items()))))


def obb(centres, size=(30.0, 12.0), angle=0.4, conf=0.9, cls=0) -> np.ndarray:
    """(N, 7) rows ``xc, yc, w, h, angle, conf, cls``."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    n = len(c)
    wh = np.broadcast_to(np.asarray(size, dtype=np.float64), (n, 2))
    return np.column_stack([c, wh, np.broadcast_to(angle, (n,)), np.broadcast_to(conf, (n,)), np.full(n, cls)])


def scene(seed: int, n: int = 10, frames: int = 50, spin: float = 0.0, miss: float = 0.1,
          long_side_first: bool = False) -> list[np.ndarray]:
    """Seeded OBB detections: moving, slowly growing rotated targets (angle ``a0 + spin * f``), misses, scores across
    both association stages, one-frame false positives; ``long_side_first``: ``w >= h`` (Ultralytics' form)."""
    rng = np.random.default_rng(seed)
    pos, vel = rng.uniform(60, 560, (n, 2)), rng.uniform(-1.5, 1.5, (n, 2))
    size, a0 = rng.uniform(12, 36, (n, 2)), rng.uniform(-1.4, 1.4, n)
    if long_side_first:
        size = np.sort(size, axis=1)[:, ::-1] + [[1.0, 0.0]]
    out = []
    for f in range(frames):
        rows = []
        for i in range(n):
            if rng.random() < miss:
                continue
            c, s = pos[i] + vel[i] * f + rng.normal(0, 0.3, 2), size[i] * (1 + 0.004 * f) + rng.normal(0, 0.2, 2)
            rows.append([*c, *s, a0[i] + spin * f, rng.uniform(0.2, 0.95), 0])
        if rng.random() < 0.2:
            rows.append([*rng.uniform(60, 560, 2), 9.0, 7.0, rng.uniform(-1.5, 1.5), rng.uniform(0.3, 0.9), 0])
        out.append(np.asarray(rows, dtype=np.float64).reshape(-1, 7))
    return out


def by_id(rows: np.ndarray, id_offset: int = 0) -> np.ndarray:
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, 9).copy()
    rows[:, 5] -= id_offset
    return rows[np.argsort(rows[:, 5], kind="stable")]


# ----------------------------------------------------------------------------------------------------------------
# 1. The filter
# ----------------------------------------------------------------------------------------------------------------
def random_obb_states(rng, n: int):
    z = np.column_stack([rng.uniform(0, 600, (n, 2)), rng.uniform(5, 60, (n, 2)), rng.uniform(-3.0, 3.0, n)])
    return z


def equivalent_form(z: np.ndarray, k: int) -> np.ndarray:
    """The same rectangle in another form: ``(h, w, a + pi/2)``, ``(w, h, a + pi)`` or ``(h, w, a - pi/2)``."""
    x = z.copy()
    if k % 3 == 0:
        x[2], x[3], x[4] = z[3], z[2], z[4] + np.pi / 2
    elif k % 3 == 1:
        x[4] = z[4] + np.pi
    else:
        x[2], x[3], x[4] = z[3], z[2], z[4] - np.pi / 2
    return x


@pytest.mark.parametrize("seed", [0, 1])
def test_obb_filter_with_terms_off_is_boxmot_obb_filter(seed):
    """Initiate (angle wrap), batched and single prediction, update with equivalent box forms (BoxMOT aligns them),
    angle-velocity damping: all as BoxMOT's ``KalmanFilterXYWH(ndim=5)``."""
    rng = np.random.default_rng(seed)
    ours, stock = BoxMOTAKKFOBBFilter(**OFF), KalmanFilterXYWH(ndim=5)
    z = random_obb_states(rng, 8)
    z[0, 4] = 4.0  # wrapped to 4 - 2 pi at initiation
    states = [ours.initiate(row) for row in z]
    for (m, c), row in zip(states, z, strict=True):
        ms, cs = stock.initiate(row)
        np.testing.assert_allclose(m, ms, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c, cs, rtol=1e-12, atol=1e-15)
    assert states[0][0][4] == pytest.approx(4.0 - 2 * np.pi)
    mean, cov = np.array([s[0] for s in states]), np.array([s[1] for s in states])
    mean[:, 5:] = rng.normal(0, 1.5, (8, 5))
    mean[1, 4], mean[1, 9] = np.pi - 0.005, 0.0  # measured just beyond pi below: the posterior is wrapped
    for step in range(4):
        pm, pc = ours.multi_predict(mean, cov)
        sm, sc = stock.multi_predict(mean.copy(), cov.copy())
        np.testing.assert_allclose(pm, sm, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(pc, sc, rtol=1e-9, atol=1e-12)
        single = ours.predict(mean[0], cov[0])
        np.testing.assert_allclose(single[0], stock.predict(mean[0], cov[0])[0], rtol=1e-12, atol=1e-9)
        meas = np.column_stack([pm[:, :4] + rng.normal(0, 1, (8, 4)), pm[:, 4] + rng.normal(0, 0.05, 8)])
        meas[1, 4] = pm[1, 4] + 0.04
        meas = np.array([equivalent_form(row, k + step) if k % 2 else row for k, row in enumerate(meas)])
        given = meas.copy()
        batched = ours.multi_update(pm, pc, meas)
        np.testing.assert_array_equal(meas, given)  # the caller's measurements are not aligned in place
        for k in range(8):
            sm1, sc1 = stock.update(pm[k], pc[k], meas[k])
            np.testing.assert_allclose(batched[0][k], sm1, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(batched[1][k], sc1, rtol=1e-7, atol=1e-12)
            np.testing.assert_allclose(ours.update(pm[k], pc[k], meas[k])[0], sm1, rtol=1e-9, atol=1e-9)
        mean, cov = batched
    assert (np.abs(mean[:, 4]) <= np.pi).all()
    with pytest.raises(ValueError, match="dt"):
        ours.multi_predict(mean, cov, dt=0.5)


def test_obb_filter_box_block_is_the_akkf_filter_and_the_angle_is_boxmot_s():
    """AKKF terms on (AAMD, PAVB, DMNE with an aspect-ratio anomaly): the centre/size block of the 10-D state follows
    :class:`AKKFKalmanFilter` exactly, the angle block follows BoxMOT's angle model untouched by the AKKF terms."""
    params = {"aamd_mode": "always", "dmne": True, "alpha": 0.6, "beta": 40.0, "gamma": 1.5, "kappa": 8.0, "eps": 1.0,
              "size_noise": 0.1}
    ours, box, stock = BoxMOTAKKFOBBFilter(**params), AKKFKalmanFilter(**params), KalmanFilterXYWH(ndim=5)
    z = np.array([[100.0, 80.0, 24.0, 10.0, 0.5], [300.0, 200.0, 8.0, 14.0, -1.0]])
    states = [ours.initiate(row) for row in z]
    mean, cov = np.array([s[0] for s in states]), np.array([s[1] for s in states])
    mean[:, 5:9], mean[:, 9] = [[2.0, -1.0, 0.8, -0.5], [-3.0, 0.5, -0.4, 0.6]], [0.02, -0.01]
    bm, bc = mean[:, OBB_BOX], cov[:, OBB_BOX][:, :, OBB_BOX]
    am, ac = mean.copy(), cov.copy()
    for _ in range(3):
        mean, cov = ours.multi_predict(mean, cov)
        bm, bc = box.multi_predict(bm, bc)
        am, ac = stock.multi_predict(am, ac)
        np.testing.assert_allclose(mean[:, OBB_BOX], bm, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(cov[:, OBB_BOX][:, :, OBB_BOX], bc, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(mean[:, OBB_ANGLE], am[:, OBB_ANGLE], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(cov[:, OBB_ANGLE][:, :, OBB_ANGLE], ac[:, OBB_ANGLE][:, :, OBB_ANGLE], rtol=1e-12)
        meas = np.column_stack([bm[:, :4] * [1.0, 1.0, 1.4, 0.8], am[:, 4] + 0.05])  # aspect anomaly: rho > 1
        assert (box.noise_scale(bm, meas[:, :4]) > 1.2).all()
        mean, cov = ours.multi_update(mean, cov, meas)
        bm, bc = box.multi_update(bm, bc, meas[:, :4])
        updated = [stock.update(m, c, zz) for m, c, zz in zip(am, ac, meas, strict=True)]
        am, ac = np.array([u[0] for u in updated]), np.array([u[1] for u in updated])
        np.testing.assert_allclose(mean[:, OBB_BOX], bm, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(mean[:, OBB_ANGLE], am[:, OBB_ANGLE], rtol=1e-9, atol=1e-12)
    assert not np.allclose(bm, am[:, OBB_BOX])  # the AKKF terms did act on the box


def test_obb_update_aligns_float32_boxes_in_float64_and_scales_r_by_confidence():
    """A float32 box in another equivalent form (``h, w, angle + pi/2``) is aligned to the state in float64 (the
    posterior of its float64 twin, bit for bit); a detection confidence scales the box block's ``R`` as the AKKF
    filter's NSA term does (the angle block is BoxMOT's, untouched)."""
    params = {"dmne": True, "kappa": 4.0}
    ours, box = BoxMOTAKKFOBBFilter(**params), AKKFKalmanFilter(**params)
    mean, cov = ours.initiate(np.array([100.0, 80.0, 24.0, 10.0, 0.3]))
    mean, cov = ours.multi_predict(mean[None], cov[None])
    swapped = np.array([[101.3, 80.6, 10.2, 23.7, 0.3 + np.pi / 2 + 0.01]])
    want = ours.multi_update(mean, cov, swapped.astype(np.float32).astype(np.float64))
    got = ours.multi_update(mean, cov, swapped.astype(np.float32))
    assert got[0].dtype == np.float64 and np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert abs(got[0][0, 2] - 24.0) < 1 and abs(got[0][0, 3] - 10.0) < 1  # matched as w, h: the form was aligned
    plain = np.array([[101.3, 80.6, 23.7, 10.2, 0.31]])
    bm, bc = mean[:, OBB_BOX], cov[:, OBB_BOX][:, :, OBB_BOX]
    for conf in (None, np.array([0.9])):
        m, c = ours.multi_update(mean, cov, plain, conf)
        em, ec = box.multi_update(bm, bc, plain[:, :4], conf)
        np.testing.assert_allclose(m[:, OBB_BOX], em, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(c[:, OBB_BOX][:, :, OBB_BOX], ec, rtol=1e-12, atol=1e-9)
    assert not np.allclose(ours.multi_update(mean, cov, plain, np.array([0.9]))[1], ours.multi_update(mean, cov,
                                                                                                      plain)[1])


# ----------------------------------------------------------------------------------------------------------------
# 2. akkf with its terms off is botsort, on OBB
# ----------------------------------------------------------------------------------------------------------------
def textured_frames(frames: int, shift=(2, 1)) -> list[np.ndarray]:
    rng = np.random.default_rng(7)
    base = (rng.random((560, 700, 3)) * 255).astype(np.uint8)
    base = np.repeat(np.repeat(base[::8, ::8], 8, axis=0), 8, axis=1)[:480, :640]
    return [np.ascontiguousarray(np.roll(base, (f * shift[1], f * shift[0]), axis=(0, 1))) for f in range(frames)]


def with_embeddings(dets: np.ndarray, k: int) -> Detections:
    """OBB ``Detections`` with a fixed 16-D embedding per target row (seeded by the row's position)."""
    rng = np.random.default_rng(np.round(dets[:, 0] / 50).astype(int) % 97 + 1)
    return Detections(
        geometry=OrientedBoxes(torch.as_tensor(dets[:, :5], dtype=torch.float32)),
        scores=torch.as_tensor(dets[:, 5], dtype=torch.float32),
        class_ids=torch.as_tensor(dets[:, 6], dtype=torch.int64),
        sample_id=f"s{k}",
        embeddings=torch.as_tensor(rng.random((len(dets), 16)).astype(np.float32)),
    )


@pytest.mark.parametrize("options", [{}, {"use_cmc": True, "cmc_method": "sof"}, {"use_embeddings": True}],
                         ids=["plain", "cmc", "embeddings"])
def test_akkf_obb_with_terms_off_is_boxmot_botsort_obb(options):
    akkf_defaults, botsort_defaults = load_tracker_defaults("akkf"), load_tracker_defaults("botsort")
    shared = {k: v for k, v in akkf_defaults.items() if k in botsort_defaults}
    shared.update({"use_cmc": False, "use_embeddings": False, **options})
    akkf = make(coast_frames=0, **OFF, **shared)
    botsort = make("botsort", **shared)
    frames = scene(3, frames=30, spin=0.01)
    images = textured_frames(len(frames)) if shared["use_cmc"] else [None] * len(frames)
    total = 0
    for k, (dets, img) in enumerate(zip(frames, images, strict=True)):
        inputs = with_embeddings(dets, k) if shared["use_embeddings"] else dets
        a, b = akkf.update(inputs, img), botsort.update(inputs, img)
        if shared["use_embeddings"]:
            a, b = a.to_obb_rows(), b.to_obb_rows()
        a, b = by_id(a), by_id(b)
        assert a.shape == b.shape, f"frame {k + 1}"
        np.testing.assert_array_equal(a[:, 5:], b[:, 5:], err_msg=f"frame {k + 1}")
        np.testing.assert_allclose(a[:, :5], b[:, :5], atol=1e-3, err_msg=f"frame {k + 1}")
        total += len(a)
    assert total > 100


def test_akkf_terms_change_obb_tracks():
    """Guard for the comparison above: the AKKF defaults do change OBB tracks (they are not botsort's)."""
    akkf, botsort = make(), make("botsort")
    differs = False
    for dets in scene(3, frames=30):
        a, b = by_id(akkf.update(dets)), by_id(botsort.update(dets))
        differs |= a.shape != b.shape or not np.allclose(a[:, :5], b[:, :5], atol=1e-3)
    assert differs


# ----------------------------------------------------------------------------------------------------------------
# 3. Behaviour on rotated targets
# ----------------------------------------------------------------------------------------------------------------
def test_rotating_targets_keep_their_ids_and_angles():
    """Three rotated targets, one spinning at 0.03 rad/frame across the +-pi wrap: IDs stable, angles followed."""
    tracker = make()
    ids: dict[int, set[int]] = {0: set(), 1: set(), 2: set()}
    spin, spinning = 0.03, []
    for f in range(40):
        angles = [0.6, -1.1, np.pi - 0.6 + spin * f]  # the third passes pi at frame 20
        wrapped = (np.asarray(angles) + np.pi) % (2 * np.pi) - np.pi
        dets = obb([[100 + 1.5 * f, 120], [400, 100 + f], [250, 350 - f]], size=[[30, 12], [14, 40], [36, 16]],
                   angle=wrapped)
        out = tracker.update(dets)
        for row in out:
            ids[int(row[8])].add(int(row[5]))
        if f > 3:
            assert len(out) == 3
            out = out[np.argsort(out[:, 8])]
            np.testing.assert_allclose(out[:2, 4], angles[:2], atol=1e-5)  # constant angles carried exactly
            # the spinning one: BoxMOT's angle model follows it with a lag (modulo 2 pi) ...
            lag = (angles[2] - out[2, 4] + np.pi) % (2 * np.pi) - np.pi
            assert 0 <= lag < 0.35
            np.testing.assert_allclose(out[:, 2:4], [[30, 12], [14, 40], [36, 16]], atol=0.5)
            spinning.append(out[2, 4])
    assert all(len(v) == 1 for v in ids.values()) and len(set.union(*ids.values())) == 3
    # BoxMOT keeps a track's output angle continuous across +-pi (each aligned to the track's previous output)
    steps = np.diff(spinning)
    assert (steps > 0).all() and (steps < 0.1).all() and spinning[-1] > np.pi


@pytest.mark.parametrize("name", ["akkf", "botsort"])
def test_oriented_boxes_are_matched_by_their_rotated_overlap(name):
    """A 100x10 box turned 90 degrees moving 12 px a frame along its length (as the Ultralytics side's test): one
    identity in every frame. Unrotated, successive boxes would barely overlap."""
    tracker = make(name)
    ids = [tracker.update(obb([[320, 60 + 12 * k]], size=(100, 10), angle=np.pi / 2))[:, 5].tolist() for k in range(8)]
    assert ids == [[0.0]] * 8


def test_equivalent_box_forms_keep_the_track_and_its_size():
    """A detector may report one rectangle as ``(w, h, a)`` or ``(h, w, a + pi/2)``: one track, one consistent size."""
    tracker = make()
    for f in range(12):
        det = obb([[200 + f, 150]], size=(30, 12), angle=0.3)
        if f % 2:
            det[0, 2], det[0, 3], det[0, 4] = 12, 30, 0.3 + np.pi / 2
        out = tracker.update(det)
    assert len(tracker.active_tracks) == 1 and out[0, 5] == 0
    np.testing.assert_allclose(tracker.active_tracks[0].mean[2:5], [30, 12, 0.3], atol=0.05)
    np.testing.assert_allclose(out[0, 2:5], [30, 12, 0.3], atol=0.05)


def test_coasting_outputs_the_predicted_oriented_box_with_det_ind_minus_1():
    tracker = make(coast_frames=1, alpha=0.5, beta=10.0)
    for f in range(8):
        tracker.update(obb([[100 + 2 * f, 100], [300, 200 + f]], angle=[0.4, -0.9]))
    tracks = sorted(tracker.active_tracks, key=lambda t: t.id)
    mean, cov = np.array([t.mean for t in tracks]), np.array([t.covariance for t in tracks])
    expected, _ = BoxMOTAKKFOBBFilter(alpha=0.5, beta=10.0).multi_predict(mean, cov)
    coasted = by_id(tracker.update(np.empty((0, 7))))
    np.testing.assert_array_equal(coasted[:, 8], -1)
    np.testing.assert_allclose(coasted[:, :5], expected[:, :5], rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(coasted[:, 4], [0.4, -0.9], atol=1e-5)
    assert tracker.update(np.empty((0, 7))).shape == (0, 9)  # beyond tau_coast


def test_tfps_off_outputs_births_with_their_oriented_box():
    on, off = make(tfps=True), make(tfps=False)
    frames = [obb([[100 + f, 100]], angle=0.4) for f in range(3)]
    for dets in frames:
        on.update(dets)
        off.update(dets)
    with_birth = np.vstack([obb([[103, 100]], angle=0.4), obb([[400, 300]], size=(20, 8), angle=-0.5)])
    assert len(on.update(with_birth)) == 1
    out = off.update(with_birth)
    birth = out[out[:, 8] == 1]
    np.testing.assert_allclose(birth[0, :5], [400, 300, 20, 8, -0.5], atol=1e-5)


def test_obb_association_is_boxmot_s_rotated_asso_func():
    """The tiny-target costs are axis-aligned: for OBB every stage uses BoxMOT's asso_func (rotated IoU by default),
    so the shipped buffered-IoU defaults and any asso_func are accepted, and the cost is BoxMOT's."""
    tracker = make()  # shipped defaults: iou_buffer > 0
    assert tracker.iou_buffer > 0 and tracker._plain_iou
    tracker.update(obb([[100, 100], [200, 100]], angle=[0.0, 0.8]))
    dets = obb([[102, 100], [200, 103]], angle=[0.1, 0.8])
    cost = tracker.association_distance(tracker.active_tracks, dets)
    expected = 1 - tracker.asso_func(np.array([t.xywha for t in tracker.active_tracks]), dets[:, :5])
    np.testing.assert_allclose(cost, expected, rtol=1e-6)
    assert cost[0, 0] > 0.05  # rotated IoU of the 0.1 rad turn, not 0 (an axis-aligned cost of w, h would be ~0)
    assert make(asso_func="giou", match_metric="centre")._asso_func_base_name == "giou"
    with pytest.raises(ConfigError, match="asso_func"):  # axis-aligned boxes: the AKKF costs replace asso_func
        create_tracker(TrackerSpec("akkf", options=(("asso_func", "giou"), ("use_cmc", False))))


def test_every_obb_track_uses_the_tracker_s_own_obb_filter_in_one_batched_prediction():
    tracker, other = make(alpha=0.2), make(alpha=0.3)
    for f in range(5):
        dets = obb([[100 + f, 100], [300, 200], [200, 400 - f]], angle=[0.1, 0.2, 0.3])
        tracker.update(dets)
        other.update(dets)
    kf = tracker.kalman_filter
    assert type(kf) is BoxMOTAKKFOBBFilter and kf.alpha == 0.2 and kf is not other.kalman_filter
    assert all(t.kalman_filter is kf for t in tracker.active_tracks)
    calls = []
    original = kf.multi_predict
    kf.multi_predict = lambda m, c, **kw: calls.append(np.shape(m)) or original(m, c, **kw)
    tracker.update(obb([[105, 100], [300, 200], [200, 395]], angle=[0.1, 0.2, 0.3]))
    assert calls == [(3, 10)]
    tracker.reset()
    assert type(tracker.kalman_filter) is BoxMOTAKKFOBBFilter and tracker.kalman_filter is not kf
    assert tracker.kalman_filter.alpha == 0.2
    aabb = AKKFBotSort(use_cmc=False)
    assert type(aabb.kalman_filter) is BoxMOTAKKFFilter and aabb.kalman_filter.ndim == 4


def test_unobserved_aamd_mode_damps_only_lost_obb_tracks():
    """``aamd_mode="unobserved"`` works on the OBB state: the lost track's velocity is damped, the tracked one's not."""
    tracker = make(aamd_mode="unobserved", alpha=0.8, beta=1.0, coast_frames=2)
    for f in range(8):
        tracker.update(obb([[100 + 3 * f, 100], [300 + 3 * f, 300]], angle=0.2))
    tracker.update(obb([[124, 100]], angle=0.2))  # the second target missed: lost
    lost = tracker.lost_stracks[0]
    v_before, area = lost.mean[5], lost.mean[2] * lost.mean[3]
    assert v_before > 2.5  # not damped in the frame it was missed: it was tracked before that prediction
    tracker.update(obb([[127, 100]], angle=0.2))
    assert lost.mean[5] == pytest.approx(v_before * (1 - 0.8 * area / (area + 1.0)), rel=1e-9)
    tracked = next(t for t in tracker.active_tracks if t.id != lost.id)
    assert tracked.mean[5] > 2.5


def test_plot_results_draws_oriented_tracks():
    tracker = make(coast_frames=1)
    for f in range(6):
        out = tracker.update(obb([[200 + f, 200], [400, 300]], size=(60, 20), angle=[0.5, -0.5]))
    out = tracker.update(obb([[206, 200]], size=(60, 20), angle=0.5))  # the second target coasts
    assert sorted(out[:, 8].tolist()) == [-1, 0]
    img = tracker.plot_results(np.zeros((512, 640, 3), np.uint8), show_trajectories=False)
    assert img[290:310, 390:410].any() and img[190:210, 195:215].any()


# ----------------------------------------------------------------------------------------------------------------
# 4. Parity with Ultralytics AKKF on OBB results
# ----------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("settings", [{}, {"lost_cascade": True, "tfps": False, "coast_frames": 3}],
                         ids=["defaults", "cascade-tfps-off-coast-3"])
@pytest.mark.parametrize("seed", [0, 2])
def test_boxmot_akkf_obb_tracks_equal_ultralytics_akkf_obb(seed, settings):
    """Same detections (rotated, constant angle per target) through both hosts' ``akkf``: same rows frame by frame.

    Both use their stock rotated-box IoU for OBB (Ultralytics' probiou, BoxMOT's exact rotated IoU: the scene keeps
    matches clear of their thresholds) and the same AKKF filter on centre and size. With a constant angle both carry
    the detection's angle exactly (Ultralytics as a track attribute, BoxMOT in its angle state). Boxes are given with
    ``w >= h``: Ultralytics turns a ``h > w`` box into its ``(h, w, angle + pi/2)`` form, BoxMOT keeps the detector's.

    The two similarities differ (probiou is a Gaussian overlap, not an IoU), so a pair whose cost falls between them
    around a threshold is matched on one side only: seed 1 with ``lost_cascade`` has a tracked track and a lost one
    near the same box, at cost 0.786 (Ultralytics) and 0.858 (BoxMOT) against ``match_thresh`` 0.8, and the hosts
    continue different tracks from frame 7 (checked by hand when this test was written; not a filter difference).
    """
    pytest.importorskip("ultralytics")
    from ultralytics.engine.results import OBB

    from akkf_plugin.runner import build_tracker

    rng = np.random.default_rng(seed)
    frames = scene(seed, n=8, frames=40, long_side_first=True)
    for dets in frames:  # first-stage scores only (no low-score stage): probiou and IoU differ most at low IoU
        dets[:, 5] = rng.uniform(0.6, 0.95, len(dets))
    ultralytics = build_tracker("akkf.yaml", gmc_method="none", **settings)
    boxmot = make(**settings)
    rows = 0
    for k, dets in enumerate(frames):
        ul_out = ultralytics.update(OBB(dets.astype(np.float32), (512, 640)), None)
        a, b = by_id(ul_out, id_offset=1), by_id(boxmot.update(dets))
        assert a.shape == b.shape, f"frame {k + 1}: {len(a)} Ultralytics rows, {len(b)} BoxMOT rows"
        np.testing.assert_array_equal(a[:, 5:], np.float32(b[:, 5:]), err_msg=f"frame {k + 1}")
        np.testing.assert_allclose(a[:, :4], b[:, :4], atol=1e-3, err_msg=f"frame {k + 1}")
        np.testing.assert_allclose(a[:, 4], b[:, 4], atol=1e-5, err_msg=f"frame {k + 1}")
        rows += len(b)
    assert rows > 150


# ----------------------------------------------------------------------------------------------------------------
# 5. The real entry points
# ----------------------------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_create_tracker_obb_in_a_fresh_interpreter(tmp_path):
    """The start-up hook registers akkf with both geometries; OrientedBoxes in, OBB Tracks out, IDs kept."""
    code = """
        import sys
        assert "akkf_plugin" not in sys.modules
        import torch
        from boxmot.structures import Detections, OrientedBoxes
        from boxmot.trackers import TrackerSpec, create_tracker
        tracker = create_tracker(TrackerSpec("akkf", geometry="obb", options=(("use_cmc", False),)))
        for f in range(4):
            dets = Detections(geometry=OrientedBoxes(torch.tensor([[50.0 + f, 60.0, 30.0, 10.0, 0.7]])),
                              scores=torch.tensor([0.9]), class_ids=torch.tensor([2]), sample_id=f"s{f}")
            out = tracker.update(dets)
        print(type(tracker.kalman_filter).__name__, out.is_obb, out.track_ids.tolist(),
              [round(v, 3) for v in out.to_obb_rows()[0, :5].tolist()])
    """
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=tmp_path, env=ENV,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[:3] == ["BoxMOTAKKFOBBFilter", "True", "[0]"]
    box = json.loads("".join(result.stdout.split()[3:]))
    np.testing.assert_allclose(box, [53.0, 60.0, 30.0, 10.0, 0.7], atol=0.3)  # the last detection, filtered


def hot_obb_detector(path: Path) -> Path:
    """An Ultralytics OBB model built without downloads, its class biases raised so that it detects (the same
    oriented boxes in every blank frame); saved as a ``.pt`` artifact for BoxMOT's Ultralytics detector backend."""
    from ultralytics import YOLO

    model = YOLO("yolo26n-obb.yaml")
    head = model.model.model[-1]
    for name in ("cv3", "one2one_cv3"):
        for branch in getattr(head, name, []):
            branch[-1].bias.data.fill_(4.0)
    model.save(path)
    return path


@pytest.mark.slow
def test_boxmot_track_cli_with_an_obb_detector_and_akkf(tmp_path):
    """``boxmot track --tracker akkf --geometry obb`` end to end: an Ultralytics OBB model (built without downloads,
    with raised class biases so that it detects the same oriented boxes in every frame), BoxMOT's detector backend,
    our tracker, BoxMOT's JSON Lines sink: every frame's detections become OBB tracks with stable IDs."""
    boxmot = shutil.which("boxmot", path=str(Path(sys.executable).parent)) or shutil.which("boxmot")
    if boxmot is None:
        pytest.skip("the boxmot console script is not installed")
    pytest.importorskip("ultralytics")
    import cv2

    hot_obb_detector(tmp_path / "hot-obb.pt")
    (tmp_path / "frames").mkdir()
    for f in range(3):
        cv2.imwrite(str(tmp_path / "frames" / f"{f:06d}.png"), np.zeros((128, 160, 3), np.uint8))
    run = subprocess.run(
        [boxmot, "track", "--tracker", "akkf", "--geometry", "obb", "--detector", "hot-obb.pt", "--source", "frames",
         "--conf", "0.5", "--imgsz", "128", "--device", "cpu", "--save-json", "--project", "runs"],
        cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    frames = [json.loads(line) for line in (tmp_path / "runs" / "exp" / "tracks.jsonl").read_text().splitlines()]
    assert len(frames) == 3
    first = {t["detection_index"]: t for t in frames[0]["tracks"]}
    assert len(first) > 3 and {t["geometry_mode"] for t in first.values()} == {"obb"}
    assert all(len(t["geometry"]) == 5 for t in first.values())
    assert len({t["track_id"] for t in first.values()}) == len(first)
    for frame in frames[1:]:  # the same detections every frame: the same tracks, IDs and oriented boxes
        later = {t["detection_index"]: t for t in frame["tracks"]}
        assert {k: t["track_id"] for k, t in later.items()} == {k: t["track_id"] for k, t in first.items()}
        for k, t in later.items():
            np.testing.assert_allclose(t["geometry"], first[k]["geometry"], atol=1e-3)


def test_detections_with_oriented_boxes_give_oriented_tracks():
    tracker = make()
    for f in range(3):
        dets = Detections(geometry=OrientedBoxes(torch.tensor([[50.0 + f, 60.0, 30.0, 10.0, 0.7]])),
                          scores=torch.tensor([0.9]), class_ids=torch.tensor([2]), sample_id=f"s{f}")
        out = tracker.update(dets)
    assert isinstance(out, Tracks) and out.is_obb and out.class_ids.tolist() == [2]
    np.testing.assert_allclose(out.geometry.values.numpy()[0], [52.0, 60.0, 30.0, 10.0, 0.7], atol=0.3)
