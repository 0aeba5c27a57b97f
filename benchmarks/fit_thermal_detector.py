"""Fit the thermal detector's confidence and box calibration on labelled thermal videos (the ``train`` split).

For every frame of every video in DATA (``<seq>/<seq>.mp4`` or ``<seq>/img1/``, labels ``<seq>/gt/gt.txt``), the
detector's candidates (:meth:`ThermalDetector.candidates`, raw blob boxes and their features) are matched to the
labels of the class asked for: a candidate is a target when its centre lies in a label box. Then:

- confidence: a logistic regression ``target ~ 1 + log(snr) + clip(z, -m_cap, m_cap) + dwell_excess(dwell)`` (L2
  1e-3, :meth:`ThermalDetector.dwell_excess` with the ``dwell_hold`` of ``--params``), whose coefficients are ``c0,
  c_s, c_m, c_d`` of :class:`ThermalParams`;
- box calibration: least squares ``label side = a * blob side + b`` per side and the mean centre offset
  (:func:`fit_box_calibration`) over the matched pairs whose side ratio is in [0.5, 4] (a blob merged with clutter is
  not a size sample).

``--params`` fixes other :class:`ThermalParams` fields (a JSON object) for the candidates, so a changed detector
setting is fitted with its own blobs; the output then lists them too, ready to pass as detector keyword arguments.
A confidence weight among them (e.g. ``{"c_d": -6.0}``) is held at that value and the others are fitted.

    python benchmarks/fit_thermal_detector.py ../shared/data/svanstrom_ir/train [--stride 1] [--json out.json]
        [--params '{"k_grow": 4.0}'] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from akkf_plugin.detectors.thermal import ThermalDetector, ThermalParams, fit_box_calibration
from akkf_plugin.eval.video import find_labelled_videos, read_frames, read_gt


def collect(data: Path, stride: int, classes: tuple[int, ...], params: dict | None = None,
            workers: int = 1) -> np.ndarray:
    """Rows ``is_target, snr, z, dwell, blob x1 y1 x2 y2, label x1 y1 x2 y2`` over every candidate of every frame."""
    return collect_sequences(find_labelled_videos(data)[::stride], classes, params, workers)


def collect_sequences(seqs: list[Path], classes: tuple[int, ...], params: dict | None = None,
                      workers: int = 1) -> np.ndarray:
    """:func:`collect` over the given sequences, ``workers`` processes (one sequence each)."""
    jobs = [(seq, classes, dict(params or {})) for seq in seqs]
    if workers <= 1:
        parts = [_collect_sequence(*job) for job in jobs]
    else:
        with ProcessPoolExecutor(workers) as pool:
            parts = list(pool.map(_collect_sequence, *zip(*jobs, strict=True)))
    return np.concatenate(parts)


def _collect_sequence(seq: Path, classes: tuple[int, ...], params: dict) -> np.ndarray:
    """:func:`collect`'s rows of one sequence."""
    rows = [np.zeros((0, 12))]
    gt = read_gt(seq, classes)
    det = ThermalDetector(ThermalParams(**params))
    for f, frame in enumerate(read_frames(seq), 1):
        c = det.candidates(frame)
        g = gt[gt[:, 0] == f]
        if not len(g):
            g = np.full((1, 9), -1e9)  # no label in this frame: every candidate is clutter
        centre = (c["xyxy"][:, :2] + c["xyxy"][:, 2:]) / 2
        inside = ((centre[:, None, 0] >= g[None, :, 2]) & (centre[:, None, 0] <= g[None, :, 2] + g[None, :, 4])
                  & (centre[:, None, 1] >= g[None, :, 3]) & (centre[:, None, 1] <= g[None, :, 3] + g[None, :, 5]))
        hit = inside.any(1)
        j = inside.argmax(1)
        label = np.column_stack([g[j, 2], g[j, 3], g[j, 2] + g[j, 4], g[j, 3] + g[j, 5]]) * hit[:, None]
        rows.append(np.column_stack([hit, c["snr"], c["z"], c["dwell"], c["xyxy"], label]))
    return np.concatenate(rows)


WEIGHTS = ("c0", "c_s", "c_m", "c_d")


def fit_confidence(rows: np.ndarray, detector: ThermalDetector,
                   fixed: dict[str, float] | None = None) -> tuple[float, float, float, float]:
    """``(c0, c_s, c_m, c_d)`` of the logistic regression (maximum likelihood, L2 1e-3 on the fitted weights).

    ``fixed`` holds some of the weights at given values (e.g. ``{"c_d": -4.0}``, how fast a blob in place fades, which
    a frame-level fit does not weigh against tracking) and fits the others.
    """
    fixed = dict(fixed or {})
    unknown = set(fixed) - set(WEIGHTS)
    if unknown:
        raise ValueError(f"only {', '.join(WEIGHTS)} can be fixed; got {sorted(unknown)}")
    y = rows[:, 0]
    m_cap = detector.params.m_cap
    x = np.column_stack([np.ones(len(rows)), np.log(np.maximum(rows[:, 1], 1e-6)), np.clip(rows[:, 2], -m_cap, m_cap),
                         detector.dwell_excess(rows[:, 3])])
    free = [i for i, k in enumerate(WEIGHTS) if k not in fixed]
    offset = sum(fixed[k] * x[:, i] for i, k in enumerate(WEIGHTS) if k in fixed)  # 0 when nothing is held

    def nll(w: np.ndarray) -> float:
        logit = x[:, free] @ w + offset
        return float(np.sum(np.logaddexp(0, logit) - y * logit) + 1e-3 * w @ w)

    fitted = iter(minimize(nll, np.zeros(len(free)), method="BFGS").x)
    return tuple(float(fixed[k]) if k in fixed else float(next(fitted)) for k in WEIGHTS)


def fit_rows(rows: np.ndarray, params: dict | None = None) -> dict:
    """The fitted ``c0, c_s, c_m, c_d`` and box calibration (counts, the median size ratio) from :func:`collect`.

    A confidence weight given in ``params`` is held at that value (:func:`fit_confidence`), the others are fitted.
    """
    params = dict(params or {})
    pos = rows[rows[:, 0] == 1]
    c0, c_s, c_m, c_d = fit_confidence(rows, ThermalDetector(ThermalParams(**params)),
                                       {k: params[k] for k in WEIGHTS if k in params})
    blob, label = pos[:, 4:8], pos[:, 8:12]
    ratio = (label[:, 2:] - label[:, :2]) / np.maximum(blob[:, 2:] - blob[:, :2], 1)
    ok = ((ratio >= 0.5) & (ratio <= 4)).all(1)
    cal = fit_box_calibration(blob[ok], label[ok])
    return {"candidates": len(rows), "targets": len(pos), "size_pairs": int(ok.sum()),
            "c0": round(c0, 4), "c_s": round(c_s, 4), "c_m": round(c_m, 4), "c_d": round(c_d, 4),
            "a_w": round(cal.a_w, 4), "b_w": round(cal.b_w, 4), "a_h": round(cal.a_h, 4), "b_h": round(cal.b_h, 4),
            "d_x": round(cal.d_x, 4), "d_y": round(cal.d_y, 4),
            "median_label_over_blob": [round(float(v), 3) for v in np.median(ratio[ok], 0)]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", type=Path, help="folder of labelled video sequences (use the train split)")
    ap.add_argument("--stride", type=int, default=1, help="use every n-th sequence (default: 1)")
    ap.add_argument("--classes", type=int, nargs="+", default=[1], help="label classes that are targets")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--params", default="{}", help="other ThermalParams fields for the candidates (JSON object)")
    ap.add_argument("--workers", type=int, default=2, help="processes, one sequence each (default: 2)")
    args = ap.parse_args()
    params = json.loads(args.params)
    rows = collect(args.data, args.stride, tuple(args.classes), params, args.workers)
    out = {**params, **fit_rows(rows, params)}
    print(json.dumps(out, indent=1))
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
