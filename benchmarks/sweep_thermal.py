"""Choose thermal detector settings on train videos: fit on one half, score detections on the other.

For each candidate setting (a JSON object of :class:`ThermalParams` fields), the confidence and box calibration are
fitted (``fit_thermal_detector.py``) on the even-numbered train videos with that setting's own blobs, and the fitted
detector is scored frame by frame on the odd-numbered ones: detections scored at least ``--conf`` (the
``track_high_thresh`` of ``akkf.yaml``) are matched one to one to the drone labels at IoU >= 0.5, greedily by IoU.
Columns: recall, precision, mean IoU of the matches and MODA = 1 - (FP + FN) / labels, the detection part of MOTA.
With ``--track TRACKER`` the fitted detector also runs through that tracker on the odd-numbered videos, as
``akkf track`` would, and the table gains its HOTA, HOTA0, MOTA, IDF1 and false-positive rows per frame (TrackEval).
The val videos are not read. ``{"dwell_hold": 1e9}`` is the detector without its dwell feature.

    python benchmarks/sweep_thermal.py ../shared/data/svanstrom_ir/train '{}' '{"noise_floor": 1.5}' ... [--out F.md]
        [--track akkf.yaml]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from _report import provenance
from bench_hotspot import iou_matrix
from fit_thermal_detector import WEIGHTS, collect_sequences, fit_rows

from akkf_plugin.detectors.thermal import ThermalDetector, ThermalParams
from akkf_plugin.eval.video import find_labelled_videos, read_frames, read_gt

FIELDS = (*WEIGHTS, "a_w", "b_w", "a_h", "b_h", "d_x", "d_y")  # what fit_rows fits


def score_sequence(seq: Path, params: dict, conf: float, classes: tuple[int, ...]) -> np.ndarray:
    """``(TP, FP, FN, sum of matched IoU)`` of the detector on one labelled video."""
    gt = read_gt(seq, classes)
    det = ThermalDetector(ThermalParams(**params))
    tp = fp = fn = 0
    iou_sum = 0.0
    for f, frame in enumerate(read_frames(seq), 1):
        d = det(frame, conf=conf)[:, :4]
        g = gt[gt[:, 0] == f][:, 2:6]
        labels = np.column_stack([g[:, :2], g[:, :2] + g[:, 2:]])
        matched = _greedy_matches(d, labels)
        tp += len(matched)
        fp += len(d) - len(matched)
        fn += len(labels) - len(matched)
        iou_sum += float(sum(matched))
    return np.array([tp, fp, fn, iou_sum])


def _greedy_matches(a: np.ndarray, b: np.ndarray, thresh: float = 0.5) -> list[float]:
    """IoUs of the one-to-one greedy matches (highest IoU first) of boxes ``a`` and ``b`` at IoU >= ``thresh``."""
    if not len(a) or not len(b):
        return []
    iou = iou_matrix(a, b)
    used_a, used_b, out = set(), set(), []
    for k in np.argsort(-iou, axis=None):
        i, j = divmod(int(k), iou.shape[1])
        if iou[i, j] < thresh:
            break
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(j)
            out.append(float(iou[i, j]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", type=Path, help="folder of labelled videos (the train split)")
    ap.add_argument("settings", nargs="+", help="JSON objects of ThermalParams fields, e.g. '{\"noise_floor\": 1.5}'")
    ap.add_argument("--conf", type=float, default=0.25)
    ap.add_argument("--classes", type=int, nargs="+", default=[1])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="also write the table (markdown) here")
    ap.add_argument("--track", default=None, help="also track with this tracker config and score it (e.g. akkf.yaml)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    seqs = find_labelled_videos(args.data)
    fit_half, score_half = seqs[0::2], seqs[1::2]
    classes = tuple(args.classes)
    tracked = ["HOTA", "HOTA0", "MOTA", "IDF1", "FP/frame"] if args.track else []
    lines = ["| setting | recall | precision | mean IoU | MODA | " + "".join(f"{c} | " for c in tracked) + "fitted |",
             "|---|---:|---:|---:|---:|" + "---:|" * len(tracked) + "---|"]
    for spec in args.settings:
        setting = json.loads(spec)
        fitted = fit_rows(collect_sequences(fit_half, classes, setting, args.workers), setting)
        params = {**setting, **{k: fitted[k] for k in FIELDS}}
        jobs = [(s, params, args.conf, classes) for s in score_half]
        with ProcessPoolExecutor(args.workers) as pool:
            tp, fp, fn, iou_sum = np.sum(list(pool.map(score_sequence, *zip(*jobs, strict=True))), axis=0)
        scores = track_scores(score_half, params, args.track, classes, args.workers) if args.track else []
        track = "".join(f"{v} | " for v in scores)
        lines.append(f"| `{json.dumps(setting)}` | {tp / (tp + fn):.4f} | {tp / (tp + fp):.4f} | {iou_sum / tp:.4f} | "
                     f"{1 - (fp + fn) / (tp + fn):.4f} | {track}`{json.dumps({k: fitted[k] for k in FIELDS})}` |")
        print(lines[-1], flush=True)
    table = "\n".join([f"Fit on {len(fit_half)} even-numbered, scored on {len(score_half)} odd-numbered videos of "
                       f"{args.data}" + (f", tracked with {args.track}" if args.track else "")
                       + f" ({provenance(time.perf_counter() - t0)}).", "", *lines])
    print(table)
    if args.out:
        args.out.write_text(table + "\n")


def track_scores(seqs: list[Path], params: dict, tracker: str, classes: tuple[int, ...], workers: int) -> list[str]:
    """HOTA, HOTA0, MOTA, IDF1 (percent) and FP rows per frame of detector ``params`` + ``tracker`` on ``seqs``."""
    from akkf_plugin.eval.evaluate import TrackerSetting, evaluate
    from akkf_plugin.eval.video import prepare_detections

    with tempfile.TemporaryDirectory() as tmp:
        videos = Path(tmp) / "videos"
        videos.mkdir()
        for s in seqs:
            (videos / s.name).symlink_to(s.resolve(), target_is_directory=True)
        dets = prepare_detections(videos, Path(tmp) / "dets", "hotspot", detector_kwargs=params, classes=classes,
                                  workers=workers, progress=False)
        r = evaluate(dets, [TrackerSetting.of(tracker)], workers=workers, progress=False)[tracker]
    return [f"{100 * r[k]:.1f}" for k in ("HOTA", "HOTA0", "MOTA", "IDF1")] + [f"{r['FP'] / r['frames']:.3f}"]


if __name__ == "__main__":
    main()
