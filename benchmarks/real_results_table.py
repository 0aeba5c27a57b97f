"""Regenerate ``docs/results_real.md``: detector + tracker pipelines on real labelled thermal videos (``val``).

For each detector (the thermal ``hotspot`` detector, the default of ``akkf track``; the same detector as it was
released before its 16 px noise scale, ``PREVIOUS_HOTSPOT``; and the earlier single-frame ``tophat`` one) the
detector runs once over every frame of every video, then each tracker runs on those detections with the frames
(camera-motion compensation as in ``akkf track``), scored with TrackEval against the drone labels. Columns: HOTA,
HOTA0, MOTA, IDF1 (percent), IDSW, FP and FN rows, FP rows per frame, and the HOTA difference to the default
pipeline with its 95% paired bootstrap interval over the videos (``~0``: the interval contains 0). Nothing in the file
is typed by hand. The README's small table (between ``<!-- real -->`` markers) is then cut from it;
``--sync-readme`` does only that, measuring nothing.

    python benchmarks/real_results_table.py [--data ../shared/data/svanstrom_ir/val] [--workers 2]
    python benchmarks/real_results_table.py --sync-readme
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")

from _report import provenance, sync_readme  # noqa: E402

from akkf_plugin.detectors.thermal.presets import detector_config  # noqa: E402
from akkf_plugin.eval.compare import paired_bootstrap  # noqa: E402
from akkf_plugin.eval.evaluate import TrackerSetting, evaluate  # noqa: E402
from akkf_plugin.eval.video import prepare_detections  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
# the thermal detector's settings as released up to 2026-12-18 (4cb9a47): the 32 px fine noise scale and the weights
# fitted with it (run with today's code, which takes the box core on the contrast), on the core's pixel extent
PREVIOUS_HOTSPOT = {"fine_tile": 32, "c0": -7.1627, "c_s": 2.8563, "c_m": 0.1769, "c_d": -4.1434, "a_w": 1.0373,
                    "b_w": 8.9606, "a_h": 0.8815, "b_h": 7.4538, "d_x": 1.0066, "d_y": 0.8681, "box_moments": False}
# the svanstrom_ir labels are loose: the hotspot detector with the box calibration fitted to them (its preset)
DETECTORS = {"hotspot": ("hotspot", detector_config("svanstrom_ir")), "previous hotspot": ("hotspot", PREVIOUS_HOTSPOT),
             "tophat": ("tophat", {}), "hotspot, no calibration": ("hotspot", {})}
# (detector, tracker, tracker key overrides, label); the first row is the baseline of the HOTA differences
PIPELINES = (
    ("hotspot", "akkf.yaml", {}, "hotspot (`--detector-args svanstrom_ir`) + akkf.yaml"),
    ("hotspot, no calibration", "akkf.yaml", {},
     "default `akkf track` (hotspot, boxes from the blob cores, no calibration) + akkf.yaml"),
    ("hotspot", "akkf.yaml", {"coast_frames": 4},
     "hotspot + akkf.yaml, `coast_frames: 4` (the default up to 2026-12-24)"),
    ("hotspot", "botsort.yaml", {}, "hotspot + Ultralytics BoT-SORT"),
    ("hotspot", "bytetrack.yaml", {}, "hotspot + Ultralytics ByteTrack"),
    ("previous hotspot", "akkf.yaml", {}, "previous hotspot (32 px noise scale) + akkf.yaml"),
    ("tophat", "akkf.yaml", {}, "old detector (tophat) + akkf.yaml"),
    ("tophat", "botsort.yaml", {}, "old detector (tophat) + BoT-SORT"),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "svanstrom_ir" / "val")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "results_real.md")
    ap.add_argument("--sync-readme", action="store_true",
                    help="measure nothing: only rewrite the README's small table from the existing docs page")
    args = ap.parse_args()
    if args.sync_readme:
        sync_readme("real")
        return
    t0 = time.perf_counter()
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for detector in DETECTORS:
            model, kwargs = DETECTORS[detector]
            det_dir = prepare_detections(args.data, Path(tmp) / detector.replace(" ", "_"), model,
                                         detector_kwargs=kwargs, workers=args.workers)
            settings = [TrackerSetting.of(t, label=label, **over) for d, t, over, label in PIPELINES if d == detector]
            results.update(evaluate(det_dir, settings, workers=args.workers))
    rows = [(label, results[label]) for *_, label in PIPELINES]
    base = rows[0][1]
    n_frames = base["frames"]  # every pipeline tracks the same videos
    n_videos = len(_seqs(args.data))
    lines = [f"Real thermal drone videos: {args.data.name} split of svanstrom_ir, {n_videos} videos, "
             f"{n_frames} frames, 320x256; drone labels only ({provenance(time.perf_counter() - t0)}). "
             "`python benchmarks/real_results_table.py`.",
             "", "| pipeline | HOTA | HOTA0 | MOTA | IDF1 | IDSW | FP | FN | FP/frame | ΔHOTA vs first row [95% CI] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for i, (label, r) in enumerate(rows):
        diff = str(paired_bootstrap(r, base)) if i else "baseline"
        lines.append(f"| {label} | {100 * r['HOTA']:.1f} | {100 * r['HOTA0']:.1f} | {100 * r['MOTA']:.1f} | "
                     f"{100 * r['IDF1']:.1f} | {r['IDSW']} | {r['FP']} | {r['FN']} | {r['FP'] / r['frames']:.3f} | "
                     f"{diff} |")
    table = "\n".join(lines)
    args.out.write_text("# Pipelines on real thermal video\n\n" + table + "\n")
    print(table)
    if args.out.resolve() == (REPO / "docs" / "results_real.md").resolve():
        sync_readme("real")


def _seqs(data: Path):
    from akkf_plugin.eval.video import find_labelled_videos

    return find_labelled_videos(data)


if __name__ == "__main__":
    main()
