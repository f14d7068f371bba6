"""File input/output shared by every module: typed YAML loading and atomic writes.

Frames: none. Units: sizes in bytes, nesting in levels, lists in items.

Every YAML input goes through :func:`load_yaml_model` so that a malformed file, a missing or
unknown field, or a NaN becomes one :class:`~drake_masonry.spec.errors.InputError` line naming the
file and the field. Every CSV input goes through :func:`read_csv` (header checked), whose errors
name the file and, for a row, ``file:line`` and the column. Every input is read with limits
(:func:`read_text`): regular files only
(no folder, device or FIFO), at most ``MAX_INPUT_BYTES``, UTF-8 (a byte-order mark is
dropped); YAML nesting, alias expansion and list lengths are bounded before anything is built.
Every output file goes through :func:`atomic_write_text` / :func:`atomic_write_bytes` /
:func:`atomic_output` so that a failure never leaves a partial file that looks complete: the
temporary is hidden (``.<name>.<random>.tmp``), locked while written, and a later write of the
same target removes temporaries whose writer died (:func:`clean_stale_temporaries`).
JSON outputs go through :func:`json_text` (no NaN/Infinity).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import fcntl
import io
import json
import math
import os
import re
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Any, Iterator, Sequence, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from drake_masonry.spec.errors import InputError

M = TypeVar("M", bound=BaseModel)


def format_validation_error(source: str, err: ValidationError) -> str:
    """One line: ``<source>: field <a.b.0.c>: <message>`` for the first error (+ count)."""
    errors = err.errors()
    first = errors[0]
    loc = ".".join(str(x) for x in first.get("loc", ())) or "<root>"
    msg = first.get("msg", "invalid value")
    msg = msg.removeprefix("Value error, ")
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return f"{source}: field '{loc}': {msg}{more}"


MAX_INPUT_BYTES = 64 * 2**20
"""Largest input file read [bytes] (64 MiB; a 10,000-brick wall YAML is about 3 MiB)."""
MAX_YAML_DEPTH = 64
"""Deepest nesting of YAML collections accepted (our schemas need fewer than 10 levels)."""
MAX_YAML_NODES = 1_000_000
"""Most YAML nodes accepted after alias expansion (a 10,000-brick wall has about 250,000)."""
MAX_YAML_ITEMS = 10_000
"""Longest YAML list accepted [items] (a wall has at most 10,000 bricks)."""


def _reject_nan(obj: Any, source: str) -> None:
    """Refuse NaN/inf anywhere in plain YAML data; iterative (no recursion limit)."""
    stack: list[tuple[Any, str]] = [(obj, "")]
    while stack:
        value, path = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"{source}: field '{path}': must be finite, got {value}")
        if isinstance(value, dict):
            items = value.items()
        elif isinstance(value, (list, tuple)):
            items = enumerate(value)
        else:
            continue
        stack.extend((v, f"{path}.{k}" if path else str(k)) for k, v in items)


_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's when installed


def _check_yaml_limits(text: str, source: str) -> None:
    """Refuse YAML nesting deeper than MAX_YAML_DEPTH, more than MAX_YAML_NODES nodes once
    aliases are expanded (a "billion laughs"), lists longer than MAX_YAML_ITEMS and aliases
    to themselves.

    Works on the parser's event stream, iteratively, before anything is composed.
    """
    total = 0  # nodes so far, aliases expanded
    stack: list[list] = []  # open collections: [anchor, total at start, items, is a list]
    open_anchors: set[str] = set()
    weight: dict[str, int] = {}  # anchor -> its expanded node count

    def refuse(what: str, mark) -> None:
        raise InputError(f"{source}: malformed YAML at line {mark.line + 1}, column "
                         f"{mark.column + 1}: {what}")

    for ev in yaml.parse(text, Loader=_Loader):
        if stack and not isinstance(ev, yaml.CollectionEndEvent):
            stack[-1][2] += 1
            if stack[-1][3] and stack[-1][2] > MAX_YAML_ITEMS:
                refuse(f"a list of more than {MAX_YAML_ITEMS} items", ev.start_mark)
        if isinstance(ev, yaml.AliasEvent):
            if ev.anchor in open_anchors:
                refuse(f"alias *{ev.anchor} refers to itself", ev.start_mark)
            total += weight.get(ev.anchor, 1)
        elif isinstance(ev, yaml.CollectionStartEvent):
            if len(stack) >= MAX_YAML_DEPTH:
                refuse(f"nesting deeper than {MAX_YAML_DEPTH} levels", ev.start_mark)
            stack.append([ev.anchor, total, 0, isinstance(ev, yaml.SequenceStartEvent)])
            if ev.anchor is not None:
                open_anchors.add(ev.anchor)
            total += 1
        elif isinstance(ev, yaml.CollectionEndEvent):
            anchor, start, _, _ = stack.pop()
            if anchor is not None:
                open_anchors.discard(anchor)
                weight[anchor] = total - start
        elif isinstance(ev, yaml.ScalarEvent):
            if ev.anchor is not None:
                weight[ev.anchor] = 1
            total += 1
        if total > MAX_YAML_NODES:
            refuse(f"more than {MAX_YAML_NODES} nodes after expanding aliases", ev.start_mark)


def check_input_file(path: str | os.PathLike, max_bytes: int = MAX_INPUT_BYTES) -> Path:
    """``path`` as a :class:`Path` if it is a regular file of at most ``max_bytes`` [bytes].

    A missing path, a folder, a device (``/dev/zero``), a FIFO or a socket, or a file that is
    too large is an :class:`InputError` naming the file (the check never opens the file, so a
    FIFO cannot block it).
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read ({e.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{p}: is a folder, expected a file")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{p}: not a regular file (a device, FIFO or socket)")
    if st.st_size > max_bytes:
        raise InputError(f"{p}: {st.st_size} bytes, larger than the {max_bytes}-byte limit")
    return p


def read_bytes(path: str | os.PathLike, max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of a regular input file of at most ``max_bytes`` [bytes] (else InputError)."""
    p = check_input_file(path, max_bytes)
    try:
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as e:
        raise InputError(f"{p}: cannot read ({e.strerror})") from None
    if len(data) > max_bytes:  # grew since the check
        raise InputError(f"{p}: larger than the {max_bytes}-byte limit")
    return data


def read_text(path: str | os.PathLike, max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of an input file (a leading byte-order mark is dropped).

    A missing, non-regular, too large or non-UTF-8 file is an :class:`InputError`.
    """
    data = read_bytes(path, max_bytes)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise InputError(f"{Path(path)}:{line}: not UTF-8 text (byte 0x{data[e.start]:02x}); "
                         "save the file as UTF-8") from None


def read_yaml(path: str | os.PathLike) -> Any:
    """Parse a YAML file; a missing or malformed file is an :class:`InputError`.

    Nesting and alias expansion are bounded (``MAX_YAML_DEPTH``, ``MAX_YAML_NODES``).
    """
    p = Path(path)
    text = read_text(p)
    try:
        _check_yaml_limits(text, str(p))
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a safe loader
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or "invalid YAML"
        raise InputError(f"{p}: malformed YAML{where}: {problem}") from None
    except InputError:
        raise
    except ValueError as e:  # e.g. an integer longer than Python's digit limit
        raise InputError(f"{p}: malformed YAML: {str(e).splitlines()[0]}") from None


def validate_model(data: Any, model: type[M], source: str) -> M:
    """Validate plain data against a schema; errors become one-line :class:`InputError`."""
    if data is None:
        raise InputError(f"{source}: file is empty")
    if not isinstance(data, dict):
        raise InputError(f"{source}: expected a mapping at the top level, "
                         f"got {type(data).__name__}")
    _reject_nan(data, source)
    try:
        return model.model_validate(data)
    except ValidationError as e:
        raise InputError(format_validation_error(source, e)) from None


def load_yaml_model(path: str | os.PathLike, model: type[M]) -> M:
    """Load ``path`` into the pydantic schema ``model``."""
    return validate_model(read_yaml(path), model, str(path))


def json_text(obj: Any, source: str, indent: int = 2) -> str:
    """The JSON text of plain data ``obj``, for the output ``source`` (a file name).

    JSON has no NaN or infinity: a non-finite number anywhere is an :class:`InputError`
    naming the field (it came from the input), so no output ever holds ``NaN``/``Infinity``.
    """
    _reject_nan(obj, source)
    return json.dumps(obj, indent=indent, allow_nan=False) + "\n"


def model_to_yaml(obj: BaseModel) -> str:
    """The YAML text of a schema instance (same schema reads it back losslessly)."""
    data = obj.model_dump(mode="json")
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


def _temporary_pattern(target: Path) -> re.Pattern:
    """Names of the temporaries :func:`temporary_name_args` gives for ``target``."""
    return re.compile(rf"\.{re.escape(target.name)}\.[a-z0-9_]{{8}}\.tmp")


def temporary_name_args(target: Path) -> dict[str, Any]:
    """``mkstemp``/``mkdtemp`` keywords for a hidden temporary beside ``target``:
    ``.<name>.<8 random>.tmp`` (never a name that looks like a finished output)."""
    return {"prefix": f".{target.name}.", "suffix": ".tmp", "dir": target.parent}


def lock_path(path: str | os.PathLike, fd: int | None = None) -> int:
    """Take a non-blocking exclusive ``flock`` on ``path`` (or on its open ``fd``); returns
    the fd (opened here if not given, and then closed again if the lock is held elsewhere).

    The lock lives as long as the fd (and the process: ``kill -9`` releases it), so an
    unlocked temporary is one whose writer is gone. Raises BlockingIOError if it is held.
    """
    own = fd is None
    fd = os.open(path, os.O_RDONLY) if own else fd
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BaseException:
        if own:
            os.close(fd)
        raise
    return fd


def clean_stale_temporaries(target: str | os.PathLike) -> list[Path]:
    """Remove the temporaries of ``target`` that an interrupted run left beside it.

    A temporary is stale when no process holds its lock (its writer was killed); those of a
    live writer are left alone. Returns the removed paths.
    """
    target = Path(target)
    pattern = _temporary_pattern(target)
    removed = []
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        for entry in os.scandir(target.parent):
            if not pattern.fullmatch(entry.name):
                continue
            try:
                fd = lock_path(entry.path)
            except (BlockingIOError, FileNotFoundError):
                continue  # a live writer's, or already gone
            try:
                if entry.is_dir(follow_symlinks=False):
                    shutil.rmtree(entry.path, ignore_errors=True)
                else:
                    os.unlink(entry.path)
                removed.append(Path(entry.path))
            finally:
                os.close(fd)
    return removed


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, mode: str = "w") -> Iterator[Any]:
    """Open a locked temporary file beside ``path``; rename it over ``path`` only on success.

    Stale temporaries of ``path`` from an interrupted earlier run are removed first.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    clean_stale_temporaries(p)
    fd, tmp = tempfile.mkstemp(**temporary_name_args(p))
    lock_path(tmp, fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # like open(): mkstemp's 0600 is for the temporary only
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.replace(tmp, p)  # still locked: a cleaner cannot take it before the rename
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically as UTF-8 with ``\n`` line ends, whatever the
    platform's defaults (encoded at once: a text-mode write of a 62 MB plan took 0.69 CPU s,
    the bytes 0.05 s)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    with atomic_output(path, "wb") as f:
        f.write(data)


def save_yaml_model(obj: BaseModel, path: str | os.PathLike, header: str = "") -> None:
    text = model_to_yaml(obj)
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + text
    atomic_write_text(path, text)


@dataclasses.dataclass(frozen=True, slots=True)
class CsvRow:
    """One data row of a CSV input, with where it is for error messages.

    Attributes:
      source: the file's path as given.
      line: 1-based line number of the row in the file.
      cells: stripped text per header column ('' where the row has fewer cells).
    """

    source: str
    line: int
    cells: dict[str, str]

    def error(self, column: str | None, message: str) -> InputError:
        """``<file>:<line>: column '<column>': <message>`` (without the column part if None)."""
        where = f"{self.source}:{self.line}"
        return InputError(f"{where}: {message}" if column is None
                          else f"{where}: column '{column}': {message}")

    def number(self, column: str) -> float:
        """The cell as a finite float; anything else is an :class:`InputError` naming it."""
        text = self.cells[column]
        if not text:
            raise self.error(column, "empty, expected a number")
        try:
            value = float(text)
        except ValueError:
            raise self.error(column, f"not a number {text!r}") from None
        if not math.isfinite(value):
            raise self.error(column, f"must be finite, got {text}")
        return value

    def optional_number(self, column: str) -> float | None:
        """None for an empty (or absent) cell, else :meth:`number`."""
        return self.number(column) if self.cells.get(column) else None


def read_csv(path: str | os.PathLike, columns: Sequence[str], *, rows_called: str = "rows",
             max_bytes: int = MAX_INPUT_BYTES) -> list[CsvRow]:
    """The data rows of a CSV input whose header row names at least ``columns``.

    The file must be UTF-8 (a leading byte-order mark is skipped) and at most ``max_bytes``
    [bytes]. Header names are stripped; columns may come in any order and extra columns are
    kept in :attr:`CsvRow.cells`. Blank lines are skipped; trailing empty cells beyond the
    header are ignored. Every problem is one :class:`InputError` line naming the file (and
    ``file:line`` for a row): missing, unreadable or too large; not UTF-8; malformed CSV; no
    header; a missing or repeated column; a row with more cells than the header; no data rows
    (``"<file>: no <rows_called> after the header"``).
    """
    p = Path(path)
    text = read_text(p, max_bytes)
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    rows, header, line = [], None, 0
    try:
        for cells in reader:
            first, line = line + 1, reader.line_num
            if not any(cells) or "".join(cells).isspace():
                continue
            if header is None:
                header = _csv_header(p, cells, columns)
                continue
            rows.append(_csv_row(str(p), first, cells, header))
    except csv.Error as e:
        raise InputError(f"{p}:{reader.line_num}: malformed CSV ({e})") from None
    if header is None:
        raise InputError(f"{p}: empty file, expected a header row with {', '.join(columns)}")
    if not rows:
        raise InputError(f"{p}: no {rows_called} after the header")
    return rows


def _csv_header(p: Path, cells: list[str], columns: Sequence[str]) -> list[str]:
    """The stripped header names; refuses a repeated name or a missing column."""
    names = [c.strip() for c in cells]
    repeated = sorted({n for n in names if n and names.count(n) > 1})
    if repeated:
        raise InputError(f"{p}: column '{repeated[0]}' appears more than once in the header")
    missing = [c for c in columns if c not in names]
    if missing:
        s = "s" if len(missing) > 1 else ""
        raise InputError(f"{p}: missing column{s} {', '.join(repr(m) for m in missing)} "
                         f"(the header needs {', '.join(columns)})")
    return names


def _csv_row(source: str, line: int, cells: list[str], header: list[str]) -> CsvRow:
    """One data row at ``line`` of ``source``; cells beyond the header must be empty."""
    n = len(header)
    if len(cells) > n and any(c.strip() for c in cells[n:]):
        raise InputError(f"{source}:{line}: {len(cells)} cells, the header has {n} columns")
    values = [c.strip() for c in cells[:n]] + [""] * (n - len(cells))
    return CsvRow(source, line, dict(zip(header, values, strict=True)))
