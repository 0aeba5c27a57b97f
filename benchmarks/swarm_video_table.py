"""Dense thermal swarm videos rendered from real MultiUAV layouts: the pipeline, two box calibrations, three trackers.

Renders (``akkf_plugin.eval.render``) the ``multiuav_layouts`` sequences with at least ``--min-targets`` drones a frame,
their first ``--frames`` frames, under a clear sky and under clouds with a camera pan and shake: the ``val`` ones to
score, a few ``train`` ones to fit the box calibration on (``akkf calibrate``'s
:func:`~akkf_plugin.eval.calibrate.fit_calibration`). The thermal detector runs once per calibration (the shipped
default: none; fitted on train), then ``akkf.yaml``, stock BoT-SORT and BoT-SORT with its camera-motion compensation off
(``gmc_method: none``: its sparse optical flow finds its corners on the drones over a bare sky) track the same
detections, scored by TrackEval against the layouts (track states of a baseline tracker taken as ground truth: the
identity scores reward fragmenting, ``multiuav_layouts/README.md``; HOTA and MOTA rest mostly on the positions). Then
each tracker's HOTA per video, and the last lines are ``akkf.yaml`` - each BoT-SORT in HOTA with its 95 % paired
bootstrap interval over the sequences. Nothing is typed by hand.

    python benchmarks/swarm_video_table.py [--frames 120] [--train 3] [--workers 2] [--keep DIR]
        [--detector-args '{"fine_kernel": 9}']   # other detector settings, in both rows and in the fit
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")

from _report import provenance  # noqa: E402

from akkf_plugin.detectors.thermal.presets import detector_config  # noqa: E402
from akkf_plugin.eval.calibrate import fit_calibration  # noqa: E402
from akkf_plugin.eval.compare import paired_bootstrap  # noqa: E402
from akkf_plugin.eval.evaluate import TrackerSetting, evaluate  # noqa: E402
from akkf_plugin.eval.render import generate_video_scenes  # noqa: E402
from akkf_plugin.eval.video import prepare_detections  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
LAYOUTS = REPO.parent / "shared" / "data" / "multiuav_layouts"
FRAMES = 120  # frames per sequence by default (the sequences have 710-750)
BOTSORT_NO_GMC = "botsort.yaml gmc none"


def add_render_args(ap: argparse.ArgumentParser) -> None:
    """The rendering, fitting and detector options (this script's and ``coasting_check.py``'s)."""
    ap.add_argument("--layouts", type=Path, default=LAYOUTS)
    ap.add_argument("--frames", type=int, default=FRAMES, help="frames per sequence (default: %(default)s)")
    ap.add_argument("--min-targets", type=float, default=30.0)
    ap.add_argument("--backgrounds", nargs="+", default=["sky", "clouds-pan"])
    ap.add_argument("--train", type=int, default=3, help="train layouts rendered to fit the calibration on")
    ap.add_argument("--train-frames", type=int, default=60)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--detector-args", default=None,
                    help="thermal detector settings (a JSON object, preset or file) for both rows and the fit")


def render_and_fit(root: Path, args: argparse.Namespace) -> tuple[list[str], list[str], dict, dict]:
    """Render the val and train videos under ``root`` and fit the box calibration on train.

    Returns the val and train sequence names, the detector settings of ``--detector-args`` and the fit.
    """
    bgs = tuple(args.backgrounds)
    val = generate_video_scenes(root / "val", args.layouts / "val", "multiuav", bgs, 99, args.frames, args.seed,
                                min_targets=args.min_targets)
    train = generate_video_scenes(root / "train", args.layouts / "train", "multiuav", bgs, args.train,
                                  args.train_frames, args.seed + 1, min_targets=args.min_targets)
    base = detector_config(args.detector_args) if args.detector_args else {}
    fitted = fit_calibration(root / "train", params=base, workers=args.workers)
    print(f"rendered {len(val)} val and {len(train)} train sequences; calibration fitted on train: "
          f"{fitted['args']} ({fitted['about']['pairs']} pairs, median label / blob side "
          f"{fitted['about']['median_label_over_blob']})", flush=True)
    return val, train, base, fitted


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_render_args(ap)
    ap.add_argument("--keep", type=Path, default=None, help="keep the rendered videos and detections here")
    args = ap.parse_args()
    t0 = time.perf_counter()
    root = Path(tempfile.mkdtemp(prefix="akkf_swarm_")) if args.keep is None else args.keep
    try:
        bgs = tuple(args.backgrounds)
        val, train, base, fitted = render_and_fit(root, args)
        settings = [TrackerSetting.of("akkf.yaml"), TrackerSetting.of("botsort.yaml"),
                    TrackerSetting.of("botsort.yaml", BOTSORT_NO_GMC, gmc_method="none")]
        results = {}
        for name, kwargs in (("default (none)", base), ("fitted on train", fitted["args"])):
            det = prepare_detections(root / "val", root / "det" / name.split()[0], "hotspot", detector_kwargs=kwargs,
                                     workers=args.workers, progress=False)
            results[name] = evaluate(det, settings, workers=args.workers, progress=False)
        frames = next(iter(results.values()))["akkf.yaml"]["frames"]
        lines = [f"Dense swarm videos: {len(val)} val sequences ({', '.join(val)}), {frames} frames 640x512, "
                 f"rendered from multiuav_layouts val (>= {args.min_targets:g} drones a frame), backgrounds "
                 f"{', '.join(bgs)}; box calibration fitted on {len(train)} rendered train sequences "
                 f"({provenance(time.perf_counter() - t0)}). `python benchmarks/swarm_video_table.py"
                 f"{' --frames ' + str(args.frames) if args.frames != FRAMES else ''}"
                 f"{' --detector-args ' + repr(args.detector_args) if args.detector_args else ''}`.", "",
                 "| box calibration | tracker | HOTA | HOTA0 | MOTA | IDF1 | IDSW | FP | FN |",
                 "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
        for cal, res in results.items():
            for tracker, r in res.items():
                lines.append(f"| {cal} | {tracker} | {100 * r['HOTA']:.1f} | {100 * r['HOTA0']:.1f} | "
                             f"{100 * r['MOTA']:.1f} | {100 * r['IDF1']:.1f} | {r['IDSW']} | {r['FP']} | {r['FN']} |")
        seqs = sorted(next(iter(results.values()))["akkf.yaml"]["per_sequence"])
        lines += ["", "HOTA per video:", "",
                  "| box calibration | tracker | " + " | ".join(s.removeprefix("MultiUAV-") for s in seqs) + " |",
                  "|---|---|" + "---:|" * len(seqs)]
        for cal, res in results.items():
            for tracker, r in res.items():
                lines.append(f"| {cal} | {tracker} | "
                             + " | ".join(f"{100 * r['per_sequence'][s]['HOTA']:.1f}" for s in seqs) + " |")
        lines.append("")
        for cal, res in results.items():
            for baseline in ("botsort.yaml", BOTSORT_NO_GMC):
                diff = paired_bootstrap(res["akkf.yaml"], res[baseline])
                lines.append(f"HOTA akkf.yaml - {baseline}, {cal} calibration, same detections: {diff}")
        print("\n".join(lines))
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
