"""``akkf scenes OUT --split train|val --profile easy|hard|dense``: build swarm scenes from Anti-UAV410 trajectories."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

__all__ = ("add_parser", "run")

DATA_ENV = "AKKF_ANTIUAV410"  # environment variable naming the Anti-UAV410 annotation folder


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
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Generate the scenes and print their names; returns the exit code."""
    from ..eval.scenes import generate_scenes
    from . import CommandError

    split_dir = (args.data or default_data_dir()) / args.split
    if not split_dir.is_dir():
        raise CommandError(f"Anti-UAV410 split folder not found: {split_dir} (set --data or ${DATA_ENV})")
    names = generate_scenes(args.out, split_dir, args.profile, args.n_scenes, seed=args.seed, n_frames=args.frames)
    print(f"wrote {len(names)} sequences to {args.out}: {', '.join(names)}")
    return 0
