"""The RF-DETR adapter: colour order, class ids, shapes, thresholds, missing weights, end to end with a tracker."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("rfdetr")

from rfdetr.assets.coco_classes import COCO_CLASS_NAMES  # noqa: E402
from supervision import Detections  # noqa: E402

from akkf_plugin.detectors.rfdetr import RFDETRDetector, WeightsNotFoundError, coco_sparse_to_contiguous  # noqa: E402


class StubRFDETR:
    """Duck-typed rfdetr model: records what predict() gets, returns fixed detections."""

    def __init__(self, class_ids, num_classes=90, class_names=tuple(COCO_CLASS_NAMES), scores=None):
        self.model_config = SimpleNamespace(patch_size=16, num_windows=2)
        self.model = SimpleNamespace(args=SimpleNamespace(num_classes=num_classes))
        self.class_names = list(class_names)
        self.ids = np.asarray(class_ids, int)
        self.scores = np.full(len(self.ids), 0.9) if scores is None else np.asarray(scores, float)
        self.calls = []

    def predict(self, image, threshold=0.5, shape=None, include_source_image=True):
        self.calls.append({"image": image.copy(), "threshold": threshold, "shape": shape})
        n = len(self.ids)
        xyxy = np.array([[10 + 20 * i, 10, 20 + 20 * i, 19] for i in range(n)], float).reshape(-1, 4)
        keep = self.scores > threshold
        return Detections(xyxy=xyxy[keep], confidence=self.scores[keep], class_id=self.ids[keep])


def bgr_frame():
    frame = np.zeros((64, 96, 3), np.uint8)
    frame[..., 0], frame[..., 1], frame[..., 2] = 200, 100, 7  # B, G, R
    return frame


def test_frames_go_to_rfdetr_as_rgb():
    stub = StubRFDETR([1])
    RFDETRDetector(stub)(bgr_frame())
    rgb = stub.calls[0]["image"]
    assert rgb.shape == (64, 96, 3)
    assert tuple(rgb[0, 0]) == (7, 100, 200)  # R, G, B
    assert np.array_equal(rgb, bgr_frame()[..., ::-1])
    RFDETRDetector(stub)(bgr_frame()[..., 0])  # grey frames become three equal channels
    assert np.all(stub.calls[1]["image"] == 200)


def test_coco_category_ids_become_contiguous_indices():
    cls, keep = coco_sparse_to_contiguous(np.array([1, 18, 12, 90, 0, 91]))
    assert keep.tolist() == [True, True, False, True, False, False]
    assert cls[keep].tolist() == [0, 16, 79]
    det = RFDETRDetector(StubRFDETR([1, 18, 12, 90]))
    assert det.coco_sparse
    out = det(bgr_frame())
    assert out[:, 5].tolist() == [0, 16, 79]  # COCO id 12 is no category: dropped
    assert [det.names[int(c)] for c in out[:, 5]] == ["person", "dog", "toothbrush"]
    assert out[:, :4].tolist()[1] == [30, 10, 40, 19]  # the box of the second detection stays with it


def test_fine_tuned_ids_are_zero_based_and_background_is_dropped():
    det = RFDETRDetector(StubRFDETR([0, 1, 2], num_classes=2, class_names=["uav", "bird"]))
    assert not det.coco_sparse
    assert det.names == {0: "uav", 1: "bird"}
    out = det(bgr_frame())
    assert out[:, 5].tolist() == [0, 1]
    assert RFDETRDetector(StubRFDETR([0, 1], num_classes=2, class_names=["a", "b"]), classes=[1])(
        bgr_frame())[:, 5].tolist() == [1]


def test_non_square_shape_and_its_validation():
    stub = StubRFDETR([1])
    RFDETRDetector(stub, imgsz=(512, 640))(bgr_frame())
    assert stub.calls[0]["shape"] == (512, 640)
    RFDETRDetector(stub, imgsz=384)(bgr_frame())
    assert stub.calls[1]["shape"] == (384, 384)
    with pytest.raises(ValueError, match="multiples of 32"):
        RFDETRDetector(stub, imgsz=(500, 640))


def test_tracking_threshold_defaults_to_track_low_thresh():
    stub = StubRFDETR([1, 1], scores=[0.9, 0.12])
    results = list(RFDETRDetector(stub).track([bgr_frame()] * 2, tracker="akkf.yaml", gmc_method="none"))
    assert stub.calls[0]["threshold"] == pytest.approx(0.1, abs=1e-5)  # akkf.yaml track_low_thresh
    list(RFDETRDetector(stub).track([bgr_frame()], tracker="akkf.yaml", gmc_method="none", track_low_thresh=0.05))
    assert stub.calls[-1]["threshold"] == pytest.approx(0.05, abs=1e-5)
    assert RFDETRDetector(stub)(bgr_frame(), conf=0.5).shape == (1, 6)  # ">= conf" keeps 0.9, drops 0.12
    assert results[-1].boxes.is_track


def test_optional_nms_removes_duplicates():
    stub = StubRFDETR([1, 1], scores=[0.9, 0.8])
    stub.predict = lambda image, threshold, shape, include_source_image: Detections(
        xyxy=np.array([[10, 10, 20, 19], [10.5, 10, 20.5, 19]]), confidence=np.array([0.9, 0.8]),
        class_id=np.array([1, 1]))
    assert len(RFDETRDetector(stub)(bgr_frame())) == 2  # no NMS by default
    assert len(RFDETRDetector(stub, nms_iou=0.7)(bgr_frame())) == 1


def test_missing_checkpoint_file_is_a_clear_error(tmp_path):
    missing = tmp_path / "runs" / "best.pth"
    with pytest.raises(WeightsNotFoundError, match="checkpoint not found: .*best.pth"):
        RFDETRDetector(str(missing))


def test_missing_coco_weights_offline_name_the_file_and_the_fix(tmp_path, monkeypatch):
    import rfdetr.detr

    def no_download(*args, **kwargs):
        raise AssertionError("no download may be attempted offline")

    monkeypatch.setattr(rfdetr.detr, "download_pretrain_weights", no_download)
    monkeypatch.setenv("RF_HOME", str(tmp_path))
    monkeypatch.setenv("YOLO_OFFLINE", "1")
    with pytest.raises(WeightsNotFoundError) as e:
        RFDETRDetector("rfdetr-medium")
    msg = str(e.value)
    assert "rf-detr-medium.pth" in msg and str(tmp_path) in msg and "RF_HOME" in msg and "https://" in msg


def test_failed_download_is_a_clear_error_not_a_connection_traceback(tmp_path, monkeypatch):
    import requests
    import rfdetr.detr

    def offline(*args, **kwargs):
        raise requests.exceptions.ConnectionError("Failed to resolve 'storage.googleapis.com'")

    monkeypatch.setattr(rfdetr.detr, "download_pretrain_weights", offline)
    monkeypatch.setenv("RF_HOME", str(tmp_path))
    for var in ("YOLO_OFFLINE", "AKKF_OFFLINE", "HF_HUB_OFFLINE"):
        monkeypatch.delenv(var, raising=False)
    with pytest.raises(WeightsNotFoundError, match="rf-detr-nano.pth.*could not be downloaded"):
        RFDETRDetector("rfdetr-nano")


@pytest.fixture(scope="module")
def nano():
    """A real RF-DETR Nano with random weights at a small resolution (no download)."""
    from rfdetr import RFDETRNano

    return RFDETRNano(pretrain_weights=None, resolution=128, device="cpu")


def test_real_nano_to_tracker_to_results_with_ids(nano):
    from ultralytics.engine.results import Results

    from akkf_plugin.synthetic import make_swarm_clip

    frame = make_swarm_clip(n_frames=1, n_targets=3, size=(96, 160), seed=1).frames[0]
    frames = [frame] * 3  # a static scene: the (deterministic) random model gives the same boxes each frame
    det = RFDETRDetector(nano, imgsz=(96, 160))
    assert det.coco_sparse and det.names[0] == "person"  # random init keeps the COCO head (90 + 1 slots)
    raw = det(frames[0], conf=0.0)
    assert raw.shape[1] == 6 and len(raw) > 0
    assert np.all((raw[:, [0, 2]] >= -1) & (raw[:, [0, 2]] <= 161)) and np.all(raw[:, [1, 3]] <= 97)  # frame px
    assert set(raw[:, 5].astype(int)) <= set(range(80))
    # random weights score ~0.05: thresholds low enough that tracks start, no score fusion into the IoU cost
    results = list(det.track(frames, tracker="akkf.yaml", conf=0.0, gmc_method="none", track_low_thresh=0.0,
                             track_high_thresh=0.01, new_track_thresh=0.01, fuse_score=False))
    assert len(results) == 3 and all(isinstance(r, Results) for r in results)
    assert results[-1].boxes.is_track and len(results[-1].boxes) > 0
    first, last = set(results[0].boxes.id.int().tolist()), set(results[-1].boxes.id.int().tolist())
    assert min(first) >= 1 and last and last <= first  # the tracks of frame 1 keep their IDs
    assert not results[-1].coasted.any()  # matched to detections, not coasting
    assert results[-1].orig_img.shape == (96, 160, 3)
