"""Command-line entry point ``drake-masonry``.

Each sub-command lives in its own module in :mod:`drake_masonry.cli.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (called with the parsed
arguments, returning the exit code). Exit codes: 0 ok, 1 a plan/check failed (named),
2 bad input (one line naming the file and field).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from drake_masonry import __version__
from drake_masonry.spec.errors import InputError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drake-masonry",
        description="Plan and verify adaptive human-robot brickwork on Drake.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    import drake_masonry.cli.commands as commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"drake_masonry.cli.commands.{info.name}")
        module.register(subparsers)
    return parser


class _ArgumentParserExit(Exception):
    pass


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `drake-masonry validate ... | head`: the reader left
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
