"""The ``akkf`` command: ``akkf <command> [options]``; commands are the modules of :mod:`akkf_plugin.commands`.

User errors (a missing source, an unreadable video or camera, an unknown tracker config or model, missing weights) end
with one line ``akkf <command>: error: <message>`` on stderr and exit status 2; ``--debug`` shows the traceback.

Every command runs in a :class:`~akkf_plugin.console.WarningTally`: a per-frame warning (Ultralytics' GMC on
textureless frames, detections dropped for NaN/inf) is shown once, the rest are counted, and a last line on stderr
``akkf <command>: warnings counted: ...`` names the counts (with those of the worker jobs the command reports through
:func:`akkf_plugin.console.add_counts`). ``akkf <command> --verbose`` shows each of them.
"""

from __future__ import annotations

import argparse
import os
import sys

__all__ = ("build_parser", "main")

_REPEATS_NOTE = "[akkf: repeats are counted and summarized at the end; --verbose shows each]"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every discovered subcommand."""
    from . import __version__
    from .commands import add_all

    parser = argparse.ArgumentParser(
        prog="akkf",
        description="AKKF tracking of tiny UAVs in thermal video: track, demo, BSB submissions and evaluation.",
    )
    parser.add_argument("--version", action="version", version=f"akkf-plugin {__version__}")
    parser.add_argument("--debug", action="store_true", help="show full tracebacks on errors")
    subparsers = parser.add_subparsers(dest="command", metavar="<command>", required=True)
    add_all(subparsers)
    for sub in subparsers.choices.values():
        sub.add_argument("--verbose", action="store_true",
                         help="show every per-frame warning (GMC on textureless frames, NaN/inf detections dropped), "
                              "not one of each kind and a count at the end")
    return parser


def _user_errors() -> tuple[type[BaseException], ...]:
    """Exception types reported as one-line user errors."""
    from .commands import CommandError
    from .config import ConfigError
    from .eval.backends import MissingExtraError

    return (CommandError, ConfigError, MissingExtraError, FileNotFoundError, NotADirectoryError, IsADirectoryError,
            ConnectionError)


def main(argv: list[str] | None = None) -> int:
    """Run ``akkf`` with ``argv`` (default: ``sys.argv[1:]``); returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from .console import VERBOSE_ENV, WarningTally

    tally = WarningTally("first", note=_REPEATS_NOTE)
    previous = os.environ.get(VERBOSE_ENV)
    if getattr(args, "verbose", False):
        os.environ[VERBOSE_ENV] = "1"  # also for the worker processes the command starts
    try:
        with tally:
            return _run(args)
    finally:
        if previous is None:
            os.environ.pop(VERBOSE_ENV, None)
        else:
            os.environ[VERBOSE_ENV] = previous
        line = tally.summary()
        if line:
            hint = "" if args.verbose else " (--verbose shows each)"
            print(f"akkf {args.command}: warnings counted: {line}{hint}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    """``args.func(args)`` with the user errors as one line and exit status 2."""
    try:
        code = args.func(args)
    except KeyboardInterrupt:
        print(f"akkf {args.command}: interrupted", file=sys.stderr)
        return 130
    except _user_errors() as e:
        if args.debug:
            raise
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"akkf {args.command}: error: {message}", file=sys.stderr)
        return 2
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
