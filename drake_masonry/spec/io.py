"""File input/output shared by every module: typed YAML loading, CSV reading, atomic writes.

Every YAML input goes through :func:`load_yaml_model` so that a malformed file, a missing or
unknown field, or a NaN becomes one :class:`~drake_masonry.errors.InputError` line naming the
file and the field. Every CSV input goes through :func:`read_csv` (UTF-8, size-capped, header
checked), whose errors name the file and, for a row, ``file:line`` and the column. Every
output file goes through :func:`atomic_write_text` /
:func:`atomic_write_bytes` / :func:`atomic_output` so that a failure never leaves a partial
file that looks complete.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import math
import os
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


def _reject_nan(obj: Any, path: str, source: str) -> None:
    if isinstance(obj, float) and not math.isfinite(obj):
        raise InputError(f"{source}: field '{path}': must be finite, got {obj}")
    if isinstance(obj, dict):
        for k, v in obj.items():
            _reject_nan(v, f"{path}.{k}" if path else str(k), source)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            _reject_nan(v, f"{path}.{i}" if path else str(i), source)


#: Largest input file read [bytes]; a recorded scan CSV of 400 000 laser samples is ≈ 64 MiB.
MAX_INPUT_BYTES = 64 * 2**20


def read_text(path: str | os.PathLike, max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of an input file (a leading byte-order mark skipped), at most
    ``max_bytes`` [bytes]; a missing, unreadable, too large or non-UTF-8 file is an
    :class:`InputError` (naming the line of the first bad byte)."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > max_bytes:
            raise InputError(f"{p}: {size:,} bytes is more than the {max_bytes:,} bytes "
                             "accepted for an input file")
        data = p.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{p}: is a folder, expected a file") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read ({e.strerror})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise InputError(f"{p}:{line}: not UTF-8 text (byte 0x{data[e.start]:02x}); "
                         "save the file as UTF-8") from None


def read_yaml(path: str | os.PathLike) -> Any:
    """Parse a YAML file; a missing or malformed file is an :class:`InputError`."""
    p = Path(path)
    text = read_text(p)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or "invalid YAML"
        raise InputError(f"{p}: malformed YAML{where}: {problem}") from None


def validate_model(data: Any, model: type[M], source: str) -> M:
    """Validate plain data against a schema; errors become one-line :class:`InputError`."""
    if data is None:
        raise InputError(f"{source}: file is empty")
    if not isinstance(data, dict):
        raise InputError(f"{source}: expected a mapping at the top level, "
                         f"got {type(data).__name__}")
    _reject_nan(data, "", source)
    try:
        return model.model_validate(data)
    except ValidationError as e:
        raise InputError(format_validation_error(source, e)) from None


def load_yaml_model(path: str | os.PathLike, model: type[M]) -> M:
    """Load ``path`` into the pydantic schema ``model``."""
    return validate_model(read_yaml(path), model, str(path))


def model_to_yaml(obj: BaseModel) -> str:
    """The YAML text of a schema instance (same schema reads it back losslessly)."""
    data = obj.model_dump(mode="json")
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, mode: str = "w") -> Iterator[Any]:
    """Open a temporary file beside ``path``; rename it over ``path`` only on success."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # like open(): mkstemp's 0600 is for the temporary only
    try:
        with os.fdopen(fd, mode) as f:
            yield f
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_output(path, "w") as f:
        f.write(text)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    with atomic_output(path, "wb") as f:
        f.write(data)


def save_yaml_model(obj: BaseModel, path: str | os.PathLike, header: str = "") -> None:
    text = model_to_yaml(obj)
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + text
    atomic_write_text(path, text)


# ------------------------------------------------------------------------------ CSV input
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
