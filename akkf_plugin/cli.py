"""The ``akkf`` command: ``akkf <command> [options]``; commands are the modules of :mod:`akkf_plugin.commands`.

User errors (a missing source, an unreadable video or camera, an unknown tracker config or model, missing weights) end
with one line ``akkf <command>: error: <message>`` on stderr and exit status 2; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ("build_parser", "main")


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
