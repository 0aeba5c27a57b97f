"""Scripted frame-by-frame lifecycles: birth, confirmation, TFPS, miss, coasting, re-find, removal."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, frames_from
from ultralytics.trackers.bot_sort import BOTrack
from ultralytics.trackers.utils.kalman_filter import KalmanFilterXYWH

from akkf_plugin import AKKF, AKKFKalmanFilter
from akkf_plugin.runner import run_tracker, to_boxes

HOOKED = ["akkf.yaml", "botsort_tfps_coast.yaml", "bytetrack_tfps_coast.yaml"]


def walk(k, vx=3.0):
    """A 30x24 px target moving vx px/frame (large enough for plain IoU matching)."""
    return box(100 + vx * k, 200, 30, 24)


def scripted(pattern):
    """Frames from a string: '1' target detected, '0' missed; a one-frame clutter blob at frame 2."""
    rows = [[walk(k)] if c == "1" else [] for k, c in enumerate(pattern)]
    return frames_from(rows)


def ids(out):
    return out[:, 4].astype(int).tolist()


@pytest.mark.parametrize("name", HOOKED)
def test_tfps_hides_unconfirmed_births(make_tracker, name):
    tracker = make_tracker(name, tfps=True, coast_frames=0)
    first = tracker.update(to_boxes(frames_from([[walk(0)]])[0]))
    assert ids(first) == [1]  # Ultralytics confirms tracks born in frame 1
    outs = list(run_tracker(tracker, frames_from([[walk(1), box(400, 400, 10, 10)], [walk(2)], [walk(3)]])))
    assert ids(outs[0]) == [1]  # the one-frame blob (new track 2) is not output under TFPS
    assert ids(outs[1]) == [1]  # ... and is gone the next frame


@pytest.mark.parametrize("name", HOOKED)
def test_tfps_off_outputs_birth_frame(make_tracker, name):
    tracker = make_tracker(name, tfps=False, coast_frames=0)
    outs = list(run_tracker(tracker, frames_from([[walk(0)], [walk(1), box(400, 400, 10, 10)], [walk(2)]])))
    assert sorted(ids(outs[1])) == [1, 2]  # original BoT-SORT: born tracks shown in their birth frame
    assert ids(outs[2]) == [1]


@pytest.mark.parametrize("name", HOOKED)
def test_coasting_then_refind_same_id(make_tracker, name):
    tracker = make_tracker(name, coast_frames=2)
    outs = list(run_tracker(tracker, scripted("1111000111")))
    assert [ids(o) for o in outs[:4]] == [[1]] * 4
    # frames 5 and 6: coasted (det_idx = -1), frame 7: beyond coast_frames, not output
    assert ids(outs[4]) == [1] and outs[4][0, 7] == -1
    assert ids(outs[5]) == [1] and outs[5][0, 7] == -1
    assert len(outs[6]) == 0
    # re-found with the same ID, from a detection again
    assert ids(outs[7]) == [1] and outs[7][0, 7] == 0
    # coasted box is the prediction: it keeps moving along the track's velocity
    assert outs[4][0, 0] > outs[3][0, 0] and outs[5][0, 0] > outs[4][0, 0]


@pytest.mark.parametrize("name", HOOKED)
def test_coasting_off_and_removal(make_tracker, name):
    tracker = make_tracker(name, coast_frames=0, track_buffer=3)
    outs = list(run_tracker(tracker, scripted("11110000001")))
    assert all(len(o) == 0 for o in outs[4:10])
    assert not tracker.lost_stracks and tracker.removed_stracks  # removed after track_buffer missed frames
    assert len(outs[10]) == 0  # a new detection starts a new, not yet confirmed track (TFPS)
    later = tracker.update(to_boxes(frames_from([[walk(11)]])[0]))
    assert ids(later) == [2]


@pytest.mark.parametrize("name", HOOKED)
def test_a_coasted_prediction_of_no_size_is_not_output(make_tracker, name):
    """A target shrinking 10 px a frame, then missed: its predicted size goes below zero while it is coasted."""
    sides = [40, 40, 40, 30, 20, 10, 4]
    frames = frames_from([[box(100, 100, s, s)] for s in sides] + [[], []])
    outs = list(run_tracker(make_tracker(name, coast_frames=2), frames))
    assert all(len(o) == 1 for o in outs[1:7])  # tracked while detected
    assert all(len(o) == 0 or ((o[:, 2] > o[:, 0]) & (o[:, 3] > o[:, 1])).all() for o in outs)
    assert len(outs[7]) == 0 and len(outs[8]) == 0  # both coasted frames' boxes would have a negative size


def test_coasted_state_is_the_prediction_without_update(make_tracker):
    tracker = make_tracker("akkf.yaml", coast_frames=1)
    list(run_tracker(tracker, scripted("1111")))
    (track,) = tracker.tracked_stracks
    expected_mean, _ = tracker.kalman_filter.predict(track.mean.copy(), track.covariance.copy())
    out = tracker.update(to_boxes(np.zeros((0, 6), np.float32)))
    np.testing.assert_allclose(track.mean, expected_mean, rtol=1e-6)
    x1, y1, w, h = track.mean[0] - track.mean[2] / 2, track.mean[1] - track.mean[3] / 2, *track.mean[2:4]
    np.testing.assert_allclose(out[0, :4], [x1, y1, x1 + w, y1 + h], rtol=1e-5)


def test_akkf_filter_does_the_batched_prediction(make_tracker, monkeypatch):
    """Ultralytics' class-level BOTrack.shared_kalman must not be used by AKKF."""

    class Forbidden(KalmanFilterXYWH):
        def multi_predict(self, *a):
            raise AssertionError("stock shared_kalman used for prediction")

    monkeypatch.setattr(BOTrack, "shared_kalman", Forbidden())
    tracker = make_tracker("akkf.yaml", alpha=0.5, beta=1.0, aamd_mode="always", pavb=False, dmne=False)
    calls = []
    original = tracker.kalman_filter.multi_predict
    tracker.kalman_filter.multi_predict = lambda m, c, **kw: calls.append(len(m)) or original(m, c, **kw)
    outs = list(run_tracker(tracker, scripted("111111")))
    assert calls == [1, 1, 1, 1, 1]  # one batched call per frame after the first, with the one track
    assert isinstance(tracker.tracked_stracks[0].kalman_filter, AKKFKalmanFilter)
    assert ids(outs[-1]) == [1]
    # the damping is visible: with alpha=0.5 the estimated velocity lags the true 3 px/frame more than stock
    stock = make_tracker("botsort_tfps.yaml")
    monkeypatch.undo()
    list(run_tracker(stock, scripted("111111")))
    assert tracker.tracked_stracks[0].mean[4] < stock.tracked_stracks[0].mean[4]


def test_two_trackers_do_not_share_a_filter(make_tracker):
    a, b = (make_tracker("akkf.yaml", alpha=alpha, beta=1.0, aamd_mode="always") for alpha in (0.0, 0.9))
    assert a.kalman_filter is not b.kalman_filter
    assert (a.kalman_filter.alpha, b.kalman_filter.alpha) == (0.0, 0.9)
    list(run_tracker(a, scripted("11111")))
    list(run_tracker(b, scripted("11111")))
    assert a.tracked_stracks[0].kalman_filter is a.kalman_filter
    assert b.tracked_stracks[0].kalman_filter is b.kalman_filter
    assert a.tracked_stracks[0].mean[4] > b.tracked_stracks[0].mean[4]  # b damps, a does not
    assert isinstance(a, AKKF)


@pytest.mark.parametrize(
    "bad", [[np.nan, 200, 30, 24], [100, np.inf, 30, 24], [100, 200, -5, 24], [100, 200, 30, 0]]
)
def test_invalid_detections_never_reach_the_filter(make_tracker, bad):
    tracker = make_tracker("akkf.yaml")
    list(run_tracker(tracker, scripted("111")))
    xc, yc, w, h = bad
    rows = np.array([walk(3), [xc - w / 2, yc - h / 2, xc + w / 2, yc + h / 2, 0.95, 0]], np.float32)
    out = tracker.update(to_boxes(rows))
    assert ids(out) == [1] and out[0, 7] == 0
    for t in tracker.tracked_stracks + tracker.lost_stracks:
        assert np.all(np.isfinite(t.mean)) and np.all(np.isfinite(t.covariance)) and np.all(t.mean[2:4] > 0)
    assert len(tracker.tracked_stracks) == 1  # the bad row started no track


def test_nan_score_dropped(make_tracker):
    tracker = make_tracker("akkf.yaml")
    out = tracker.update(to_boxes(np.array([walk(0)[:4] + [np.nan, 0]], np.float32)))
    assert len(out) == 0 and not tracker.tracked_stracks


def test_wrong_shape_rejected():
    with pytest.raises(ValueError, match=r"shape \(N, 6\)"):
        to_boxes(np.zeros((3, 4)))


def test_reset_restarts_ids(make_tracker):
    tracker = make_tracker("akkf.yaml")
    list(run_tracker(tracker, scripted("111")))
    tracker.reset()
    assert ids(tracker.update(to_boxes(frames_from([[walk(0)]])[0]))) == [1]
