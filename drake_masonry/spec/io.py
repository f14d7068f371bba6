"""File input/output shared by every module: typed YAML loading and atomic writes.

Every YAML input goes through :func:`load_yaml_model` so that a malformed file, a missing or
unknown field, or a NaN becomes one :class:`~drake_masonry.errors.InputError` line naming the
file and the field. Every output file goes through :func:`atomic_write_text` /
:func:`atomic_write_bytes` / :func:`atomic_output` so that a failure never leaves a partial
file that looks complete.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator, TypeVar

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


def read_text(path: str | os.PathLike) -> str:
    """The text of an input file; a missing or unreadable file is an :class:`InputError`."""
    p = Path(path)
    try:
        return p.read_text()
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{p}: is a folder, expected a file") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError:
        raise InputError(f"{p}: not a text file") from None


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
