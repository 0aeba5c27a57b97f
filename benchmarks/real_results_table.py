"""Regenerate ``docs/results_real.md``: detector + tracker pipelines on real labelled thermal videos (``val``).

For each detector (the thermal ``hotspot`` detector, the default of ``akkf track``, and the earlier single-frame
``tophat`` one) the detector runs once over every frame of every video, then each tracker runs on those detections
with the frames (camera-motion compensation as in ``akkf track``), scored with TrackEval against the drone labels.
Columns: HOTA, HOTA0, MOTA, IDF1 (percent), IDSW, FP and FN rows, FP rows per frame. The README's table between
``<!-- real -->`` markers is replaced by this one. Nothing in the file is typed by hand.

    python benchmarks/real_results_table.py [--data ../shared/data/svanstrom_ir/val] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")

from _report import provenance, write_block  # noqa: E402

from akkf_plugin.eval.evaluate import TrackerSetting, evaluate  # noqa: E402
from akkf_plugin.eval.video import prepare_detections  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PIPELINES = (
    ("hotspot", "akkf.yaml", "default `akkf track`: hotspot + akkf.yaml"),
    ("hotspot", "botsort.yaml", "hotspot + Ultralytics BoT-SORT"),
    ("hotspot", "bytetrack.yaml", "hotspot + Ultralytics ByteTrack"),
    ("tophat", "akkf.yaml", "old detector (tophat) + akkf.yaml"),
    ("tophat", "botsort.yaml", "old detector (tophat) + BoT-SORT"),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "svanstrom_ir" / "val")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "results_real.md")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for detector in dict.fromkeys(d for d, _, _ in PIPELINES):
            det_dir = prepare_detections(args.data, Path(tmp) / detector, detector, workers=args.workers)
            trackers = [(t, label) for d, t, label in PIPELINES if d == detector]
            res = evaluate(det_dir, [TrackerSetting.of(t, label=label) for t, label in trackers],
                           workers=args.workers)
            rows.extend(res.items())
    n_frames = rows[0][1]["frames"]  # every pipeline tracks the same videos
    n_videos = len(_seqs(args.data))
    lines = [f"Real thermal drone videos: {args.data.name} split of svanstrom_ir, {n_videos} videos, "
             f"{n_frames} frames, 320x256; drone labels only ({provenance(time.perf_counter() - t0)}). "
             "`python benchmarks/real_results_table.py`.",
             "", "| pipeline | HOTA | HOTA0 | MOTA | IDF1 | IDSW | FP | FN | FP/frame |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for label, r in rows:
        lines.append(f"| {label} | {100 * r['HOTA']:.1f} | {100 * r['HOTA0']:.1f} | {100 * r['MOTA']:.1f} | "
                     f"{100 * r['IDF1']:.1f} | {r['IDSW']} | {r['FP']} | {r['FN']} | {r['FP'] / r['frames']:.3f} |")
    table = "\n".join(lines)
    args.out.write_text("# Pipelines on real thermal video\n\n" + table + "\n")
    write_block("real", table)
    print(table)


def _seqs(data: Path):
    from akkf_plugin.eval.video import find_labelled_videos

    return find_labelled_videos(data)


if __name__ == "__main__":
    main()
