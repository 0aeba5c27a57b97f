"""Arguments and checks shared by the commands that read a folder of MOT sequences (eval, ablate, tune)."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import CommandError

__all__ = ("add_sequence_args", "require_sequences")


def add_sequence_args(p: argparse.ArgumentParser, data_help: str) -> None:
    """``DATA_DIR``, ``--workers`` and ``--no-progress``."""
    p.add_argument("data_dir", type=Path, help=data_help)
    p.add_argument("--workers", type=int, default=2, help="parallel processes (default: %(default)s)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


def require_sequences(data_dir: Path) -> None:
    """Raise ``CommandError`` unless ``data_dir`` holds at least one sequence folder."""
    from ..eval.evaluate import find_sequences

    try:
        find_sequences(data_dir)
    except (FileNotFoundError, NotADirectoryError) as e:
        raise CommandError(str(e)) from None
