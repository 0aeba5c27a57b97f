"""Speed and detection quality of the weight-free hot-spot detector on the synthetic thermal swarm clips.

Speed: frames per second of ``HotSpotDetector()(frame)`` on 640x512 frames (one process, OpenCV's own threads).
Quality: recall and precision against the clips' ground truth, with one-to-one (Hungarian) matching either by
IoU >= 0.3 or by centre distance <= 4 px (boxes of tiny targets are ~10 px, so IoU is harsh on 1-px offsets).

    python benchmarks/bench_hotspot.py [--frames 90] [--repeat 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from akkf_plugin.detectors import HotSpotDetector
from akkf_plugin.synthetic import make_swarm_clip

CLIPS = {  # name -> make_swarm_clip arguments
    "demo (seed 0)": {"seed": 0},
    "noisy (sigma 5, 3 sparkles/frame)": {"seed": 1, "noise": 5.0, "sparkles": 3.0},
    "many (12 targets)": {"seed": 2, "n_targets": 12},
}


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of (N, 4) and (M, 4) xyxy boxes -> (N, M)."""
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=2)
    area = lambda x: np.prod(x[:, 2:] - x[:, :2], axis=1)  # noqa: E731
    return inter / (area(a)[:, None] + area(b)[None] - inter)


def matches(gt_xyxy: np.ndarray, det_xyxy: np.ndarray, mode: str) -> int:
    """Number of one-to-one matches (Hungarian) under IoU >= 0.3 or centre distance <= 4 px."""
    if not len(gt_xyxy) or not len(det_xyxy):
        return 0
    if mode == "iou":
        score = iou_matrix(gt_xyxy, det_xyxy)
        ok = score >= 0.3
        cost = 1 - score
    else:
        gc, dc = (gt_xyxy[:, :2] + gt_xyxy[:, 2:]) / 2, (det_xyxy[:, :2] + det_xyxy[:, 2:]) / 2
        cost = np.linalg.norm(gc[:, None] - dc[None], axis=2)
        ok = cost <= 4.0
    r, c = linear_sum_assignment(np.where(ok, cost, 1e6))
    return int(ok[r, c].sum())


def quality(clip, detector) -> dict:
    """Recall / precision of the detector over a clip, by IoU and by centre distance."""
    n_gt = n_det = 0
    hits = {"iou": 0, "centre": 0}
    for f, frame in enumerate(clip.frames, 1):
        d = detector(frame)
        g = clip.gt_in_frame(f)
        gx = np.column_stack([g[:, 2:4], g[:, 2:4] + g[:, 4:6]])
        n_gt, n_det = n_gt + len(g), n_det + len(d)
        for mode in hits:
            hits[mode] += matches(gx, d[:, :4], mode)
    out = {"gt": n_gt, "detections": n_det}
    for mode, h in hits.items():
        out[f"recall_{mode}"], out[f"precision_{mode}"] = h / max(n_gt, 1), h / max(n_det, 1)
    return out


def speed(frames: np.ndarray, detector, repeat: int) -> dict:
    """Median and best frames per second over ``repeat`` passes of all frames."""
    detector(frames[0])  # warm-up
    fps = []
    for _ in range(repeat):
        t = time.perf_counter()
        for frame in frames:
            detector(frame)
        fps.append(len(frames) / (time.perf_counter() - t))
    med = float(np.median(fps))
    return {"fps_median": med, "fps_best": float(max(fps)), "ms_per_frame": 1e3 / med}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=90)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    detector = HotSpotDetector()
    print(f"hot-spot detector, {platform.processor() or platform.machine()}, OpenCV {cv2.__version__} "
          f"({cv2.getNumThreads()} threads), params: {detector.params}")
    report = {}
    print(f"{'clip':<36}{'FPS':>8}{'ms':>7}{'recall@IoU.3':>14}{'prec@IoU.3':>12}{'recall@4px':>12}{'prec@4px':>10}")
    for name, kw in CLIPS.items():
        clip = make_swarm_clip(n_frames=args.frames, **kw)
        row = {**speed(clip.frames, detector, args.repeat), **quality(clip, detector)}
        report[name] = row
        print(f"{name:<36}{row['fps_median']:8.0f}{row['ms_per_frame']:7.2f}{row['recall_iou']:14.3f}"
              f"{row['precision_iou']:12.3f}{row['recall_centre']:12.3f}{row['precision_centre']:10.3f}")
    print("precision counts the clips' sparkles (real one-frame hot spots that are no targets) as false positives")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
