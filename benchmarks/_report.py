"""Shared by the benchmark scripts: the provenance line of a generated table and writing it into the README."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def git_state() -> str:
    """Short commit of HEAD, with " with uncommitted changes" if tracked files differ; "unknown commit" outside git.

    A copy of the tree run outside git (a snapshot, so the working tree can change meanwhile) names the commit it
    was taken from in ``AKKF_SNAPSHOT_OF``.
    """
    if os.environ.get("AKKF_SNAPSHOT_OF"):
        return f"{os.environ['AKKF_SNAPSHOT_OF']} (run from a snapshot of it)"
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


def write_block(name: str, text: str, path: Path = REPO / "README.md") -> bool:
    """Replace what stands between ``<!-- name -->`` and ``<!-- /name -->`` in ``path`` by ``text``.

    Returns False (and writes nothing) when the file lacks either marker.
    """
    begin, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    current = path.read_text()
    if begin not in current or end not in current:
        return False
    head, rest = current.split(begin, 1)
    path.write_text(head + begin + "\n" + text + "\n" + end + rest.split(end, 1)[1])
    return True
