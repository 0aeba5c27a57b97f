"""score(): TrackEval metrics on a hand-made case whose values are derived by hand below."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("trackeval")

from akkf_plugin.eval.metrics import score  # noqa: E402

# Sequence "a": one ground-truth object (id 7) in frames 1..4, box x=10, y=50, w=20, h=10 (not square, not at the
# origin: a swapped column order or xyxy reading changes every IoU). Its extra columns mark it "ignore"
# (consider-flag 0) and class 3, which TrackEval's MOTChallenge preprocessing would drop or reject; with
# preprocessing off and one class, it must count.
GT_A = np.array([[f, 7, 10, 50, 20, 10, 0, 3, 1] for f in (1, 2, 3, 4)], dtype=float)
# Tracker: id 1 on frames 1-2 and id 2 on frames 3-4, both exact (IoU 1), plus a false positive id 3 far away in
# frame 4. The 8th column is class 2, which TrackEval would reject as non-pedestrian if it were passed through.
RES_A = np.array([
    [1, 1, 10, 50, 20, 10, 0.9, 2],
    [2, 1, 10, 50, 20, 10, 0.9, 2],
    [3, 2, 10, 50, 20, 10, 0.9, 2],
    [4, 2, 10, 50, 20, 10, 0.9, 2],
    [4, 3, 300, 300, 20, 10, 0.9, 2],
])
# Sequence "b": one object (id 1) in frames 1..3, no tracker output at all.
GT_B = np.array([[f, 1, 100, 100, 8, 6, 1, 1, 1] for f in (1, 2, 3)], dtype=float)


def test_single_sequence_by_hand():
    r = score({"a": GT_A}, {"a": RES_A})
    # CLEAR at IoU >= 0.5: TP = 4, FN = 0, FP = 1 (id 3), IDSW = 1 (frame 3: gt 7 goes from id 1 to id 2).
    # MOTA = 1 - (FN + FP + IDSW) / GT = 1 - (0 + 1 + 1) / 4 = 0.5.
    assert (r["FP"], r["FN"], r["IDSW"]) == (1, 0, 1)
    assert r["MOTA"] == pytest.approx(0.5)
    # Identity: best one-to-one id match gt 7 <-> id 1 (or id 2): IDTP = 2, IDFN = 4 - 2 = 2, IDFP = 5 - 2 = 3.
    # IDF1 = 2 IDTP / (2 IDTP + IDFP + IDFN) = 4 / 9.
    assert r["IDF1"] == pytest.approx(4 / 9)
    # HOTA: every match has IoU 1, so all 19 thresholds agree. DetA = TP / (TP + FN + FP) = 4 / 5.
    # Each TP's association score: TPA = 2, FNA = 4 - 2 = 2, FPA = 2 - 2 = 0 -> 2 / 4; AssA = 0.5.
    # HOTA = sqrt(DetA * AssA) = sqrt(0.4), at every alpha, so HOTA0 (alpha = 0.05) is the same.
    assert r["DetA"] == pytest.approx(0.8)
    assert r["AssA"] == pytest.approx(0.5)
    assert r["HOTA"] == pytest.approx(math.sqrt(0.4))
    assert r["HOTA0"] == pytest.approx(math.sqrt(0.4))
    assert set(r["per_sequence"]) == {"a"}


def test_combined_over_sequences_by_hand():
    r = score({"a": GT_A, "b": GT_B}, {"a": RES_A})  # "b" missing from res = empty output
    # CLEAR summed: GT = 7, TP = 4, FN = 3, FP = 1, IDSW = 1 -> MOTA = 1 - 5 / 7 = 2 / 7.
    assert (r["FP"], r["FN"], r["IDSW"]) == (1, 3, 1)
    assert r["MOTA"] == pytest.approx(2 / 7)
    # Identity summed: IDTP = 2, IDFN = 7 - 2 = 5, IDFP = 3 -> IDF1 = 4 / 12.
    assert r["IDF1"] == pytest.approx(1 / 3)
    # HOTA summed: DetA = 4 / (4 + 3 + 1) = 0.5, AssA = 0.5 (b has no TPs) -> HOTA = 0.5.
    assert r["HOTA"] == pytest.approx(0.5)
    assert r["per_sequence"]["a"]["HOTA"] == pytest.approx(math.sqrt(0.4))
    b = r["per_sequence"]["b"]
    assert (b["HOTA"], b["MOTA"], b["FN"], b["FP"]) == (0.0, 0.0, 3, 0)


def test_localization_thresholds_are_averaged():
    # Shift the tracker box by 2 px in x on a 20x10 box: IoU = 18*10 / (22*10 + ... ) = 180 / 220 = 9/11 ~ 0.818.
    # Matches then count for the 16 thresholds alpha <= 0.80 and not for 0.85, 0.90, 0.95.
    gt = GT_A[:1]
    res = gt[:, :6].copy()
    res[:, 2] += 2
    iou = 180 / 220
    r = score({"a": gt}, {"a": res})
    # Matched alpha: DetA = 1, AssA = 1, so HOTA(alpha) = 1 for 16 thresholds, 0 for 3 -> mean 16 / 19.
    assert r["HOTA"] == pytest.approx(16 / 19)
    assert r["HOTA0"] == pytest.approx(1.0)
    assert iou > 0.8  # the derivation above relies on it
    assert r["MOTA"] == pytest.approx(1.0)
    # per alpha (the report's HOTA/DetA/AssA-vs-alpha chart): 1 up to alpha = 0.80, 0 above
    curve = r["per_alpha"]
    assert curve["alpha"] == pytest.approx([0.05 * k for k in range(1, 20)])
    for key in ("HOTA", "DetA", "AssA"):
        assert curve[key] == pytest.approx([1.0] * 16 + [0.0] * 3)
    assert np.mean(curve["HOTA"]) == pytest.approx(r["HOTA"])


def test_frames_are_one_based():
    with pytest.raises(ValueError, match="1-based"):
        score({"a": np.array([[0, 1, 10, 10, 5, 5]])}, {})


def test_unknown_result_sequence_is_an_error():
    with pytest.raises(ValueError, match="not in ground truth"):
        score({"a": GT_A}, {"zz": RES_A})
