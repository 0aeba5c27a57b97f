"""HOTA, MOTA, IDF1 and friends from the PyPI ``trackeval`` package, for in-memory MOTChallenge arrays.

:func:`score` writes the arrays to a temporary MOTChallenge tree and runs TrackEval's own ``MotChallenge2DBox``
dataset and ``HOTA`` / ``CLEAR`` / ``Identity`` metrics with preprocessing off (no distractor removal, no class
filtering, no zero-marked-row removal: every ground-truth row counts), one class. Nothing is re-implemented here.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ("METRIC_KEYS", "combine_hota", "hota_parts", "score")

METRIC_KEYS = ("HOTA", "HOTA0", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "FP", "FN")
_CLASS = "pedestrian"  # TrackEval's MOTChallenge class name; with preprocessing off it labels our single class


def _as_rows(a: np.ndarray, what: str, seq: str) -> np.ndarray:
    """Validated (K, >=6) float rows ``frame, id, x, y, w, h, ...``."""
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return np.zeros((0, 6))
    if a.ndim != 2 or a.shape[1] < 6:
        raise ValueError(f"{what}['{seq}'] must have shape (K, >=6) as frame,id,x,y,w,h,...; got {a.shape}")
    if (a[:, 0] < 1).any() or (a[:, 0] != np.round(a[:, 0])).any():
        raise ValueError(f"{what}['{seq}']: frames must be integers >= 1 (MOTChallenge frames are 1-based)")
    return a


def _write(path: Path, a: np.ndarray, extra: str) -> None:
    """Write ``frame,id,x,y,w,h`` plus the fixed trailing columns ``extra``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"{int(r[0])},{int(r[1])},{r[2]:.4f},{r[3]:.4f},{r[4]:.4f},{r[5]:.4f},{extra}" for r in a]
    path.write_text("\n".join(lines) + ("\n" if lines else ""))


def _summary(hota: dict, clear: dict, ident: dict) -> dict[str, float]:
    """Our metric keys from TrackEval's HOTA / CLEAR / Identity result dicts (fractions in [0, 1], counts as ints)."""
    return {
        "HOTA": float(np.mean(hota["HOTA"])),  # mean over the 19 thresholds alpha = 0.05, 0.10, ..., 0.95
        "HOTA0": float(hota["HOTA"][0]),  # alpha = 0.05
        "DetA": float(np.mean(hota["DetA"])),
        "AssA": float(np.mean(hota["AssA"])),
        "MOTA": float(clear["MOTA"]),
        "IDF1": float(ident["IDF1"]),
        "IDSW": int(clear["IDSW"]),
        "FP": int(clear["CLR_FP"]),
        "FN": int(clear["CLR_FN"]),
    }


def score(gt: dict[str, np.ndarray], res: dict[str, np.ndarray]) -> dict[str, Any]:
    """Score tracker output against ground truth with TrackEval.

    Args:
        gt: ``{sequence: (K, >=6) array}``, rows ``frame, id, x, y, w, h, ...`` (1-based frames, top-left boxes in
            pixels). Columns after the sixth are ignored: every row is a ground-truth object of the single class.
        res: ``{sequence: (M, >=6) array}`` in the same format (further columns, e.g. confidence, are ignored).
            A sequence missing from ``res`` counts as an empty result. Keys not in ``gt`` are an error.

    Returns:
        Combined over all sequences: ``HOTA`` (mean over TrackEval's 19 localization thresholds), ``HOTA0`` (HOTA at
        alpha = 0.05), ``DetA``, ``AssA``, ``MOTA``, ``IDF1`` (fractions, not percent), ``IDSW``, ``FP``, ``FN``
        (CLEAR counts at IoU 0.5); plus ``per_alpha``: TrackEval's combined ``HOTA``, ``DetA`` and ``AssA`` at each
        localization threshold (lists of 19, with the thresholds as ``alpha``) and ``per_sequence``:
        ``{sequence: same keys}``.
    """
    import trackeval

    extra = set(res) - set(gt)
    if extra:
        raise ValueError(f"result sequences not in ground truth: {sorted(extra)}")
    if not gt:
        raise ValueError("score() needs at least one ground-truth sequence")
    with tempfile.TemporaryDirectory(prefix="akkf_trackeval_") as tmp:
        root = Path(tmp)
        seq_info = {}
        for seq, g in gt.items():
            g = _as_rows(g, "gt", seq)
            r = _as_rows(res.get(seq, np.zeros((0, 6))), "res", seq)
            seq_info[seq] = int(max(g[:, 0].max(initial=1), r[:, 0].max(initial=1)))
            _write(root / "gt" / seq / "gt" / "gt.txt", g, "1,1,1")  # consider-flag 1, class 1, visibility 1
            _write(root / "trackers" / "res" / "data" / f"{seq}.txt", r, "1")  # confidence 1 (unused)
        dataset = trackeval.datasets.MotChallenge2DBox({
            "GT_FOLDER": str(root / "gt"), "TRACKERS_FOLDER": str(root / "trackers"), "TRACKERS_TO_EVAL": ["res"],
            "CLASSES_TO_EVAL": [_CLASS], "SEQ_INFO": seq_info, "SKIP_SPLIT_FOL": True, "DO_PREPROC": False,
            "PRINT_CONFIG": False,
        })
        evaluator = trackeval.Evaluator({
            "USE_PARALLEL": False, "BREAK_ON_ERROR": True, "LOG_ON_ERROR": None, "PRINT_RESULTS": False,
            "PRINT_CONFIG": False, "TIME_PROGRESS": False, "OUTPUT_SUMMARY": False, "OUTPUT_DETAILED": False,
            "PLOT_CURVES": False,
        })
        metrics = [trackeval.metrics.HOTA(), trackeval.metrics.CLEAR({"PRINT_CONFIG": False}),
                   trackeval.metrics.Identity({"PRINT_CONFIG": False})]
        with contextlib.redirect_stdout(io.StringIO()):
            out, _ = evaluator.evaluate([dataset], metrics)
    per = out["MotChallenge2DBox"]["res"]

    def pick(key: str) -> dict[str, float]:
        m = per[key][_CLASS]
        return _summary(m["HOTA"], m["CLEAR"], m["Identity"])

    result: dict[str, Any] = pick("COMBINED_SEQ")
    combined = per["COMBINED_SEQ"][_CLASS]["HOTA"]
    result["per_alpha"] = {"alpha": [round(float(a), 2) for a in metrics[0].array_labels],
                           **{k: [float(v) for v in combined[k]] for k in ("HOTA", "DetA", "AssA")}}
    result["per_sequence"] = {seq: pick(seq) for seq in gt}
    result["hota_parts"] = {seq: hota_parts(per[seq][_CLASS]["HOTA"]) for seq in gt}
    return result


def hota_parts(hota: dict) -> np.ndarray:
    """One sequence's HOTA counts, (4, 19): ``HOTA_TP``, ``HOTA_FN``, ``HOTA_FP`` and ``AssA * HOTA_TP`` per alpha.

    These add up over sequences: TrackEval's combined HOTA of any multiset of sequences is :func:`combine_hota` of
    their sum (it sums the counts and weights AssA by HOTA_TP), which makes a bootstrap over sequences cheap.
    """
    return np.stack([hota["HOTA_TP"], hota["HOTA_FN"], hota["HOTA_FP"], hota["AssA"] * hota["HOTA_TP"]]).astype(float)


def combine_hota(parts: np.ndarray) -> np.ndarray:
    """HOTA (mean over the 19 alphas) from summed :func:`hota_parts`, (..., 4, 19) -> (...); TrackEval's formula."""
    tp, fn, fp, ass_tp = parts[..., 0, :], parts[..., 1, :], parts[..., 2, :], parts[..., 3, :]
    det_a = tp / np.maximum(1.0, tp + fn + fp)
    ass_a = ass_tp / np.maximum(1.0, tp)
    return np.sqrt(det_a * ass_a).mean(axis=-1)
