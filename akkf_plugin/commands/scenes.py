"""``akkf scenes OUT --split train|val --profile easy|hard|dense``: build swarm scenes from Anti-UAV410 trajectories.

``--video png|mp4`` renders thermal frames instead of simulated detections (:mod:`akkf_plugin.eval.render`), from the
real dense layouts of ``multiuav_layouts`` (``--layouts``) or from the Anti-UAV410 scenes of the profile.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

__all__ = ("add_parser", "run")

DATA_ENV = "AKKF_ANTIUAV410"  # environment variable naming the Anti-UAV410 annotation folder
LAYOUTS_DEFAULT = "../shared/data/multiuav_layouts"


def default_data_dir() -> Path:
    """``$AKKF_ANTIUAV410`` if set, else ``../shared/data/antiuav410`` (relative to the working directory)."""
    return Path(os.environ.get(DATA_ENV, "../shared/data/antiuav410"))


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``scenes`` subcommand."""
    from ..eval.profiles import PROFILES

    p = subparsers.add_parser(
        "scenes", help="build multi-UAV swarm scenes (MOTChallenge layout) from real Anti-UAV410 trajectories",
        description="Place several shrunk real UAV trajectories per 640x512 scene, write gt/gt.txt, seqinfo.ini "
                    "and det/det.txt from the seeded tiny-target detector model of the chosen profile.")
    p.add_argument("out", type=Path, help="output folder (one sub-folder per sequence)")
    p.add_argument("--split", choices=("train", "val"), default="val", help="trajectory split (default: %(default)s)")
    p.add_argument("--profile", choices=sorted(PROFILES), default="hard", help="profile (default: %(default)s)")
    p.add_argument("--n-scenes", type=int, default=8, help="number of scenes (default: %(default)s)")
    p.add_argument("--frames", type=int, default=None, help="frames per scene (default: the profile's)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    p.add_argument("--data", type=Path, default=None,
                   help=f"Anti-UAV410 annotation folder (default: ${DATA_ENV} or ../shared/data/antiuav410)")
    v = p.add_argument_group("thermal video (akkf_plugin.eval.render)")
    v.add_argument("--video", choices=("png", "mp4"), default=None,
                   help="render thermal frames with ground truth (img1/ PNG, 16-bit by default; or <seq>.mp4, "
                        "8-bit) instead of simulated detections; akkf eval / ablate / tune run the detector on them")
    v.add_argument("--layouts", type=Path, nargs="?", const=Path(LAYOUTS_DEFAULT), default=None,
                   help=f"render the real dense layouts of multiuav_layouts (default folder: {LAYOUTS_DEFAULT}) "
                        "instead of Anti-UAV410 scenes")
    v.add_argument("--background", nargs="+", default=["sky", "clouds-pan"],
                   help="named backgrounds, each layout rendered under each: sky, clouds-pan, horizon-pan "
                        "(default: sky clouds-pan)")
    v.add_argument("--bit-depth", type=int, choices=(8, 16), default=None, help="16 (png default) or 8 (mp4)")
    v.add_argument("--min-targets", type=float, default=0.0,
                   help="multiuav layouts with at least this many drones a frame on average (default: all)")
    v.add_argument("--render-args", default=None, metavar="JSON",
                   help='VideoModel fields as a JSON object, e.g. \'{"extent": 1.0, "contrast": [3, 30]}\'')
    p.set_defaults(func=run)
    return p


def run_video(args: argparse.Namespace) -> int:
    """Render thermal video scenes (``--video``); returns the exit code."""
    import json

    from ..eval.render import generate_video_scenes
    from . import CommandError

    try:
        fields = json.loads(args.render_args) if args.render_args else {}
    except json.JSONDecodeError as e:
        raise CommandError(f"--render-args is not valid JSON ({e.msg}): {args.render_args}") from None
    if not isinstance(fields, dict):
        raise CommandError(f"--render-args must be a JSON object, got: {args.render_args}")
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}
    fields.setdefault("bit_depth", args.bit_depth or (8 if args.video == "mp4" else 16))
    source, root = ("multiuav", args.layouts) if args.layouts is not None else ("antiuav410",
                                                                                 args.data or default_data_dir())
    split_dir = root / args.split
    if not split_dir.is_dir():
        raise CommandError(f"{source} split folder not found: {split_dir}")
    try:
        names = generate_video_scenes(args.out, split_dir, source, tuple(args.background), args.n_scenes,
                                      args.frames or 150, args.seed, args.video, args.profile, args.min_targets,
                                      **fields)
    except (FileNotFoundError, TypeError, ValueError) as e:
        raise CommandError(str(e)) from None
    print(f"wrote {len(names)} thermal video sequences to {args.out}: {', '.join(names)}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Generate the scenes and print their names; returns the exit code."""
    from ..eval.scenes import generate_scenes
    from . import CommandError

    if args.video is not None:
        return run_video(args)

    split_dir = (args.data or default_data_dir()) / args.split
    if not split_dir.is_dir():
        raise CommandError(f"Anti-UAV410 split folder not found: {split_dir} (set --data or ${DATA_ENV})")
    names = generate_scenes(args.out, split_dir, args.profile, args.n_scenes, seed=args.seed, n_frames=args.frames)
    print(f"wrote {len(names)} sequences to {args.out}: {', '.join(names)}")
    return 0
