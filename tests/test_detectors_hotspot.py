"""The weight-free hot-spot detector and the synthetic clip it is checked on."""

from __future__ import annotations

import numpy as np
import pytest

from akkf_plugin.detectors import HotSpotDetector, HotSpotParams, TrackedDetector, model_kind
from akkf_plugin.synthetic import make_swarm_clip


@pytest.fixture(scope="module")
def clip():
    return make_swarm_clip(n_frames=40, n_targets=6, seed=3)


def match_centres(dets: np.ndarray, gt: np.ndarray, max_dist: float = 4.0) -> int:
    """Greedy one-to-one matches of detection centres to ground-truth centres within ``max_dist`` px."""
    dc = (dets[:, :2] + dets[:, 2:4]) / 2
    gc = gt[:, 2:4] + gt[:, 4:6] / 2
    used, hits = set(), 0
    for c in gc:
        if not len(dc):
            break
        d = np.linalg.norm(dc - c, axis=1)
        d[list(used)] = np.inf
        k = int(np.argmin(d))
        if d[k] < max_dist:
            used.add(k)
            hits += 1
    return hits


def test_synthetic_clip_is_seeded_and_has_tiny_targets(clip):
    again = make_swarm_clip(n_frames=40, n_targets=6, seed=3)
    assert np.array_equal(clip.frames, again.frames) and np.array_equal(clip.gt, again.gt)
    assert not np.array_equal(clip.frames, make_swarm_clip(n_frames=40, n_targets=6, seed=4).frames)
    assert clip.frames.shape == (40, 512, 640, 3) and clip.frames.dtype == np.uint8
    assert set(np.unique(clip.gt[:, 1])) == set(range(1, 7))
    assert clip.gt[:, 0].min() == 1 and clip.gt[:, 0].max() == 40
    assert 8.0 <= clip.gt[:, 4].min() and clip.gt[:, 4].max() <= 14.0  # widths of tiny UAVs
    full = make_swarm_clip(n_frames=90, seed=0)
    assert len(full.gt[full.gt[:, 1] == 1]) <= 90 - 4  # target 1 is hidden for 4 frames


def test_finds_the_synthetic_targets(clip):
    det = HotSpotDetector()
    hits = n_gt = n_det = 0
    for f, frame in enumerate(clip.frames, 1):
        d = det(frame)
        assert d.shape[1] == 6 and d.dtype == np.float32
        assert np.all((d[:, 4] > 0) & (d[:, 4] <= 1)) and np.all(d[:, 5] == 0)
        g = clip.gt_in_frame(f)
        hits += match_centres(d, g)
        n_gt += len(g)
        n_det += len(d)
    recall, precision = hits / n_gt, hits / n_det
    assert recall >= 0.85, recall
    assert precision >= 0.4, precision  # the rest are the clip's sparkles (real hot spots, no targets)


def test_grey_and_bgr_frames_give_the_same_detections(clip):
    det = HotSpotDetector()
    frame = clip.frames[10]
    assert np.array_equal(det(frame), det(frame[..., 0]))


def test_flat_frame_has_no_detections_and_a_blob_is_boxed():
    rng = np.random.default_rng(0)
    frame = rng.normal(90, 2, (128, 160)).clip(0, 255).astype(np.uint8)
    det = HotSpotDetector()
    assert len(det(frame)) == 0
    frame[60:69, 70:81] += 50  # an 11x9 warm target
    d = det(frame)
    assert len(d) == 1
    x1, y1, x2, y2 = d[0, :4]
    assert abs(x1 - 70) <= 2 and abs(x2 - 81) <= 2 and abs(y1 - 60) <= 2 and abs(y2 - 69) <= 2


def test_confidence_grows_with_contrast_and_conf_filters():
    rng = np.random.default_rng(1)
    frame = rng.normal(90, 2, (96, 256)).clip(0, 255).astype(np.uint8)
    for i, c in enumerate((14, 25, 60)):
        frame[40:48, 30 + 80 * i : 40 + 80 * i] += c
    d = HotSpotDetector()(frame)
    d = d[np.argsort(d[:, 0])]
    assert len(d) == 3 and d[0, 4] < d[1, 4] < d[2, 4]
    kept = HotSpotDetector()(frame, conf=float(d[1, 4]))
    assert len(kept) == 2


def test_polarity_dark_finds_cold_targets_only():
    frame = np.full((80, 80), 120, np.uint8) + np.random.default_rng(2).integers(0, 4, (80, 80), dtype=np.uint8)
    frame[30:38, 30:40] -= 50
    assert len(HotSpotDetector()(frame)) == 0
    assert len(HotSpotDetector.from_kwargs(polarity="dark")(frame)) == 1
    assert len(HotSpotDetector.from_kwargs(polarity="both")(frame)) == 1


def test_invalid_parameters_are_errors():
    with pytest.raises(ValueError, match="kernel"):
        HotSpotParams(kernel=20)
    with pytest.raises(ValueError, match="polarity"):
        HotSpotParams(polarity="warm")
    with pytest.raises(ValueError, match="unknown hot-spot parameter"):
        HotSpotDetector.from_kwargs(kernal=21)


def test_tracked_detector_gives_results_with_stable_ids(clip):
    # the paper's plain-IoU pipeline: on this clip's crossing, the shipped buffered-IoU association swaps target 2
    # with its crossing partner (a known trade-off of large lost-track buffers, see README); this test is about the
    # detector -> tracker -> Results adapter
    results = list(TrackedDetector(HotSpotDetector(), "akkf_paper.yaml").track(clip.frames[:25]))
    assert len(results) == 25
    last = results[-1]
    assert last.boxes.is_track and len(last.boxes) >= 4
    assert last.coasted.dtype == bool and len(last.coasted) == len(last.boxes)
    assert last.names == {0: "target"} and last.orig_img.shape == (512, 640, 3)
    # a target's track keeps its ID: the track nearest target 2 in frame 10 is the one nearest it in frame 25
    def nearest_id(result, frame):
        g = clip.gt[(clip.gt[:, 0] == frame) & (clip.gt[:, 1] == 2)][0]
        c = g[2:4] + g[4:6] / 2
        xywh = result.boxes.xywh.numpy()
        k = int(np.argmin(np.linalg.norm(xywh[:, :2] - c, axis=1)))
        assert np.linalg.norm(xywh[k, :2] - c) < 4
        return int(result.boxes.id[k])

    assert nearest_id(results[9], 10) == nearest_id(results[24], 25)


@pytest.mark.parametrize(
    ("name", "kind"),
    [(None, "hotspot"), ("hotspot", "hotspot"), ("rfdetr-nano", "rfdetr"), ("RFDETR-Large", "rfdetr"),
     ("runs/best.pth", "rfdetr"), ("yolo26n.pt", "yolo"), ("yolo26n.yaml", "yolo")],
)
def test_model_names(name, kind):
    assert model_kind(name) == kind


def test_unknown_model_name_is_an_error():
    with pytest.raises(ValueError, match="unknown model 'resnet'"):
        model_kind("resnet")


def test_in_memory_sources(clip):
    from akkf_plugin.detectors import iter_source

    assert len(list(iter_source(clip.frames[:3]))) == 3  # (T, H, W, 3)
    assert len(list(iter_source(clip.frames[:3, ..., 0]))) == 3  # (T, H, W) grey
    one = list(iter_source(clip.frames[0]))  # a single (H, W, 3) frame
    assert len(one) == 1 and one[0][1].shape == (512, 640, 3)
    assert len(list(iter_source(list(clip.frames[:2])))) == 2


def test_a_detector_output_of_another_shape_is_an_error_naming_it():
    """Rows without the class column (N, 5) were reshaped into wrong (M, 6) boxes when 5N was a multiple of 6."""

    class FiveColumns:
        names = {0: "target"}

        def __init__(self):
            self.rows = np.array([[100, 100, 120, 120, 0.9, 0]], np.float32)

        def __call__(self, frame, conf=None):
            return self.rows

    detector = FiveColumns()
    pipeline = TrackedDetector(detector, "akkf.yaml")
    frame = np.zeros((256, 320, 3), np.uint8)
    assert pipeline.update(frame).boxes.xyxy.tolist() == [[100, 100, 120, 120]]  # frame 1 births are output
    detector.rows = np.tile(detector.rows[:, :5], (6, 1))
    with pytest.raises(ValueError, match=r"detector FiveColumns returned detections of shape \(6, 5\)"):
        pipeline.update(frame)
    detector.rows = np.zeros((0, 5), np.float32)  # no detections: whatever the width
    coasted = pipeline.update(frame)  # the tracker is as before the bad frame: the track coasts where it was
    assert coasted.coasted.tolist() == [True]
    np.testing.assert_allclose(coasted.boxes.xyxy.numpy(), [[100, 100, 120, 120]], atol=1e-3)
