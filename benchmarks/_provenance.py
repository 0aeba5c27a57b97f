"""Provenance line for generated tables: code version (git commit, dirty or not), date, machine."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def git_state() -> str:
    """Short commit of HEAD, with " with uncommitted changes" if tracked files differ; "unknown commit" outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown commit"
    return head + (" with uncommitted changes" if dirty else "")


def provenance(seconds: float) -> str:
    """``code <commit>, <date>, <machine>, <cores> cores, <seconds> s``."""
    return (f"code {git_state()}, {datetime.date.today().isoformat()}, {platform.machine()}, {os.cpu_count()} cores, "
            f"{seconds:.0f} s")
