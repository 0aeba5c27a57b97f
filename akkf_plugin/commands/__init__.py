"""Subcommands of the ``akkf`` command, one module each, discovered at start-up.

Every public module ``akkf_plugin/commands/<name>.py`` (names starting with ``_`` are helpers and skipped) defines
``add_parser(subparsers)``: it adds its subparser and sets the function to run with ``set_defaults(func=...)``;
the function takes the parsed ``argparse.Namespace`` and returns an exit code (None means 0). Modules import their
heavy dependencies inside that function, so ``akkf --help`` stays fast.

A command module that cannot be imported (an optional dependency is missing) still gets a subcommand, which exits
with the import error when used, so one missing extra never breaks the other commands.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil

__all__ = ("CommandError", "add_all", "command_modules", "positive_int")


class CommandError(Exception):
    """A user-facing error: ``akkf`` prints ``akkf <command>: error: <message>`` and exits with status 2."""


def positive_int(text: str) -> int:
    """Type of argparse options: an integer >= 1 (frame strides, worker counts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got '{text}'") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def command_modules() -> list[str]:
    """Names of the command modules in this package, sorted."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


def _unavailable(name: str, error: ImportError):
    def run(args: argparse.Namespace) -> int:
        raise CommandError(f"the '{name}' command is unavailable: {error}")

    return run


def add_all(subparsers) -> list[str]:
    """Import every command module and call its ``add_parser(subparsers)``; returns the module names.

    Raises:
        TypeError: A command module has no ``add_parser`` function.
    """
    names = command_modules()
    for name in names:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ImportError as e:
            sub = subparsers.add_parser(name, help=f"(unavailable: {e})", add_help=False)
            sub.add_argument("rest", nargs=argparse.REMAINDER)
            sub.set_defaults(func=_unavailable(name, e))
            continue
        add_parser = getattr(module, "add_parser", None)
        if not callable(add_parser):
            raise TypeError(f"command module {module.__name__} has no add_parser(subparsers) function")
        add_parser(subparsers)
    return names
