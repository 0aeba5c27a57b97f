"""Shared by the benchmark scripts: provenance lines, generated blocks in docs/ pages, and the README's small tables.

Each measuring script writes its full table into a page under ``docs/`` (a whole page, or the block between
``<!-- name -->`` and ``<!-- /name -->`` markers, :func:`write_block`). The README's small tables (swarm
scenes, real thermal video, speed beside the compiled peers) are cut from those pages by :data:`README_TABLES`, without
measuring anything:

    python benchmarks/_report.py                 # rewrite all the README tables from the docs pages
    python benchmarks/_report.py real peers      # only these
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = REPO / "docs"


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


def read_block(name: str, path: Path) -> str:
    """What stands between ``<!-- name -->`` and ``<!-- /name -->`` in ``path``, stripped; ValueError without them."""
    begin, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    current = path.read_text()
    if begin not in current or end not in current:
        raise ValueError(f"{path} has no {begin} ... {end} markers")
    return current.split(begin, 1)[1].split(end, 1)[0].strip()


def write_block(name: str, text: str, path: Path) -> bool:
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


class Tee:
    """A stdout that prints as usual and keeps what was printed (for a script's output quoted in a docs page)."""

    def __init__(self, stream) -> None:
        self.stream, self.parts = stream, []

    def write(self, s: str) -> int:
        self.parts.append(s)
        return self.stream.write(s)

    def flush(self) -> None:
        self.stream.flush()

    def text(self) -> str:
        return "".join(self.parts)


def output_block(command: str, seconds: float, output: str) -> str:
    """A script's printed output as a docs block: the command and its provenance line, then the output verbatim."""
    return f"`{command}` ({provenance(seconds)}):\n\n```\n{output.rstrip()}\n```"


def record_run(block: str, script: str, measure, args: argparse.Namespace, page: Path = DOCS / "speed.md") -> bool:
    """Run ``measure(args)``, its output shown and kept; unless ``args.no_docs``, write it as ``block`` of ``page``.

    The block holds ``script`` with this run's arguments, the provenance line and the output. Returns whether written.
    """
    t0, tee = time.perf_counter(), Tee(sys.stdout)
    with contextlib.redirect_stdout(tee):
        measure(args)
    if args.no_docs:
        return False
    command = " ".join([f"python benchmarks/{script}", *sys.argv[1:]])
    write_block(block, output_block(command, time.perf_counter() - t0, tee.text()), page)
    return True


def table_rows(text: str) -> list[list[str]]:
    """The cells of every markdown table row in ``text`` (header rows included, separator rows left out)."""
    rows = []
    for line in text.splitlines():
        if line.startswith("|") and not re.fullmatch(r"\|[-:| ]+\|", line.strip()):
            rows.append([cell.strip() for cell in line.strip().strip("|").split(" | ")])
    return rows


def first_table(text: str) -> str:
    """The lines of the first markdown table in ``text`` (its first run of lines that start with ``|``)."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return "\n".join(lines[start:end])


def _table(header: list[str], rows: list[list[str]], right_from: int = 1) -> str:
    align = ["---" if i < right_from else "---:" for i in range(len(header))]
    return "\n".join("| " + " | ".join(r) + " |" for r in (header, align, *rows))


# the trackers of docs/results.md the README shows, by the config in their label
SWARM_ROWS = ("akkf.yaml", "akkf_paper.yaml", "botsort.yaml", "bytetrack.yaml", "bm:botsort", "bm:bytetrack")


def swarm_summary(page: Path = DOCS / "results.md") -> str:
    """README table: HOTA and IDF1 per profile of :data:`SWARM_ROWS`, from ``benchmarks/results_table.py``'s page."""
    body = page.read_text()
    generated = next(line for line in body.splitlines() if line.startswith("Generated by "))
    profiles, values = [], {}
    for section in body.split("\n### ")[1:]:
        profile = section.split()[0]
        profiles.append(profile)
        header, *rows = table_rows(section)
        for row in rows:
            cells = dict(zip(header, row, strict=True))
            values.setdefault(cells["tracker"], {})[profile] = cells
    rows = []
    for key in SWARM_ROWS:
        label = next(lab for lab in values if lab.endswith(f"({key})"))
        rows.append([label] + [values[label][p][m].split(" ±")[0] for p in profiles for m in ("HOTA", "IDF1")])
    header = ["tracker"] + [f"{m} {p}" for p in profiles for m in ("HOTA", "IDF1")]
    return (f"{generated} HOTA and IDF1 in percent, over each profile's val scenes; full table (spread across scenes, "
            f"HOTA0, MOTA, IDSW, fps, more trackers): [docs/results.md](docs/results.md).\n\n" + _table(header, rows))


# the pipelines of docs/results_real.md the README shows, by the start of their label
REAL_ROWS = ("hotspot (`--detector-args svanstrom_ir`) + akkf.yaml", "hotspot + Ultralytics BoT-SORT",
             "hotspot + Ultralytics ByteTrack", "default `akkf track`")
REAL_COLUMNS = ("HOTA", "HOTA0", "MOTA", "IDF1", "FP/frame", "ΔHOTA vs first row [95% CI]")


def real_summary(page: Path = DOCS / "results_real.md") -> str:
    """README table: :data:`REAL_ROWS` x :data:`REAL_COLUMNS`, from ``benchmarks/real_results_table.py``'s page."""
    body = page.read_text()
    generated = next(line for line in body.splitlines() if line.startswith("Real thermal drone videos"))
    header, *rows = table_rows(body)
    by_label = {row[0]: dict(zip(header, row, strict=True)) for row in rows}
    picked = []
    for start in REAL_ROWS:
        label = next(lab for lab in by_label if lab.startswith(start))
        picked.append([label] + [by_label[label][c] for c in REAL_COLUMNS])
    return (f"{generated} Full table (IDSW, FP, FN, more pipelines): "
            f"[docs/results_real.md](docs/results_real.md).\n\n" + _table(["pipeline", *REAL_COLUMNS], picked))


# the columns of bench_peers.py's table the README shows
PEERS_COLUMNS = ("targets", "UL botsort", "UL akkf.yaml", "BoxMOT akkf", "BoxMOT C++ botsort", "UL akkf / C++ botsort",
                 "BoxMOT akkf / UL akkf")


def peers_summary(page: Path = DOCS / "speed.md") -> str:
    """README table: :data:`PEERS_COLUMNS` of ``bench_peers.py``'s table, from its block in ``page``."""
    block = read_block("peers", page)
    generated = block.split("\n", 1)[0]
    header, *rows = table_rows(first_table(block))  # the sizes' table (the stage tables follow it)
    picked = [[dict(zip(header, row, strict=True))[c] for c in PEERS_COLUMNS] for row in rows]
    return (f"{generated.rstrip(':')}. Ms per `update()`, each tracker's best pass (the median of its frames), on the "
            "same seeded swarm detections, GMC and ReID "
            "off; BoxMOT's C++ BoT-SORT is its native backend (`TrackerSpec(name, backend=\"cpp\")`). Full table "
            "and profiles: [docs/speed.md](docs/speed.md#against-the-compiled-trackers).\n\n"
            + _table(list(PEERS_COLUMNS), picked, right_from=0))


README_TABLES = {"swarm": swarm_summary, "real": real_summary, "peers": peers_summary}


def sync_readme(*names: str, readme: Path = README) -> None:
    """Rewrite the README's small tables ``names`` (default: all) from their docs pages; nothing is measured."""
    for name in names or README_TABLES:
        if not write_block(name, README_TABLES[name](), readme):
            raise ValueError(f"{readme} has no <!-- {name} --> ... <!-- /{name} --> markers")
        print(f"wrote the {name} table of {readme}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Rewrite the README's small tables from the full tables in docs/.")
    ap.add_argument("tables", nargs="*", help=f"any of {', '.join(README_TABLES)} (default: all)")
    ap.add_argument("--readme", type=Path, default=README)
    args = ap.parse_args(argv)
    unknown = sorted(set(args.tables) - set(README_TABLES))
    if unknown:
        ap.error(f"unknown table(s) {', '.join(unknown)}; choose from {', '.join(README_TABLES)}")
    sync_readme(*args.tables, readme=args.readme)
    return 0


if __name__ == "__main__":
    sys.exit(main())
