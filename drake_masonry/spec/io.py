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
import stat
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
        elif isinstance(value, list):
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
        raise InputError(f"{Path(path)}: not UTF-8 text (byte 0x{data[e.start]:02x} at "
                         f"offset {e.start})") from None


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
