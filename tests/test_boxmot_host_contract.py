"""BoxMOT's box-tracker contract, for ``akkf`` beside BoxMOT's own ``botsort``, in both geometries (AABB and OBB).

BoxMOT's PyPI sdist ships no tests; these are our own tests of the contract that BoxMOT's repository checks for its
built-in box trackers (unknown keywords, canonical ``asso_func`` casing, canonical geometry and serializers, empty
batches, instance-local IDs and ``reset``, per-class tracking with sparse class IDs, structured rows, stable IDs).
Each test runs for ``botsort`` too: it passing there shows the test checks BoxMOT's contract, not our reading of it.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
torch = pytest.importorskip("torch")

import boxmot.trackers.registry as boxmot_registry  # noqa: E402
from boxmot.structures import Boxes, Detections, GeometryKind, OrientedBoxes, Tracks  # noqa: E402
from boxmot.trackers import TrackerSpec, create_tracker  # noqa: E402
from boxmot.trackers.registry import get_tracker_class  # noqa: E402

TRACKERS = ("akkf", "botsort")
GEOMETRIES = ("aabb", "obb")
# no images in these tests: no camera-motion compensation, no appearance model (botsort's default would build one)
OFFLINE = {"use_cmc": False, "use_embeddings": False}

pytestmark = [pytest.mark.parametrize("name", TRACKERS), pytest.mark.parametrize("geometry", GEOMETRIES)]


def make(name: str, geometry: str, per_class: bool = False, **options):
    """``create_tracker`` of ``name`` for ``geometry`` (BoxMOT wants the options as sorted (key, value) tuples)."""
    options = {**OFFLINE, **options}
    return create_tracker(TrackerSpec(name, geometry=geometry, per_class=per_class,
                                      options=tuple(sorted(options.items()))))


def rows(geometry: str, centres, size=(16.0, 28.0), angle=0.3, conf=0.9, cls=0) -> np.ndarray:
    """Detection rows: (N, 6) ``x1, y1, x2, y2, conf, cls`` or (N, 7) ``xc, yc, w, h, angle, conf, cls``."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    n = len(c)
    cls = np.broadcast_to(np.asarray(cls, dtype=np.float64), (n,))
    angle = np.broadcast_to(np.asarray(angle, dtype=np.float64), (n,))
    wh = np.broadcast_to(np.asarray(size, dtype=np.float64), (n, 2))
    if geometry == "obb":
        return np.column_stack([c, wh, angle, np.full(n, conf), cls])
    return np.column_stack([c - wh / 2, c + wh / 2, np.full(n, conf), cls])


def structured(dets: np.ndarray, geometry: str, sample_id: str) -> Detections:
    """The same rows as BoxMOT ``Detections`` (``Boxes`` or ``OrientedBoxes``, int64 class IDs)."""
    k = 5 if geometry == "obb" else 4
    values = torch.as_tensor(dets[:, :k], dtype=torch.float32).reshape(-1, k)
    return Detections(
        geometry=OrientedBoxes(values) if geometry == "obb" else Boxes(values),
        scores=torch.as_tensor(dets[:, k], dtype=torch.float32),
        class_ids=torch.as_tensor(dets[:, k + 1], dtype=torch.int64),
        sample_id=sample_id,
    )


def walk(geometry: str, frames: int = 12) -> list[np.ndarray]:
    """Three separated targets at constant velocity (the OBB ones at three different angles)."""
    start = np.array([[80.0, 90.0], [260.0, 120.0], [170.0, 300.0]])
    vel = np.array([[2.0, 0.5], [-1.5, 1.0], [0.5, -2.0]])
    return [rows(geometry, start + vel * f, angle=[0.3, -0.7, 1.2]) for f in range(frames)]


def box_cols(geometry: str) -> int:
    return 5 if geometry == "obb" else 4


def test_constructor_rejects_unknown_keywords(name, geometry):
    with pytest.raises(TypeError, match="unexpected keyword argument 'legacy_option'"):
        get_tracker_class(name)(legacy_option=True, is_obb=geometry == "obb", **OFFLINE)
    with pytest.raises(TypeError, match="legacy_option"):
        make(name, geometry, legacy_option=True)


def test_asso_func_must_be_the_canonical_lowercase_name(name, geometry):
    with pytest.raises(ValueError, match="canonical lowercase identifier"):
        get_tracker_class(name)(asso_func="IoU", is_obb=geometry == "obb", **OFFLINE)
    with pytest.raises(ValueError, match="canonical lowercase identifier"):
        make(name, geometry, asso_func=" iou")


def test_registry_declares_both_geometries_as_the_class_does(name, geometry):
    caps = boxmot_registry._TRACKER_CAPABILITIES[name]
    assert GeometryKind(geometry) in caps.geometry_kinds
    assert caps == get_tracker_class(name).capabilities
    tracker = make(name, geometry)
    assert tracker.is_obb is (geometry == "obb")


def test_structured_output_has_canonical_geometry_and_serializers(name, geometry):
    tracker = make(name, geometry)
    for k, dets in enumerate(walk(geometry, 3)):
        out = tracker.update(structured(dets, geometry, f"seq/{k:06d}"))
    assert isinstance(out, Tracks) and len(out) == 3 and out.sample_id == "seq/000002"
    assert out.is_obb is (geometry == "obb")
    assert isinstance(out.geometry, OrientedBoxes if geometry == "obb" else Boxes)
    serialized = out.to_obb_rows() if geometry == "obb" else out.to_aabb_rows()
    assert serialized.shape == (3, box_cols(geometry) + 4)
    assert out.track_ids.dtype is out.class_ids.dtype is out.detection_indices.dtype is torch.int64
    assert sorted(out.detection_indices.tolist()) == [0, 1, 2]
    with pytest.raises(TypeError, match="Cannot serialize"):
        out.to_aabb_rows() if geometry == "obb" else out.to_obb_rows()


def test_numpy_rows_in_give_numpy_rows_of_the_geometry_out(name, geometry):
    tracker = make(name, geometry)
    for dets in walk(geometry, 3):
        out = tracker.update(dets)
    assert type(out) is np.ndarray and out.dtype == np.float64 and out.shape == (3, box_cols(geometry) + 4)
    order = np.argsort(out[:, -1])
    np.testing.assert_array_equal(out[order, -1], [0, 1, 2])  # det_ind
    np.testing.assert_allclose(out[order, -3], 0.9, atol=1e-6)  # conf
    # the tracked geometry is near the last detections (OBB: centre, size and angle)
    np.testing.assert_allclose(out[order, : box_cols(geometry)], walk(geometry, 3)[-1][:, : box_cols(geometry)],
                               atol=1.5)


def test_structured_and_numpy_rows_give_the_same_tracks(name, geometry):
    a, b = make(name, geometry), make(name, geometry)
    for k, dets in enumerate(walk(geometry, 8)):
        rows_out = a.update(dets)
        tracks = b.update(structured(dets, geometry, f"s{k}"))
        serialized = tracks.to_obb_rows() if geometry == "obb" else tracks.to_aabb_rows()
        np.testing.assert_allclose(np.asarray(serialized, dtype=np.float64), rows_out, rtol=1e-6, atol=1e-4)


def test_empty_batches_keep_the_geometry(name, geometry):
    tracker = make(name, geometry)
    k = box_cols(geometry)
    first = tracker.update(structured(np.empty((0, k + 2)), geometry, "empty-0"))
    assert isinstance(first, Tracks) and len(first) == 0 and first.is_obb is (geometry == "obb")
    assert first.geometry.values.shape == (0, k)
    assert tracker.update(np.empty((0, k + 2))).shape == (0, k + 4)
    for dets in walk(geometry, 4):
        tracker.update(dets)
    later = tracker.update(structured(np.empty((0, k + 2)), geometry, "empty-1"))
    assert later.is_obb is (geometry == "obb") and later.geometry.values.shape[1] == k  # coasted rows keep it too
    assert tracker.update(np.empty((0, k + 2))).shape[1] == k + 4


def test_the_other_geometry_is_rejected_without_changing_state(name, geometry):
    tracker, twin = make(name, geometry), make(name, geometry)
    frames = walk(geometry, 6)
    for dets in frames[:3]:
        tracker.update(dets)
        twin.update(dets)
    other = "aabb" if geometry == "obb" else "obb"
    with pytest.raises(ValueError):
        tracker.update(structured(walk(other, 1)[0], other, "wrong"))
    with pytest.raises(ValueError):
        tracker.update(walk(other, 1)[0])  # 6 columns for an OBB tracker, 7 for an AABB one
    assert tracker.frame_count == twin.frame_count == 3
    for dets in frames[3:]:
        np.testing.assert_array_equal(tracker.update(dets), twin.update(dets))


def test_reset_clears_tracks_and_restarts_instance_local_ids(name, geometry):
    tracker, other = make(name, geometry), make(name, geometry)
    for dets in walk(geometry, 6):
        first = tracker.update(dets)
    for dets in walk(geometry, 6)[::-1]:
        other.update(dets)  # another instance's IDs do not move this one's
    assert sorted(first[:, -4].astype(int).tolist()) == [0, 1, 2]
    tracker.reset()
    assert tracker.frame_count == 0 and not tracker.active_tracks and not tracker.lost_stracks
    for dets in walk(geometry, 6):
        again = tracker.update(dets)
    np.testing.assert_array_equal(again, first)


def test_per_class_with_sparse_class_ids(name, geometry):
    """Class IDs 3, 17 and 2**40 + 5 (int64 beyond float32): kept exactly; per class, classes do not share tracks."""
    big = 2**40 + 5
    per_class, shared = make(name, geometry, per_class=True), make(name, geometry)
    centres = [[100.0, 100.0], [300.0, 100.0], [200.0, 260.0]]
    for f in range(5):
        dets = rows(geometry, np.add(centres, [[f, 0.0]] * 3), cls=0)
        sdets = structured(dets, geometry, f"pc{f}")
        sdets = Detections(geometry=sdets.geometry, scores=sdets.scores, sample_id=sdets.sample_id,
                           class_ids=torch.tensor([3, 17, big], dtype=torch.int64))
        out_pc, out_shared = per_class.update(sdets), shared.update(sdets)
    for out in (out_pc, out_shared):
        assert dict(zip(out.detection_indices.tolist(), out.class_ids.tolist(), strict=True)) == {0: 3, 1: 17, 2: big}
    ids_pc = dict(zip(out_pc.class_ids.tolist(), out_pc.track_ids.tolist(), strict=True))
    ids_shared = dict(zip(out_shared.class_ids.tolist(), out_shared.track_ids.tolist(), strict=True))
    # the class-3 target is now detected as class 17 where it was: per class it cannot continue the class-3 track
    moved = rows(geometry, [[105.0, 100.0], [300.0, 100.0]], cls=0)
    sdets = structured(moved, geometry, "pc5")
    sdets = Detections(geometry=sdets.geometry, scores=sdets.scores, sample_id="pc5",
                       class_ids=torch.tensor([17, 17], dtype=torch.int64))
    out_pc, out_shared = per_class.update(sdets), shared.update(sdets)
    pc = dict(zip(out_pc.detection_indices.tolist(), out_pc.track_ids.tolist(), strict=True))
    assert pc.get(1) == ids_pc[17] and pc.get(0) != ids_pc[3]  # the class-17 track goes on; class 3 is not taken
    sh = dict(zip(out_shared.detection_indices.tolist(), out_shared.track_ids.tolist(), strict=True))
    assert sh[0] == ids_shared[3] and sh[1] == ids_shared[17]  # class ignored: the class-3 track takes the box
    assert per_class.get_class_tracks(3, "lost")[0].id == ids_pc[3]


def test_ids_are_stable_across_matching_frames_and_distinct(name, geometry):
    tracker = make(name, geometry)
    ids: dict[int, set[int]] = {0: set(), 1: set(), 2: set()}
    for dets in walk(geometry, 25):
        out = tracker.update(dets)
        for row in out:
            ids[int(row[-1])].add(int(row[-4]))
    assert all(len(v) == 1 for v in ids.values()), ids
    assert len(set.union(*ids.values())) == 3


@pytest.mark.parametrize("bad", ["nan", "zero_size", "score", "fractional_class"])
def test_invalid_rows_are_rejected_and_never_corrupt_state(name, geometry, bad):
    tracker, twin = make(name, geometry), make(name, geometry)
    frames = walk(geometry, 8)
    for dets in frames[:4]:
        tracker.update(dets)
        twin.update(dets)
    broken = frames[4].copy()
    k = box_cols(geometry)
    if bad == "nan":
        broken[1, 1] = np.nan
    elif bad == "zero_size":
        broken[1, 2] = 0.0 if geometry == "obb" else broken[1, 0]  # OBB: w = 0; AABB: x2 = x1
    elif bad == "score":
        broken[1, k] = 1.5
    else:
        broken[1, k + 1] = 0.5
    with pytest.raises(ValueError):
        tracker.update(broken)
    assert tracker.frame_count == twin.frame_count
    for dets in frames[4:]:
        np.testing.assert_array_equal(tracker.update(dets), twin.update(dets))
