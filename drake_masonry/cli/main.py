"""Command-line entry point ``drake-masonry``.

Each sub-command lives in its own module in :mod:`drake_masonry.cli.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (called with the parsed
arguments, returning the exit code). Exit codes: 0 ok, 1 a plan/check failed (named),
2 bad input or usage (one line naming the file and field or option).

NumPy's and SciPy's OpenBLAS start one thread per process instead of one per core (unless
``OPENBLAS_NUM_THREADS`` is set): the package parallelises over processes (``--jobs``, the
tolerance study's workers), and idle BLAS threads spinning at start-up cost about 0.15 CPU s
per run on a 2-core machine.

Before a command runs, every input path is checked (:func:`~drake_masonry.cli.inputs.check_inputs`)
and every output path (:func:`~drake_masonry.cli.outputs.check_outputs`). Text printed to
standard output, and every error line, has control characters escaped (``\\x1b``, ``\\r``,
``\\x00`` ...), so a brick id or file name cannot drive the terminal.
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import os
import pkgutil
import re
import sys
import threading

from drake_masonry import __version__
from drake_masonry.cli.inputs import check_inputs
from drake_masonry.cli.outputs import check_outputs
from drake_masonry.spec.errors import InputError

_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")


def terminal_text(text: str) -> str:
    """``text`` with control characters (except newline and tab) as ``\\xNN`` / ``\\uNNNN``."""
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], text)


class _EscapingStream:
    """A text stream that escapes control characters before writing to ``raw``."""

    def __init__(self, raw) -> None:
        self._raw = raw

    def write(self, text: str) -> int:
        self._raw.write(terminal_text(text))
        return len(text)

    def __getattr__(self, name):
        return getattr(self._raw, name)


class UsageError(Exception):
    """A bad command line (unknown option, a value out of range): exit 2, one line."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (raised, so :func:`main` returns 2 instead of exiting)."""

    def error(self, message: str):
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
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


def _run(args: argparse.Namespace) -> int:
    check_outputs(args, check_inputs(args))  # before any work
    return int(args.func(args) or 0)


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads (module docstring)
    if sys.stderr is None:  # started with standard error closed (`2>&-`): messages are lost,
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 -- the exit codes still tell
    err = sys.stderr
    if sys.stdout is None:  # started with standard output closed (`>&-`): before any work
        print("error: standard output is closed; redirect it instead (e.g. >/dev/null)",
              file=err)
        return 2
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as e:
        print(f"error: {terminal_text(str(e))}", file=err)
        return 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    stdout, sys.stdout = sys.stdout, _EscapingStream(sys.stdout)
    try:
        return _run(args)
    except InputError as e:
        print(f"error: {terminal_text(str(e))}", file=err)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=err)
        return 130
    except BrokenPipeError:  # e.g. `drake-masonry validate ... | head`: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), stdout.fileno())
        return 141
    except OSError as e:  # e.g. the disk filled up while writing: one line, no traceback
        print(f"error: {terminal_text(str(e))}", file=err)
        return 1
    finally:
        sys.stdout = stdout


def entry() -> None:
    """The ``drake-masonry`` console script: :func:`main`, then the process ends with its exit
    code. When only the main thread is left and both streams flush, the ``atexit`` handlers
    run (logging's, the process pools', the temporary files') and the process exits at once
    (``os._exit``): the interpreter's teardown would only free memory. Otherwise (another
    thread still running, a stream that cannot be flushed) the normal ``sys.exit``."""
    code = main()
    run_exitfuncs = getattr(atexit, "_run_exitfuncs", None)
    if threading.active_count() == 1 and run_exitfuncs is not None:
        try:
            for stream in (sys.stdout, sys.stderr):
                if stream is not None:
                    stream.flush()
        except (OSError, ValueError):  # a closed pipe, a closed stream: the normal exit
            sys.exit(code)
        run_exitfuncs()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
