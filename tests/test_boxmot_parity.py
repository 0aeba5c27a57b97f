"""Same behaviour on both sides: BoxMOT ``akkf`` against Ultralytics ``akkf.yaml``, and against BoxMOT ``botsort``.

1. On identical detections with equivalent settings (docs/boxmot.md, "Equivalent settings"), the BoxMOT and the
   Ultralytics AKKF produce the same tracks frame by frame: same boxes (float32 round-off), same scores, classes and
   detection indices, same IDs up to the offset of the first ID (BoxMOT 0, Ultralytics 1).
2. With the AKKF terms and coasting off, BoxMOT ``akkf`` is BoxMOT ``botsort``: also with embeddings and CMC on,
   which shows those options keep BoxMOT's meaning.
3. The documented differences (score exactly at ``track_high_thresh``; invalid rows) are pinned, so a change in either
   library shows up here.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
pytest.importorskip("ultralytics", reason="the Ultralytics side is compared")
torch = pytest.importorskip("torch")
os.environ.setdefault("YOLO_OFFLINE", "1")

from boxmot.trackers.config import load_tracker_defaults  # noqa: E402
from conftest import boxmot_tracker, with_embeddings  # noqa: E402

from akkf_plugin.runner import build_tracker, run_tracker  # noqa: E402


def scene(seed: int, n: int = 12, frames: int = 60) -> list[np.ndarray]:
    """Seeded (N, 6) detections: moving, slowly growing targets; 10 % misses; scores across both association stages;
    one-frame false positives; crossing paths (targets are placed at random)."""
    rng = np.random.default_rng(seed)
    pos, vel = rng.uniform(50, 550, (n, 2)), rng.uniform(-3, 3, (n, 2))
    size = rng.uniform(6, 30, (n, 2))
    out = []
    for f in range(frames):
        rows = []
        for i in range(n):
            if rng.random() < 0.1:
                continue
            c, s = pos[i] + vel[i] * f, size[i] * (1 + 0.005 * f)
            j = rng.normal(0, 0.5, 4)
            rows.append([c[0] - s[0] / 2 + j[0], c[1] - s[1] / 2 + j[1], c[0] + s[0] / 2 + j[2],
                         c[1] + s[1] / 2 + j[3], rng.uniform(0.05, 0.95), 0])
        if rng.random() < 0.2:
            c = rng.uniform(50, 550, 2)
            rows.append([*c, *(c + 8), rng.uniform(0.3, 0.9), 0])
        out.append(np.asarray(rows, dtype=np.float64).reshape(-1, 6))
    return out


def by_id(rows: np.ndarray, id_offset: int = 0) -> np.ndarray:
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, 8).copy()
    rows[:, 4] -= id_offset
    return rows[np.argsort(rows[:, 4], kind="stable")]


SETTINGS = [
    {},  # the shipped defaults of both YAML files
    {"tfps": False, "coast_frames": 3},
    {"aamd": False, "pavb": False, "dmne": False, "coast_frames": 0},
    {"alpha": 0.3, "beta": 50.0, "gamma": 1.0, "kappa": 4.0, "track_buffer": 10, "match_thresh": 0.6},
    {"aamd_mode": "unobserved", "alpha": 0.5, "beta": 10.0, "coast_frames": 2},
    {"match_metric": "centre", "gate_thresh": 2.0, "iou_buffer": 0.3, "iou_buffer_lost": 0.6},
    {"match_metric": "maha", "gate_thresh": 5.99},
    {"dmne": True, "kappa": 4.0, "iou_buffer": 0.3, "iou_buffer_lost": 0.0},  # DMNE on; only the tracked buffer
    {"lost_cascade": True},  # dense-swarm association (issue 10): tracked tracks first
    {"lost_buffer_reach": 1.0, "iou_buffer_lost": 1.5},  # lost buffer bounded by the spacing to the nearest track
    {"lost_cascade": True, "lost_buffer_reach": 0.75, "match_metric": "centre", "gate_thresh": 2.0},
    {"size_noise": 0.2},  # smoother box sizes (dense swarms)
    {"size_noise": 0.3, "match_metric": "maha", "gate_thresh": 9.49},  # ... also in the Mahalanobis gate
    {"coast_frames": 4, "coast_min_hit_rate": 0.6},  # coasting only tracks found in most of their frames
]


@pytest.mark.parametrize("settings", SETTINGS, ids=lambda s: ",".join(f"{k}={v}" for k, v in s.items()) or "defaults")
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_boxmot_akkf_tracks_equal_ultralytics_akkf(settings, seed):
    frames = scene(seed)
    ultralytics = build_tracker("akkf.yaml", gmc_method="none", **settings)
    boxmot = boxmot_tracker(**settings)
    rows = 0
    for k, (ul_out, dets) in enumerate(zip(run_tracker(ultralytics, frames), frames, strict=True)):
        bx_out = boxmot.update(dets)
        a, b = by_id(ul_out, id_offset=1), by_id(bx_out)
        assert a.shape == b.shape, f"frame {k + 1}: {len(a)} Ultralytics rows, {len(b)} BoxMOT rows"
        np.testing.assert_array_equal(a[:, 4:], np.float32(b[:, 4:]), err_msg=f"frame {k + 1}")
        np.testing.assert_allclose(a[:, :4], b[:, :4], atol=1e-3, err_msg=f"frame {k + 1}")
        rows += len(b)
    assert rows > 100  # the scene produced tracks to compare


def test_the_comparison_would_see_a_different_filter():
    """Guard for the test above: a different AKKF setting on one side changes the tracks."""
    frames = scene(0)
    ultralytics = build_tracker("akkf.yaml", gmc_method="none", alpha=0.5, beta=10.0)
    boxmot = boxmot_tracker()
    differs = False
    for ul_out, dets in zip(run_tracker(ultralytics, frames), frames, strict=True):
        a, b = by_id(ul_out, id_offset=1), by_id(boxmot.update(dets))
        differs |= a.shape != b.shape or not np.allclose(a[:, :4], b[:, :4], atol=1e-3)
    assert differs


def textured_frames(frames: int, shift=(2, 1)) -> list[np.ndarray]:
    """uint8 BGR images of a random texture translated by ``shift`` pixels per frame (for CMC)."""
    rng = np.random.default_rng(7)
    base = (rng.random((560, 700, 3)) * 255).astype(np.uint8)
    base = np.repeat(np.repeat(base[::8, ::8], 8, axis=0), 8, axis=1)[:480, :640]
    return [np.ascontiguousarray(np.roll(base, (f * shift[1], f * shift[0]), axis=(0, 1))) for f in range(frames)]


@pytest.mark.parametrize(
    "options",
    [
        {"use_embeddings": False},
        {"use_embeddings": True, "appearance_thresh": 0.4},
        {"use_embeddings": False, "use_cmc": True, "cmc_method": "sof"},
    ],
    ids=["plain", "embeddings", "cmc"],
)
def test_akkf_with_terms_off_is_boxmot_botsort(options):
    """AKKF terms, coasting and the tiny-target association off: the same tracks as BoxMOT's botsort."""
    akkf_defaults, botsort_defaults = load_tracker_defaults("akkf"), load_tracker_defaults("botsort")
    shared = {**{k: v for k, v in akkf_defaults.items() if k in botsort_defaults}, "use_cmc": False, **options}
    akkf = boxmot_tracker(aamd=False, pavb=False, dmne=False, size_noise=0.05, coast_frames=0,
                          iou_buffer=0.0, iou_buffer_lost=0.0, **shared)
    botsort = boxmot_tracker("botsort", **shared)
    frames = scene(3, frames=40)
    images = textured_frames(len(frames)) if options.get("use_cmc") else [None] * len(frames)
    for k, (dets, img) in enumerate(zip(frames, images, strict=True)):
        inputs = with_embeddings(dets, k) if options["use_embeddings"] else dets
        a, b = akkf.update(inputs, img), botsort.update(inputs, img)
        if options["use_embeddings"]:
            a = np.column_stack([a.geometry.values, a.track_ids, a.scores, a.class_ids, a.detection_indices])
            b = np.column_stack([b.geometry.values, b.track_ids, b.scores, b.class_ids, b.detection_indices])
        a, b = by_id(a), by_id(b)
        assert a.shape == b.shape, f"frame {k + 1}"
        np.testing.assert_array_equal(a[:, 4:], b[:, 4:], err_msg=f"frame {k + 1}")
        np.testing.assert_allclose(a[:, :4], b[:, :4], atol=1e-3, err_msg=f"frame {k + 1}")


def test_documented_difference_score_exactly_at_track_high_thresh():
    """Ultralytics: score >= track_high_thresh is high (may start a track); BoxMOT: only score > track_high_thresh."""
    dets = np.array([[100.0, 100.0, 120.0, 130.0, 0.25, 0.0]])
    ultralytics = build_tracker("akkf.yaml", gmc_method="none")
    boxmot = boxmot_tracker()
    assert len(next(run_tracker(ultralytics, [dets]))) == 1
    assert len(boxmot.update(dets)) == 0


def test_documented_difference_invalid_rows():
    """Ultralytics AKKF drops NaN / non-positive-size rows with a warning; BoxMOT rejects the frame (ValueError)."""
    dets = np.array([[100.0, 100.0, 120.0, 130.0, 0.9, 0.0], [50.0, 50.0, 50.0, 70.0, 0.9, 0.0]])
    ultralytics = build_tracker("akkf.yaml", gmc_method="none")
    assert len(next(run_tracker(ultralytics, [dets]))) == 1
    with pytest.raises(ValueError, match="x2 > x1"):
        boxmot_tracker().update(dets)


def _digest(track) -> tuple:
    """Every attribute of a BoxMOT track that the host or its plotting reads, arrays as (dtype, bytes)."""
    def arr(a):
        return None if a is None else (np.asarray(a).dtype.str, np.asarray(a).tobytes())

    meta = getattr(track, "meta", None)
    return (type(track).__name__, track.id, track.state, track.is_activated, track.frame_id, track.start_frame,
            track.tracklet_len, arr(track.conf), arr(track.cls), arr(track.det_ind), arr(track.xywh),
            arr(track.mean), arr(track.covariance), [arr(h) for h in track.history_observations],
            track.history_observations.maxlen, repr(track.cls_hist), track.features.maxlen,
            [arr(f) for f in track.features], arr(track.smooth_feat), arr(track.curr_feat),
            None if meta is None else repr(vars(meta)))


def _pools(tracker) -> tuple:
    return tuple(tuple(_digest(t) for t in pool)
                 for pool in (tracker.active_tracks, tracker.lost_stracks, tracker.removed_stracks))


@pytest.mark.parametrize("options", [{}, {"lost_cascade": True, "tfps": False}, {"gating_min_pairs": 0},
                                     {"use_embeddings": True}],
                         ids=["defaults", "cascade", "gated", "embeddings"])
def test_bulk_steps_leave_the_tracks_of_boxmot_s_per_track_steps(monkeypatch, options):
    """The bulk detection construction and matched-track bookkeeping (issue 29) leave every track object
    as BoxMOT's own per-track ``STrack`` construction and ``update`` / ``re_activate`` do: ids,
    states, counters, boxes, means and covariances, history, class histogram, features and ``meta``, bit for bit.
    The bulk bookkeeping runs for detections without appearance features (all of them, or the low-score ones)."""
    from boxmot.trackers.box.botsort.track import STrack
    from boxmot.trackers.box.botsort.tracker import BotSort

    from akkf_plugin.integrations.boxmot_tracker import AKKFBotSort

    rng = np.random.default_rng(5)
    frames = [np.c_[f[:, :5], rng.integers(0, 2, len(f))] for f in scene(11, n=20, frames=30)]  # two classes
    embeddings = options.get("use_embeddings", False)
    inputs = [with_embeddings(f, k) if embeddings else f for k, f in enumerate(frames)]
    bulk = AKKFBotSort._apply_plain_matches
    calls = []
    monkeypatch.setattr(AKKFBotSort, "_apply_plain_matches", lambda self, *a: calls.append(len(a[0])) or bulk(self, *a))
    fast = boxmot_tracker(**options)
    fast_pools, fast_rows = [], []
    for x in inputs:
        fast_rows.append(_rows(fast.update(x)))
        fast_pools.append(_pools(fast))
    assert sum(calls) > (20 if embeddings else 200)  # with embeddings: the low-score stage's matches (no features)
    monkeypatch.setattr(AKKFBotSort, "_create_detections", BotSort._create_detections)
    monkeypatch.setattr(AKKFBotSort, "_low_score_detections", lambda self, rows: [  # BoxMOT's STrack of each row
        STrack(r, id_allocator=self.id_allocator, max_obs=self.max_obs) for r in rows])
    monkeypatch.setattr(AKKFBotSort, "_bulk_updates", lambda self, tracks, dets: False)
    stock = boxmot_tracker(**options)
    for k, x in enumerate(inputs):
        np.testing.assert_array_equal(_rows(stock.update(x)), fast_rows[k], err_msg=f"frame {k + 1}")
        assert _pools(stock) == fast_pools[k], f"frame {k + 1}"
    assert any(len(p[0]) > 10 and len(p[1]) for p in fast_pools)  # tracks and lost tracks


def _rows(out) -> np.ndarray:
    """Output rows of ``update``: the array, or a ``Tracks`` object's columns."""
    if isinstance(out, np.ndarray):
        return out
    return np.column_stack([out.geometry.values, out.track_ids, out.scores, out.class_ids, out.detection_indices])


def test_bulk_detections_equal_boxmot_s(monkeypatch):
    """The first-stage ``STrack`` objects built in bulk (issue 29) equal BoxMOT's one by one, attribute by attribute;
    none shares a mutable attribute with another."""
    from boxmot.trackers.box.botsort.tracker import BotSort

    tracker = boxmot_tracker()
    dets = scene(2, n=8, frames=1)[0]
    rows = np.c_[dets[:, :5], np.arange(len(dets)) % 3, np.arange(len(dets))]  # classes 0-2, detection indices
    ours, theirs = tracker._create_detections(rows, None), BotSort._create_detections(tracker, rows, None)
    assert len(ours) == len(theirs) == len(rows) >= 4

    def fields(det):
        out = {}
        for key, value in vars(det).items():
            if isinstance(value, np.ndarray | np.generic):
                value = (value.dtype.str, value.tobytes())
            elif key in ("history_observations", "features"):
                value = (type(value).__name__, list(value), value.maxlen)
            out[key] = value if key != "id_allocator" else id(value)
        return out

    for a, b in zip(ours, theirs, strict=True):
        assert type(a) is type(b) and fields(a) == fields(b)
    for attr in ("cls_hist", "history_observations", "features"):
        assert len({id(getattr(d, attr)) for d in ours}) == len(ours), attr
    assert len(tracker._create_detections(rows[:0], None)) == 0
    assert fields(tracker._create_detections(rows[:1], None)[0]) == fields(theirs[0])
