"""The shipped association and AAMD options, checked by behaviour on both integrations (Ultralytics and BoxMOT).

The parity tests cannot see a mistake in the shared modules (both sides import them), so these tests script
lifecycles whose outcome is derived by hand:

- ``pool_cost``: a tracked track uses ``iou_buffer``, a lost one ``iou_buffer_lost``; a 30x24 px target whose
  detection jumps 50 px is within reach of the lost buffer (1.0: boxes 90 px wide overlap by 40 px) and not of the
  tracked one (0.3: boxes 48 px wide do not overlap);
- ``aamd_mode: unobserved``: damping applies only to the prediction of tracks that missed the previous frame, so a
  track that is always observed moves exactly as with AAMD off, and the first damped step is the second coasted one.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import box, boxmot_tracker, frames_from

from akkf_plugin.association import buffered_iou, pool_cost
from akkf_plugin.runner import run_tracker

BUFFERS = dict(match_metric="iou", iou_buffer=0.3, iou_buffer_lost=1.0)
W, H = 30.0, 24.0
JUMP = 50.0  # px: within reach of buffer 1.0 (3 * 30 = 90 px > 50), not of buffer 0.3 (1.6 * 30 = 48 px < 50)


# ------------------------------------------------------------------------------------------------------------------
# pool_cost, directly: hand-computed values
# ------------------------------------------------------------------------------------------------------------------
def fake_track(state, cov_scale=1.0):
    return SimpleNamespace(state=state, covariance=np.eye(8) * cov_scale)


def test_pool_cost_uses_the_lost_buffer_for_lost_tracks_only():
    tracks = [fake_track("tracked"), fake_track("lost"), fake_track("removed")]
    t_xywh = np.array([[5.0, 5.0, 10.0, 10.0]] * 3)  # [0, 0, 10, 10]
    d_xywh = np.array([[20.0, 5.0, 10.0, 10.0]])  # [15, 0, 25, 10]: a 5 px gap
    cost = pool_cost(tracks, t_xywh, d_xywh, "iou", 0.3, 1.0, 1.0, "tracked")
    # b = 0.3: [-3, -3, 13, 13] vs [12, -3, 28, 13]: 1 x 16 = 16 px^2 of 256 + 256 - 16
    assert cost[0, 0] == pytest.approx(1 - 16 / 496)
    # b = 1.0: [-10, -10, 20, 20] vs [5, -10, 35, 20]: 15 x 30 = 450 of 900 + 900 - 450
    assert cost[1, 0] == pytest.approx(1 - 450 / 1350)
    assert cost[2, 0] == pytest.approx(1 - 450 / 1350)  # every state other than tracked_state is being recovered
    # zero buffers: plain IoU, no overlap at all
    np.testing.assert_array_equal(pool_cost(tracks, t_xywh, d_xywh, "iou", 0.0, 0.0, 1.0, "tracked"), 1.0)


def test_pool_cost_buffers_are_independent():
    tracks = [fake_track(1), fake_track(2)]
    t_xywh = np.array([[0.0, 0.0, 10.0, 10.0], [0.0, 0.0, 10.0, 10.0]])
    d_xywh = np.array([[14.0, 0.0, 10.0, 10.0]])
    only_tracked = pool_cost(tracks, t_xywh, d_xywh, "iou", 0.5, 0.0, 1.0, 1)
    only_lost = pool_cost(tracks, t_xywh, d_xywh, "iou", 0.0, 0.5, 1.0, 1)
    expected = 1 - buffered_iou(t_xywh[:1], d_xywh, 0.5)[0, 0]
    assert 0 < expected < 1
    np.testing.assert_allclose(only_tracked[:, 0], [expected, 1.0])
    np.testing.assert_allclose(only_lost[:, 0], [1.0, expected])


def test_pool_cost_mahalanobis_reads_each_tracks_covariance():
    tracks = [fake_track("tracked", 1.0), fake_track("tracked", 4.0)]
    t_xywh = np.array([[0.0, 0.0, 20.0, 20.0]] * 2)
    d_xywh = np.array([[3.0, 0.0, 20.0, 20.0]])
    cost = pool_cost(tracks, t_xywh, d_xywh, "maha", 0.0, 0.0, 100.0, "tracked")
    # S_xx = P_xx + (20 / 20)^2: 2 and 5; d^2 = 9 / S_xx; over the gate 100; below the IoU cost 1 - 340/460
    np.testing.assert_allclose(cost[:, 0], [9 / 2 / 100, 9 / 5 / 100])


# ------------------------------------------------------------------------------------------------------------------
# the same rules through both trackers
# ------------------------------------------------------------------------------------------------------------------
def ultralytics_side(**settings):
    from akkf_plugin.runner import build_tracker

    tracker = build_tracker("akkf.yaml", gmc_method="none", **settings)
    return lambda frames: [o.astype(np.float64) for o in run_tracker(tracker, frames)], 1


def boxmot_side(**settings):
    tracker = boxmot_tracker(**settings)
    return lambda frames: [np.asarray(tracker.update(f.astype(np.float64)), np.float64) for f in frames], 0


SIDES = {"ultralytics": ultralytics_side, "boxmot": boxmot_side}


def still_target(n, jump_at=None, missed=()):
    """A still 30x24 px target at (200, 200), score 0.9; from frame ``jump_at`` on it is 50 px to the right."""
    rows = []
    for k in range(n):
        x = 200.0 + (JUMP if jump_at is not None and k >= jump_at else 0.0)
        rows.append([] if k in missed else [box(x, 200.0, W, H)])
    return frames_from(rows)


@pytest.mark.parametrize("side", SIDES)
def test_lost_track_is_recovered_with_the_lost_buffer(side):
    """Missed in frame 6, the detection 50 px away in frame 7: the lost buffer re-finds the same track."""
    run, first_id = SIDES[side](**BUFFERS, coast_frames=1)
    outs = run(still_target(10, jump_at=6, missed={5}))
    assert [o[:, 4].tolist() for o in outs[:5]] == [[first_id]] * 5
    assert outs[5][:, [4, 7]].tolist() == [[first_id, -1]]  # coasted through the miss
    assert outs[6][:, [4, 7]].tolist() == [[first_id, 0]]  # re-found on the far detection, not a new track
    np.testing.assert_allclose(outs[6][0, [0, 2]], [200 + JUMP - W / 2, 200 + JUMP + W / 2], atol=JUMP / 2)


@pytest.mark.parametrize("side", SIDES)
def test_tracked_track_does_not_reach_with_the_lost_buffer(side):
    """No miss, the detection jumps 50 px in frame 6: beyond the tracked buffer, so the track coasts instead."""
    run, first_id = SIDES[side](**BUFFERS, coast_frames=1)
    outs = run(still_target(8, jump_at=5))
    assert outs[5][:, [4, 7]].tolist() == [[first_id, -1]]  # not matched: output as coasted at its old place
    np.testing.assert_allclose(outs[5][0, :4], [200 - W / 2, 200 - H / 2, 200 + W / 2, 200 + H / 2], atol=0.5)
    # next frame, lost, the lost buffer reaches the jumped detection: the same track again
    assert outs[6][:, [4, 7]].tolist() == [[first_id, 0]]


@pytest.mark.parametrize("side", SIDES)
def test_with_zero_lost_buffer_the_jump_is_a_new_track(side):
    """The contrast case: with both buffers at 0.3 the lost track is not re-found and a new identity appears."""
    run, first_id = SIDES[side](match_metric="iou", iou_buffer=0.3, iou_buffer_lost=0.3, coast_frames=1)
    outs = run(still_target(10, jump_at=6, missed={5}))
    ids_after = {i for o in outs[6:] for i in o[:, 4].tolist()}
    assert first_id not in ids_after and len(ids_after) == 1


def walking(n_seen, n_missed, vx=5.0):
    return frames_from([[box(100 + vx * k, 200, W, H)] for k in range(n_seen)] + [[]] * n_missed)


def centres_x(outs):
    return np.array([(o[0, 0] + o[0, 2]) / 2 for o in outs])


@pytest.mark.parametrize("side", SIDES)
def test_unobserved_aamd_damps_only_after_a_miss(side):
    alpha, beta = 0.5, 10.0
    frames = walking(10, 3)
    run_off, _ = SIDES[side](aamd=False, pavb=False, coast_frames=3, iou_buffer=0.0, iou_buffer_lost=0.0)
    run_unobs, _ = SIDES[side](aamd=True, aamd_mode="unobserved", alpha=alpha, beta=beta, pavb=False,
                               coast_frames=3, iou_buffer=0.0, iou_buffer_lost=0.0)
    off, unobs = run_off(frames), run_unobs(frames)
    assert all(len(o) == 1 for o in unobs)  # ten observed frames, then three coasted ones
    # observed every frame, and the first prediction after the miss starts from an observed state: as AAMD off
    np.testing.assert_allclose(centres_x(unobs[:12]), centres_x(off[:12]), atol=1e-3)
    # second coasted step: the velocity was damped once, by 1 - alpha A / (A + beta), A = w h of the lost state
    x = centres_x(unobs)
    area = (unobs[11][0, 2] - unobs[11][0, 0]) * (unobs[11][0, 3] - unobs[11][0, 1])
    retention = 1 - alpha * area / (area + beta)
    step_undamped = x[11] - x[10]
    assert step_undamped > 3  # the filter learned the 5 px/frame motion
    assert x[12] - x[11] == pytest.approx(retention * step_undamped, abs=2e-3)
    assert centres_x(off)[12] - centres_x(off)[11] == pytest.approx(step_undamped, abs=2e-3)
