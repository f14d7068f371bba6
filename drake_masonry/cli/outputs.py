"""Output paths of the command line, checked before any work starts.

Every output argument is typed :class:`OutputFile` or :class:`OutputFolder`;
:func:`check_outputs` refuses, with one :class:`~drake_masonry.spec.errors.InputError` line
naming the option's path (exit code 2): an output that is one of the inputs, a folder where a
file is expected (and the reverse), a read-only file, a parent path that is a file, and a
folder the user cannot write into (for an output and for what is written beside it,
:meth:`OutputFile.siblings`), ``-`` for an option that cannot write to standard output
(only :class:`StdoutOrFile` options can: elsewhere it would silently be a file named ``-``),
and a figure file whose suffix matplotlib cannot write (:class:`FigureFile`). Nothing is
written by the check.
"""

from __future__ import annotations

import argparse
import os
import stat
from pathlib import Path

from drake_masonry.spec.errors import InputError

STDOUT = "-"
"""The value of an :class:`OutputFile` that means standard output."""


class OutputFile(str):
    """A command-line value that names an output file (``-`` only for a
    :class:`StdoutOrFile`)."""

    def siblings(self) -> tuple[tuple[Path, bool], ...]:
        """``(path, is_folder)`` of what the command writes beside this file (checked as
        outputs too): none."""
        return ()


class StdoutOrFile(OutputFile):
    """An :class:`OutputFile` that may be ``-``: standard output."""


class FigureFile(OutputFile):
    """An :class:`OutputFile` written by matplotlib, in the format its suffix names (PNG when
    it has none)."""


class OutputFolder(str):
    """A command-line value that names an output folder (created if missing)."""


def _writable_ancestor(p: Path) -> None:
    """The nearest existing ancestor of ``p`` must be a folder the user may write into."""
    a = p.parent
    while not a.exists() and a != a.parent:
        if a.is_symlink():  # a dangling link: mkdir would fail
            raise InputError(f"{p}: {a} is a broken link")
        a = a.parent
    if not a.is_dir():
        raise InputError(f"{p}: {a} is not a folder")
    if not os.access(a, os.W_OK | os.X_OK):
        raise InputError(f"{p}: folder {a} is not writable")


def check_output_file(p: Path) -> None:
    """``p`` can be written as a file (see the module docstring)."""
    if p.is_dir():
        raise InputError(f"{p}: is a folder, expected a file")
    if p.exists():
        st = p.stat()
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{p}: exists and is not a regular file")
        if not st.st_mode & 0o222 or not os.access(p, os.W_OK):
            raise InputError(f"{p}: is read-only")
    _writable_ancestor(p)


def check_output_folder(p: Path) -> None:
    """``p`` is, or can be created as, a folder the user may write into."""
    if p.exists():
        if not p.is_dir():
            raise InputError(f"{p}: exists and is not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise InputError(f"{p}: folder is not writable")
        return
    _writable_ancestor(p)


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b) or \
            a.resolve() == b.resolve()
    except OSError:
        return False


def check_figure_suffix(p: Path) -> None:
    """``p``'s suffix is a format matplotlib writes here (or there is none: PNG)."""
    fmt = p.suffix.lstrip(".").lower()
    if not fmt:
        return
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    if fmt not in formats:
        raise InputError(f"{p}: cannot write a figure as '.{fmt}' (one of "
                         f"{', '.join('.' + f for f in sorted(formats))})")


def check_outputs(args: argparse.Namespace, inputs: list[Path]) -> None:
    """Check every output-typed value of ``args`` against the rules and the ``inputs``."""
    outputs = []
    for dest, v in vars(args).items():
        if not isinstance(v, (OutputFile, OutputFolder)):
            continue
        if v == STDOUT:
            if isinstance(v, StdoutOrFile):
                continue
            raise InputError(f"--{dest.replace('_', '-')} -: this output cannot go to standard "
                             "output; name a file (./- for a file named '-')")
        outputs.append(v)
        if isinstance(v, OutputFile):
            outputs += [OutputFolder(p) if folder else OutputFile(p) for p, folder in v.siblings()]
    for v in outputs:
        p = Path(v)
        hit = next((i for i in inputs if _same(p, i)), None)
        if hit is not None:
            raise InputError(f"{p}: output would overwrite the input {hit}")
        if isinstance(v, OutputFile):
            check_output_file(p)
            if isinstance(v, FigureFile):
                check_figure_suffix(p)
        else:
            check_output_folder(p)
    seen: dict[Path, str] = {}
    for v in outputs:
        key = Path(v).resolve()
        if key in seen:
            raise InputError(f"{v}: given for two outputs")
        seen[key] = v
