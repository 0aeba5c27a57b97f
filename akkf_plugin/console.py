"""Per-frame warnings, counted: one line per kind and a count, instead of one line per frame.

Some warnings come once per frame while a condition lasts: Ultralytics' camera-motion compensation (GMC) logs
``not enough matching points`` on every textureless frame (a clear sky in thermal video), and our trackers log
``dropped N detection(s) with NaN/inf ...`` on every frame of a stream of bad rows. Both go through Ultralytics'
logger (``logging.getLogger("ultralytics")``). A :class:`WarningTally` counts the records of :data:`KINDS` while it
is active and decides which are shown; other records pass untouched.

A tally is active inside ``with tally:``. While any is, one filter sits on Ultralytics' logger; it is removed when
the last one ends (nothing is muted at import or outside a run, and records outside :data:`KINDS` always pass). Each
record goes to the innermost active tally that does not ``defer``, else to the innermost one: the ``akkf`` commands
run in a tally whose summary they print at the end (:func:`summary_line`), each (tracker, sequence) job of
``akkf eval`` in its own, whose counts come back with the job's result, and the trackers of this package run each
frame's GMC and detection checks in their own deferring tally, which only decides when nothing else runs
(``yolo track tracker=akkf.yaml``, ``model.track``): it shows the first record of a kind and then the 10th, 100th,
1000th... with the count so far.

``verbose`` (the ``--verbose`` option of the ``akkf`` commands, or the environment variable ``AKKF_VERBOSE=1``, which
spawned workers inherit) shows every record, still counted.
"""

from __future__ import annotations

import logging
import os
import re
import threading
from collections import Counter
from collections.abc import Iterable, Mapping

__all__ = ("KINDS", "VERBOSE_ENV", "WarningTally", "active_tallies", "add_counts", "classify", "merge", "summary_line",
           "verbose")

VERBOSE_ENV = "AKKF_VERBOSE"
LOGGER_NAME = "ultralytics"  # Ultralytics' LOGGER (ultralytics.utils.LOGGING_NAME); our trackers log through it too

# kind: (pattern of the message, what the summary says). The GMC messages are those of ultralytics/trackers/utils/
# gmc.py and byte_tracker.py; the last is ours (integrations/ultralytics_trackers.py, PipelineHooks).
KINDS: dict[str, tuple[re.Pattern, str]] = {
    "gmc_points": (re.compile(r"not enough matching points"),
                   "Ultralytics GMC 'not enough matching points' (textureless frames: no camera-motion estimate)"),
    "gmc_affine": (re.compile(r"affine estimation failed"), "Ultralytics GMC 'affine estimation failed'"),
    "gmc_ecc": (re.compile(r"findTransformECC failed"), "Ultralytics GMC 'findTransformECC failed'"),
    "gmc_failed": (re.compile(r"GMC failed, falling back to identity"), "Ultralytics 'GMC failed'"),
    "nonfinite": (re.compile(r"dropped (\d+) detection\(s\) with NaN/inf"),
                  "frames with detections dropped for NaN/inf coordinates or score"),
}

_lock = threading.RLock()
_active: list[WarningTally] = []


def verbose() -> bool:
    """Whether every counted warning is shown (``AKKF_VERBOSE`` set to a true value)."""
    return os.environ.get(VERBOSE_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def classify(message: str) -> tuple[str, int] | None:
    """``(kind, rows)`` of a message of :data:`KINDS` (rows: the detections a ``nonfinite`` record dropped, else 0)."""
    for kind, (pattern, _) in KINDS.items():
        m = pattern.search(message)
        if m:
            return kind, int(m.group(1)) if m.groups() else 0
    return None


class _Router(logging.Filter):
    """The one filter on Ultralytics' logger while a tally is active: hands each counted record to its tally."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING:
            return True
        found = classify(record.getMessage())
        if found is None:
            return True
        with _lock:
            tally = next((t for t in reversed(_active) if not t.defer), _active[-1] if _active else None)
        return True if tally is None else tally.take(record, *found)


_ROUTER = _Router()


def active_tallies() -> list[WarningTally]:
    """The active tallies, outermost first (a copy)."""
    with _lock:
        return list(_active)


class WarningTally:
    """Counts the records of :data:`KINDS` while active (``with tally:``) and decides which are shown.

    Args:
        show: ``"first"``: the first record of each kind, then none (the caller prints :meth:`summary`); ``"decades"``:
            the 1st, 10th, 100th... record of each kind, each with the count so far; ``"none"``: count only.
            :func:`verbose` shows every record whatever ``show`` says.
        defer: Leave the records to an enclosing tally that does not defer, when there is one (trackers do).
        note: Added to the first record shown of each kind (where the rest are counted).
    """

    def __init__(self, show: str = "first", defer: bool = False, note: str = "") -> None:
        if show not in ("first", "decades", "none"):
            raise ValueError(f"show must be 'first', 'decades' or 'none'; got {show!r}")
        self.show, self.defer, self.note = show, defer, note
        self.counts: Counter[str] = Counter()  # records per kind
        self.rows: Counter[str] = Counter()  # detections dropped per kind (nonfinite)

    def take(self, record: logging.LogRecord, kind: str, rows: int = 0) -> bool:
        """Count one record of ``kind``; whether it is shown (a shown one may get the note or the count appended)."""
        self.counts[kind] += 1
        self.rows[kind] += rows
        n = self.counts[kind]
        if verbose():
            return True
        if self.show == "none":
            return False
        if n == 1:
            if self.note:
                record.msg, record.args = f"{record.getMessage()} {self.note}", None
            return True
        if self.show == "decades" and n == 10 ** (len(str(n)) - 1):  # 10, 100, 1000, ...
            record.msg, record.args = f"{record.getMessage()} [akkf: {n} times so far]", None
            return True
        return False

    def add(self, counts: Mapping[str, int], rows: Mapping[str, int] | None = None) -> None:
        """Add counts made elsewhere (a worker process's tally: :meth:`as_dict`)."""
        self.counts.update({k: int(v) for k, v in counts.items() if v})
        self.rows.update({k: int(v) for k, v in (rows or {}).items() if v})

    def as_dict(self) -> dict[str, dict[str, int]]:
        """``{"counts": {kind: records}, "rows": {kind: dropped rows}}``, JSON- and pickle-ready."""
        return {"counts": dict(self.counts), "rows": {k: v for k, v in self.rows.items() if v}}

    def summary(self) -> str | None:
        """``"<n> x <what>, ..."`` of the counted kinds, None when nothing was counted."""
        return summary_line(self.counts, self.rows)

    def __enter__(self) -> WarningTally:
        logger = logging.getLogger(LOGGER_NAME)
        with _lock:
            if not _active:
                logger.addFilter(_ROUTER)
            _active.append(self)
        return self

    def __exit__(self, *exc: object) -> None:
        logger = logging.getLogger(LOGGER_NAME)
        with _lock:
            for i in range(len(_active) - 1, -1, -1):  # threads may end their tallies out of order
                if _active[i] is self:
                    del _active[i]
                    break
            if not _active:
                logger.removeFilter(_ROUTER)


def summary_line(counts: Mapping[str, int], rows: Mapping[str, int] | None = None) -> str | None:
    """``"<n> x <what> (<rows> detections), ..."`` of the counted kinds in :data:`KINDS` order; None for no counts."""
    rows = rows or {}
    parts = []
    for kind, (_, what) in KINDS.items():
        n = int(counts.get(kind, 0))
        if n:
            extra = f" ({int(rows[kind])} detections)" if rows.get(kind) else ""
            parts.append(f"{n} x {what}{extra}")
    return ", ".join(parts) or None


def merge(tallies: Iterable[Mapping[str, Mapping[str, int]]]) -> dict[str, dict[str, int]]:
    """Sum of :meth:`WarningTally.as_dict` results."""
    counts: Counter[str] = Counter()
    rows: Counter[str] = Counter()
    for t in tallies:
        counts.update(t.get("counts", {}))
        rows.update(t.get("rows", {}))
    return {"counts": dict(counts), "rows": {k: v for k, v in rows.items() if v}}


def add_counts(counts: Mapping[str, Mapping[str, int]] | None) -> None:
    """Add counts made elsewhere (:meth:`WarningTally.as_dict` of a worker's job) where a record here would go.

    That is the innermost active tally that does not defer (the running ``akkf`` command's); none: nothing happens.
    """
    with _lock:
        tally = next((t for t in reversed(_active) if not t.defer), None)
    if counts and tally is not None:
        tally.add(counts.get("counts", {}), counts.get("rows", {}))
