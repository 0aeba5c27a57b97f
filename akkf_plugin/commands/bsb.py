"""``akkf bsb --data ROOT``: BSB test-protocol submission files (first-frame-initialized tracking).

Reads ``ROOT/TestImages/<seq>/`` (or ``<seq>.mp4``) and ``ROOT/TestLabels_FirstFrameOnly/<seq>.txt``, tracks each
sequence with frame 1 initialized from its labels (IDs kept), and writes ``<seq>.txt`` rows ``frame,id,x,y,w,h,1,1,1``
plus a flat ``submission.zip`` into ``--out``. Every detector runs frame by frame through the tracker here (YOLO as
a predictor), because frame 1 must come from the labels rather than from the model.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import CommandError

__all__ = ("add_parser", "run")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``bsb`` subcommand."""
    from .track import add_model_args

    p = subparsers.add_parser(
        "bsb", help="BSB submission: first-frame-initialized tracking of TestImages, <seq>.txt files and a zip",
        description="Track every test sequence with frame 1 taken from TestLabels_FirstFrameOnly (IDs kept) and "
                    "write one <seq>.txt (frame,id,x,y,w,h,1,1,1) per sequence and a flat zip.")
    p.add_argument("--data", type=Path, default=None,
                   help="folder holding TestImages/ and TestLabels_FirstFrameOnly/")
    p.add_argument("--images", type=Path, default=None, help="test frames folder (default: DATA/TestImages)")
    p.add_argument("--labels", type=Path, default=None,
                   help="first-frame labels folder (default: DATA/TestLabels_FirstFrameOnly)")
    add_model_args(p)
    p.add_argument("--out", type=Path, default=Path("runs/akkf/bsb"), help="output folder (default: %(default)s)")
    p.add_argument("--zip", default="submission.zip", help="zip file name in --out ('' for none; default: %(default)s)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=run)
    return p


def _folders(args: argparse.Namespace) -> tuple[Path, Path]:
    if args.data is None and (args.images is None or args.labels is None):
        raise CommandError("give --data ROOT, or both --images and --labels")
    images = args.images or args.data / "TestImages"
    labels = args.labels or args.data / "TestLabels_FirstFrameOnly"
    for what, p in (("test images", images), ("first-frame labels", labels)):
        if not p.is_dir():
            raise CommandError(f"{what} folder not found: {p}")
    return images, labels


def run(args: argparse.Namespace) -> int:
    """Track all sequences and write the submission; prints one line per sequence and the zip's path."""
    from ultralytics.utils import TQDM

    from ..bsb_submission import find_sequences, read_first_frame_labels, track_sequence, write_submission
    from ..detectors import iter_source, model_kind
    from ..runner import build_tracker
    from ._data import load_detector_with_args
    from .track import _imgsz, resolve_tracker_arg

    images, labels_dir = _folders(args)
    tracker_path = resolve_tracker_arg(args.tracker)
    seqs = find_sequences(images)
    labels = {}
    for seq in seqs:
        try:
            labels[seq] = read_first_frame_labels(labels_dir / f"{seq}.txt")
        except ValueError as e:
            raise CommandError(str(e)) from None
    # BSB frames are 640x512 swarms of ~10 px targets: without --model, the single-frame top-hat detector (the thermal
    # hotspot detector is fitted on single-drone 320x256 footage, and BSB sequences can be short)
    model = "tophat" if args.model is None else args.model
    try:
        kind = model_kind(model)
    except ValueError as e:
        raise CommandError(str(e)) from None
    kw = {"device": args.device} if args.device is not None and kind not in ("hotspot", "tophat") else {}
    detector = load_detector_with_args(args, model, imgsz=_imgsz(args.imgsz), **kw)
    tracker = build_tracker(tracker_path)
    rows = {}
    bar = TQDM(seqs.items(), total=len(seqs), desc="akkf bsb", unit="seq", disable=args.no_progress, file=sys.stderr)
    for seq, path in bar:
        if callable(getattr(detector, "reset", None)):
            detector.reset()  # a stateful detector (background model) starts again on every sequence
        frames = (frame for _, frame, _ in iter_source(str(path)))
        rows[seq] = track_sequence(detector, tracker, frames, labels[seq], conf=args.conf)
    for seq, r in rows.items():
        print(f"{seq}: {int(r[:, 0].max())} frames, {len(set(r[:, 1]))} track IDs ({len(labels[seq])} from frame 1)")
    out = write_submission(rows, args.out, args.zip or None)
    print(f"wrote {len(rows)} sequence files to {args.out}" + (f" and {out}" if args.zip else ""))
    return 0
