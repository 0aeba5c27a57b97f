"""Edge cases of the filter, the output decision and the two integrations that the larger tests do not pin down."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import boxmot_tracker

from akkf_plugin.association import dense_entries


def centre_rows(centres, size=(20.0, 30.0), conf=0.9) -> np.ndarray:
    """(N, 6) detection rows of ``size`` (w, h) boxes at ``centres``."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    half = np.asarray(size) / 2
    return np.column_stack([c - half, c + half, np.full(len(c), conf), np.zeros(len(c))])


def test_dense_entries_are_the_pairs_strictly_below_1_row_major():
    cost = np.array([[0.5, 1.0, 0.999], [1.0, 0.0, 1.5]])
    rows, cols, values = dense_entries(cost)
    assert list(zip(rows.tolist(), cols.tolist(), strict=True)) == [(0, 0), (0, 2), (1, 1)]
    np.testing.assert_array_equal(values, [0.5, 0.999, 0.0])


def test_pair_iou_is_boxmot_iou_batch_of_each_pair():
    pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
    from boxmot.trackers.common.association.iou import AssociationFunction

    from akkf_plugin.integrations.boxmot_tracker import _pair_iou

    a = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 0.6, 0.6], [5, 5, 9, 8]], dtype=np.float64)
    b = np.array([[5, 5, 15, 15], [20, 0, 30, 10], [0, 20, 10, 30], [0.3, 0.3, 0.9, 0.9], [5, 5, 9, 8]],
                 dtype=np.float64)  # overlapping, apart on x, apart on y, sub-pixel overlap, identical
    want = np.diag(AssociationFunction.iou_batch(a, b))
    np.testing.assert_array_equal(_pair_iou(a, b), want)
    np.testing.assert_allclose(want, [25 / 175, 0, 0, 0.09 / 0.63, 1])


def test_boxmot_display_draws_the_output_tracks_with_boxmot_s_labels():
    """Shown tracks get BoxMOT's own label for a confirmed track; show_kf_preds is BoxMOT's own view, lost included."""
    from boxmot.trackers.box.botsort.tracker import BotSort

    tracker = boxmot_tracker("akkf", coast_frames=0)
    start = np.array([[100.0, 100.0], [300.0, 120.0]])
    for f in range(6):
        tracker.update(centre_rows(start + 2.0 * f), np.zeros((512, 640, 3), np.uint8))
    tracker.update(centre_rows(start[:1] + 12.0), np.zeros((512, 640, 3), np.uint8))  # the second target is lost
    drawn = [(t.id, state, style) for t, state, style in tracker.iter_tracks_for_display()]
    own = [(t.id, state, style) for t, state, style in BotSort.iter_tracks_for_display(tracker)]
    assert drawn == own == [(0, "confirmed", "solid")]
    with_preds = [(t.id, s, style) for t, s, style in tracker.iter_tracks_for_display(show_kf_preds=True)]
    own_preds = [(t.id, s, style) for t, s, style in BotSort.iter_tracks_for_display(tracker, show_kf_preds=True)]
    assert with_preds == own_preds and (1, "predicted", "dashed") in with_preds


def test_hit_rate_adds_every_earlier_run_of_associations():
    """Three runs of associations (frames 1-3, 6-7, 10), each counted once: 3 + 2 + 1 hits in 12 frames."""
    from types import SimpleNamespace

    from akkf_plugin.pipeline import hit_rate

    t = SimpleNamespace(start_frame=1, end_frame=-1, tracklet_len=0)
    rates = {}
    for frame in range(1, 13):
        if frame in (1, 2, 3, 6, 7, 10):
            t.tracklet_len = 0 if t.end_frame != frame - 1 else t.tracklet_len + 1  # (re-)activation: 0
            t.end_frame = frame
        else:
            rates[frame] = hit_rate(t, frame)
    assert rates[4] == 3 / 4 and rates[8] == 5 / 8 and rates[12] == 6 / 12
    assert (t.akkf_hits_before, t.akkf_run) == (5, 1)
