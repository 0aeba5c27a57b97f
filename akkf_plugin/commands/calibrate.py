"""``akkf calibrate DATA --out cal.json``: fit the thermal detector's box calibration to a dataset's labels."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from . import positive_int
from ._data import add_detector_args_arg, detector_args

__all__ = ("add_parser", "run")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``calibrate`` subcommand."""
    p = subparsers.add_parser(
        "calibrate", help="fit the thermal detector's box calibration to labelled videos; write a detector config",
        description="Run the thermal (hotspot) detector over every labelled video of DATA (<seq>/gt/gt.txt with "
                    "<seq>/<seq>.mp4 or <seq>/img1/), pair each label with the blob inside it and fit the box "
                    "calibration (label side = a * blob side + b, centre offset). The config written to --out is "
                    "what akkf track / akkf eval --detector-args and ThermalDetector.from_config take.")
    p.add_argument("data", type=Path, help="folder of labelled sequences (use the train split)")
    p.add_argument("--out", type=Path, required=True, help="detector config to write (JSON)")
    add_detector_args_arg(p)
    p.add_argument("--classes", type=int, nargs="+", default=[1],
                   help="label classes fitted, column 8 of gt.txt (default: 1 = drone); 0 = all")
    p.add_argument("--max-frames", type=positive_int, default=None, help="frames read per video (default: all)")
    p.add_argument("--workers", type=positive_int, default=2, help="parallel processes (default: %(default)s)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Fit, write the config, print it; returns the exit code."""
    from ..detectors.thermal.presets import write_detector_config
    from ..eval.calibrate import fit_calibration
    from . import CommandError

    if not args.data.is_dir():
        raise CommandError(f"data folder not found: {args.data}")
    classes = None if 0 in args.classes else args.classes
    try:
        result = fit_calibration(args.data, classes, detector_args(args), workers=args.workers,
                                 max_frames=args.max_frames)
    except (FileNotFoundError, TypeError, ValueError) as e:
        raise CommandError(str(e)) from None
    write_detector_config(args.out, result["args"], result["about"])
    print(json.dumps(result["args"]))
    print(f"fitted on {result['about']['pairs']} blob-label pairs of {result['about']['sequences']} videos; median "
          f"label / blob side {result['about']['median_label_over_blob']}; written to {args.out} "
          f"(akkf track --detector-args {args.out})")
    return 0
