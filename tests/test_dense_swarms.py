"""Dense swarms (issue 10): the tracked-first cascade and the spacing-bounded lost buffer, on both integrations."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box, boxmot_tracker, frames_from

from akkf_plugin.association import cascade_assignment, dense_entries, linear_assignment, lost_buffers
from akkf_plugin.config import AKKFConfig, ConfigError
from akkf_plugin.runner import run_tracker

W, H = 10.0, 8.0
CROSS = 20  # the frame at which the two targets pass through each other


def head_on_pass(n_frames: int = 40, miss: int = 3) -> tuple[list[np.ndarray], list[tuple]]:
    """Target A flies up, B down the same column, 2 px a frame, so they pass within one box width (here: through
    each other) at frame ``CROSS``; B is missed for ``miss`` frames during the pass and has a low score (0.6)."""
    frames, truth = [], []
    for f in range(1, n_frames + 1):
        a, b = (200.0, 200.0 - 2 * (f - CROSS)), (200.0, 200.0 + 2 * (f - CROSS))
        rows = [box(*a, W, H, 1.0)]
        if not CROSS - 1 <= f < CROSS - 1 + miss:
            rows.append(box(*b, W, H, 0.6))
        frames.append(rows)
        truth.append((a, b))
    return frames_from(frames), truth


def ids_at(outputs: list[np.ndarray], truth: list[tuple], frame: int) -> tuple:
    """Track IDs output nearest to A's and B's true centres at a 1-based frame (None: no track within 3 px)."""
    out = outputs[frame - 1]
    centres = (out[:, :2] + out[:, 2:4]) / 2
    ids = []
    for c in truth[frame - 1]:
        d = np.linalg.norm(centres - c, axis=1) if len(out) else np.array([np.inf])
        ids.append(int(out[d.argmin(), 4]) if d.min() < 3 else None)
    return tuple(ids)


def run_ultralytics(make_tracker, frames, **overrides):
    return list(run_tracker(make_tracker("akkf.yaml", **overrides), frames))


def run_boxmot(frames, **options):
    tracker = boxmot_tracker(**options)
    return [tracker.update(f.astype(np.float64)) for f in frames]


# the shipped defaults before 2026-12-18 (docs/defaults.md of 2026-12-15): a full lost buffer, no spacing bound
PREVIOUS = {"alpha": 0.0162, "beta": 28.7279, "gamma": 1.043, "kappa": 5.5657, "eps": 0.9887, "size_noise": 0.05,
            "aamd_mode": "always", "dmne": True, "iou_buffer": 0.3187, "iou_buffer_lost": 1.0094, "gate_thresh": 1.7163,
            "lost_buffer_reach": 0.0, "coast_frames": 2, "coast_min_hit_rate": 0.0}


@pytest.mark.parametrize("side", ["ultralytics", "boxmot"])
def test_dense_association_keeps_identities_through_a_pass_that_the_previous_config_swaps(make_tracker, side):
    frames, truth = head_on_pass()
    run = (lambda **o: run_ultralytics(make_tracker, frames, **o)) if side == "ultralytics" else (
        lambda **o: run_boxmot(frames, **o))
    previous, cascade, shipped = run(**PREVIOUS), run(**PREVIOUS, lost_cascade=True), run()
    before = ids_at(previous, truth, 10)
    assert None not in before and before == ids_at(cascade, truth, 10) and before == ids_at(shipped, truth, 10)
    # previously: lost B, with its large recovery buffer, takes A's detection during the pass; A continues under B's ID
    assert ids_at(previous, truth, 30)[0] == before[1]
    # tracked-first: A keeps its detection, B is recovered on its own when it reappears
    assert ids_at(cascade, truth, 30) == before
    assert ids_at(cascade, truth, 40) == before
    # the shipped config bounds B's lost buffer by its spacing to A (lost_buffer_reach): no swap, A keeps its ID; B,
    # whose bounded buffer misses its own reappearance too, restarts under a new ID (the cascade recovers it)
    for frame in (30, 40):
        a_id, b_id = ids_at(shipped, truth, frame)
        assert a_id == before[0] and b_id not in before


@pytest.mark.parametrize("options", [{}, {"lost_cascade": True, "lost_buffer_reach": 1.0}], ids=["shipped", "cascade"])
@pytest.mark.parametrize("side", ["ultralytics", "boxmot"])
def test_lone_lost_target_is_recovered_after_five_missed_frames(make_tracker, side, options):
    """Far from every other track, the new association keeps the full lost buffer and re-finds the target."""
    rows = []
    for f in range(30):
        lone = box(100.0 + 2 * f, 100.0, W, H, 0.9)
        far = box(500.0, 400.0 - f, W, H, 0.9)
        rows.append([far] if 10 <= f < 15 else [lone, far])  # the lone target is missed for 5 frames
    frames = frames_from(rows)
    out = run_ultralytics(make_tracker, frames, **options) if side == "ultralytics" else run_boxmot(frames, **options)

    def lone_id(k):
        o = out[k]
        near = o[np.abs((o[:, 0] + o[:, 2]) / 2 - (100 + 2 * k)) < 3]
        return int(near[0, 4]) if len(near) else None

    assert lone_id(9) is not None
    assert lone_id(15) == lone_id(9) and lone_id(29) == lone_id(9)


def test_cascade_gives_the_tracked_track_its_detection_first():
    """Joint assignment gives detection 0 to the lost track (0.1 + 0.5 < 0.4 + 0.7); the cascade matches tracked
    row 0 first (its cheapest, detection 0) and recovers lost row 1 on what is left."""
    cost = np.array([[0.4, 0.5], [0.1, 0.7]])
    lost = np.array([False, True])
    joint, _, _ = linear_assignment(cost, 0.8)
    np.testing.assert_array_equal(joint, [[0, 1], [1, 0]])
    matches, u_rows, u_cols = cascade_assignment(2, 2, *dense_entries(cost), lost, 0.8)
    np.testing.assert_array_equal(matches, [[0, 0], [1, 1]])
    assert len(u_rows) == 0 and len(u_cols) == 0
    # a lost track whose only candidate the tracked track took stays unmatched
    matches, u_rows, u_cols = cascade_assignment(2, 2, *dense_entries(np.array([[0.2, 1.0], [0.1, 1.0]])), lost, 0.8)
    np.testing.assert_array_equal(matches, [[0, 0]])
    np.testing.assert_array_equal(u_rows, [1])
    np.testing.assert_array_equal(u_cols, [1])


def test_lost_buffer_is_bounded_by_the_spacing_to_the_nearest_track():
    # three 10x10 tracks; track 1 (lost) is 30 px from track 0 and 100 px from track 2
    xywh = np.array([[0.0, 0.0, 10, 10], [30.0, 0.0, 10, 10], [130.0, 0.0, 10, 10]])
    lost = np.array([False, True, False])
    np.testing.assert_allclose(lost_buffers(xywh, lost, 0.3, 1.0, 0.0), [0.3, 1.0, 0.3])  # off: as today
    # reach 0.5: (0.5 * 30 / 10 - 1) / 2 = 0.25, below the tracked buffer 0.3, so 0.3
    np.testing.assert_allclose(lost_buffers(xywh, lost, 0.3, 1.0, 0.5), [0.3, 0.3, 0.3])
    # reach 1: (30 / 10 - 1) / 2 = 1.0; reach 0.8: (2.4 - 1) / 2 = 0.7
    np.testing.assert_allclose(lost_buffers(xywh, lost, 0.3, 1.0, 0.8), [0.3, 0.7, 0.3])
    np.testing.assert_allclose(lost_buffers(xywh, lost, 0.3, 1.0, 2.0), [0.3, 1.0, 0.3])  # never above the key
    # a lost track alone keeps its full buffer
    np.testing.assert_allclose(lost_buffers(xywh[1:2], lost[1:2], 0.3, 1.0, 0.5), [1.0])


@pytest.mark.parametrize(("key", "value", "allowed"), [
    ("lost_buffer_reach", -0.5, r"\[0, inf\)"),
    ("lost_cascade", "yes", "bool"),
    ("gating_min_pairs", -1, r"\[0, inf\)"),
    ("gating_min_pairs", 2.5, "int"),
    ("coast_min_hit_rate", -0.1, r"\[0, 1\]"),
    ("coast_min_hit_rate", 1.5, r"\[0, 1\]"),
])
def test_new_association_keys_are_validated(key, value, allowed):
    with pytest.raises(ConfigError, match=rf"key '{key}'.*allowed: .*{allowed}"):
        AKKFConfig(**{key: value})


@pytest.mark.parametrize("options", [{"lost_buffer_reach": -1.0}, {"lost_cascade": 3}, {"gating_min_pairs": -5},
                                     {"coast_min_hit_rate": 2.0}])
def test_new_keys_are_validated_on_the_boxmot_side(options):
    with pytest.raises(ConfigError, match=next(iter(options))):
        boxmot_tracker(**options)


@pytest.mark.parametrize("side", ["ultralytics", "boxmot"])
def test_size_noise_steadies_the_output_box_of_a_jittering_detection(make_tracker, side):
    """A 10 x 8 px target moving 1 px a frame whose detected size jitters by 15 %: with the size's measurement noise
    at 0.2 the output sizes stay nearer the true size than with BoT-SORT's 0.05, and the centres hardly move (their
    noise is still BoT-SORT's; it scales with the estimated size, which differs a little)."""
    rng = np.random.default_rng(3)
    jitter = 1 + 0.15 * rng.standard_normal((60, 2))
    frames = frames_from([[box(100.0 + f, 120.0, W * jw, H * jh)] for f, (jw, jh) in enumerate(jitter)])
    run = (lambda **o: run_ultralytics(make_tracker, frames, **o)) if side == "ultralytics" else (
        lambda **o: run_boxmot(frames, **o))

    def sizes_and_centres(outputs):
        rows = np.array([out[0, :4] for out in outputs[10:]])  # past the start-up
        return rows[:, 2:] - rows[:, :2], (rows[:, :2] + rows[:, 2:]) / 2

    (wh_bot, c_bot), (wh_new, c_new) = (sizes_and_centres(run(size_noise=v)) for v in (0.05, 0.2))
    err_bot, err_new = np.abs(wh_bot - [W, H]).mean(), np.abs(wh_new - [W, H]).mean()
    assert err_new < 0.7 * err_bot  # 0.54 here
    np.testing.assert_allclose(c_new, c_bot, atol=0.05)


def test_nearest_other_track_by_tree_equals_the_dense_distances(monkeypatch):
    """Swarm scale: the k-d tree gives every lost track the same nearest-neighbour distance as the dense matrix, also
    where two tracks sit at the same centre (distance 0) and for a track that is its pool's only other point."""
    from akkf_plugin import association

    rng = np.random.default_rng(5)
    centres = rng.uniform(0, 2000, (3000, 2))
    centres[10] = centres[11]  # a duplicate pair
    idx = np.sort(rng.choice(3000, 800, replace=False))
    idx = np.union1d(idx, [10, 11])
    tree = association.nearest_other(centres, idx)
    monkeypatch.setattr(association, "NEAREST_TREE_MIN_PAIRS", 10**12)
    dense = association.nearest_other(centres, idx)
    np.testing.assert_allclose(tree, dense, rtol=1e-12, atol=0)
    assert tree[np.searchsorted(idx, 10)] == 0.0
    two = np.array([[0.0, 0.0], [3.0, 4.0]])
    monkeypatch.setattr(association, "NEAREST_TREE_MIN_PAIRS", 0)
    np.testing.assert_array_equal(association.nearest_other(two, np.array([0, 1])), [5.0, 5.0])


def test_nearest_other_dense_is_the_euclidean_norm_bit_for_bit():
    """Small pools: the distance to the nearest other centre is ``np.linalg.norm``'s to the last bit; x and y count
    alike (a neighbour 3 px away on x and one 2 px away on y: the latter), and a point is never its own neighbour."""
    from akkf_plugin.association import nearest_other

    rng = np.random.default_rng(6)
    centres = np.c_[rng.uniform(0, 400, 40), rng.uniform(0, 40, 40)]  # spread on x, dense on y
    idx = np.array([0, 3, 17, 39])
    full = np.linalg.norm(centres[idx, None] - centres[None], axis=2)
    full[np.arange(4), idx] = np.inf
    np.testing.assert_array_equal(nearest_other(centres, idx), full.min(axis=1))
    pts = np.array([[10.0, 10.0], [13.0, 10.0], [10.0, 12.0], [30.0, 30.0]])
    np.testing.assert_array_equal(nearest_other(pts, np.array([0, 1, 3])), [2.0, 3.0, np.sqrt(17.0**2 + 20.0**2)])


def flicker_and_steady(n_frames: int = 40) -> list[np.ndarray]:
    """A steady target S, detected every frame but frames 21-24 (1-based), and a static clutter spot C far from it,
    detected in frames 1-2 and then in every fourth frame (hit rate about 0.3)."""
    rows = []
    for f in range(1, n_frames + 1):
        r = [] if 21 <= f <= 24 else [box(100.0 + 2 * f, 100.0, W, H, 0.9)]
        if f <= 2 or f % 4 == 0:
            r.append(box(500.0, 400.0, W, H, 0.9))
        rows.append(r)
    return frames_from(rows)


def rows_near(out: np.ndarray, x: float) -> np.ndarray:
    """The output rows whose centre lies within 10 px of ``x`` horizontally."""
    return out[np.abs((out[:, 0] + out[:, 2]) / 2 - x) < 10]


def coasted_at(outputs: list[np.ndarray], x, frames) -> list[bool]:
    """Whether the rows near ``x(frame)`` exist and are all coasted (detection index -1), at each 1-based frame."""
    hits = []
    for f in frames:
        near = rows_near(outputs[f - 1], x(f))
        hits.append(bool(len(near)) and bool((near[:, 7] == -1).all()))
    return hits


@pytest.mark.parametrize("side", ["ultralytics", "boxmot"])
def test_coasting_by_hit_rate_carries_the_steady_target_and_not_the_flickering_clutter(make_tracker, side):
    """Issue 10: ``coast_min_hit_rate`` 0.5 coasts the steady target through its first missed frames as before, and no
    longer the clutter spot through its gaps (it is still output on the frames it is detected)."""
    frames = flicker_and_steady()
    run = (lambda **o: run_ultralytics(make_tracker, frames, **o)) if side == "ultralytics" else (
        lambda **o: run_boxmot(frames, **o))
    every, gated = run(coast_frames=3, coast_min_hit_rate=0.0), run(coast_frames=3, coast_min_hit_rate=0.5)
    steady = lambda f: 100.0 + 2 * f  # noqa: E731
    clutter = lambda f: 500.0  # noqa: E731
    assert coasted_at(every, steady, (21, 22, 23)) == [True] * 3 == coasted_at(gated, steady, (21, 22, 23))
    assert coasted_at(every, steady, (24,)) == [False] == coasted_at(gated, steady, (24,))  # beyond coast_frames
    gaps = [f for f in range(10, 40) if f % 4]
    assert all(coasted_at(every, clutter, gaps))
    assert not any(coasted_at(gated, clutter, gaps))
    detected = [f for f in range(10, 40) if f % 4 == 0]
    for out in (every, gated):  # the clutter's detected frames: output, not coasted, under one ID
        rows = [rows_near(out[f - 1], clutter(f)) for f in detected]
        assert all(len(r) == 1 and r[0, 7] >= 0 for r in rows)
        assert len({int(r[0, 4]) for r in rows}) == 1


def test_hit_rate_counts_each_associated_frame_once():
    """A lost track's hit count: the frames of each run of associations (``tracklet_len + 1``, as both libraries count
    updates since the last (re-)activation), each run counted once, whatever the number of calls in a frame."""
    from types import SimpleNamespace

    from akkf_plugin.pipeline import hit_rate, select_output_tracks

    lost_state = "lost"
    t = SimpleNamespace(is_activated=True, start_frame=1, end_frame=1, state="tracked", tracklet_len=0)
    for frame in range(1, 11):  # born in frame 1, associated in frames 1-4 and 9, lost otherwise
        if frame <= 4 or frame == 9:
            t.tracklet_len = 0 if frame == 1 or t.state == lost_state else t.tracklet_len + 1  # (re-)activation: 0
            t.end_frame, t.state = frame, "tracked"
        else:
            t.state = lost_state
        tracked, lost = ([t], []) if t.state == "tracked" else ([], [t])
        for _ in range(2):  # e.g. output and display in the same frame
            shown, coasted = select_output_tracks(tracked, lost, frame, tfps=True, coast_frames=3,
                                                  lost_state=lost_state, coast_min_hit_rate=0.5)
        if frame in (5, 6):  # 4 hits in 5 and 6 frames: coasted
            assert coasted == [t] and hit_rate(t, frame) == 4 / frame
        if frame == 7:  # 4 of 7 frames (0.57), 3 missed frames: coasts at 0.5, not at 0.6
            assert coasted == [t]
            assert select_output_tracks(tracked, lost, frame, tfps=True, coast_frames=3, lost_state=lost_state,
                                        coast_min_hit_rate=0.6) == ([], [])
        if frame == 8:  # 4 missed frames exceed coast_frames
            assert coasted == []
        if frame == 9:
            assert shown == [t] and coasted == []
        if frame == 10:  # 5 hits in 10 frames, one missed frame: coasts at exactly the rate
            assert coasted == [t] and hit_rate(t, frame) == 0.5
    assert (t.akkf_hits_before, t.akkf_run) == (4, 1)
    # with the key at 0 nothing is counted: today's behaviour and cost
    u = SimpleNamespace(is_activated=True, start_frame=1, end_frame=1, state=lost_state, tracklet_len=3)
    assert select_output_tracks([], [u], 2, tfps=True, coast_frames=2, lost_state=lost_state) == ([], [u])
    assert not hasattr(u, "akkf_run")
