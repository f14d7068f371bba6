"""Turning user text (brick ids, wall names, signal names, file names, messages) into safe tokens.

Frames and units: none (text only).

Everything that reaches a robot program from user YAML passes through one of these functions,
so a hostile value (quotes, newlines, ``;``, ``!``/``#`` comment markers, language keywords) can
never change the structure of the generated program:

- :func:`identifier` — ``[A-Za-z][A-Za-z0-9_]*``, at most 32 characters (RAPID's limit, also
  used for URScript), with a short hash of the original appended whenever the text had to be
  changed, so two different ids never collide. Callers always add a fixed prefix
  (``brick_003_``), so the result is never a keyword of either language.
- :func:`file_name` — ``[A-Za-z0-9._-]`` only, no directory part, no leading dot, ``.png``.
- :func:`string_literal_text` — printable ASCII without ``"`` and ``\\``, at most 80
  characters (RAPID's string limit), safe inside a double-quoted RAPID or URScript literal.
- :func:`comment_text` — the same, for a comment (no line break can end the comment early).
- :func:`signal_name` — a controller signal must exist under exactly its configured name, so
  an invalid one is refused (:class:`~drake_masonry.spec.errors.InputError`), never renamed.
"""

from __future__ import annotations

import hashlib
import math
import re

from drake_masonry.spec.errors import InputError

MAX_IDENTIFIER = 32  #: RAPID identifiers have at most 32 characters
MAX_STRING = 80  #: RAPID strings have at most 80 characters

_IDENT_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_BAD_IDENT_CHARS = re.compile(r"[^A-Za-z0-9_]")
_BAD_FILE_CHARS = re.compile(r"[^A-Za-z0-9._-]")
_BAD_TEXT_CHARS = re.compile(r"[^ !#-\[\]-~]")  # printable ASCII except '"' (0x22) and '\'

#: Reserved words of RAPID (ABB) that could be mistaken for identifiers.
RAPID_RESERVED = frozenset(w.upper() for w in """
ALIAS AND BACKWARD CASE CONNECT CONST DEFAULT DIV DO ELSE ELSEIF ENDFOR ENDFUNC ENDIF ENDMODULE
ENDPROC ENDRECORD ENDTEST ENDTRAP ENDWHILE ERROR EXIT FALSE FOR FROM FUNC GOTO IF INOUT LOCAL
MOD MODULE NOSTEPIN NOT NOVIEW OR PERS PROC RAISE READONLY RECORD RETRY RETURN STEP SYSMODULE
TEST THEN TO TRAP TRUE TRYNEXT UNDO VAR VIEWONLY WHILE WITH XOR
""".split())

#: Reserved words of URScript.
URSCRIPT_RESERVED = frozenset("""
and break continue def elif else end False global halt if local not or pass return run thread
True while kill join
""".split())


def _short_hash(text: str) -> str:
    return hashlib.sha1(text.encode("utf-8", "surrogatepass")).hexdigest()[:6]


def identifier(text: str, prefix: str = "", max_len: int = MAX_IDENTIFIER) -> str:
    """``prefix + text`` as a valid identifier of RAPID and URScript (see module docstring).

    ``prefix`` must itself be a valid identifier start (e.g. ``"brick_003_"``). If ``text``
    contained anything outside ``[A-Za-z0-9_]`` or the result had to be shortened, ``_<hash>``
    of the original text is appended so the mapping stays one-to-one in practice.
    """
    raw = str(text)
    clean = _BAD_IDENT_CHARS.sub("_", raw)
    changed = clean != raw
    out = prefix + clean
    if not out or not out[0].isalpha():
        out = "x" + out
        changed = True
    if len(out) > max_len:
        changed = True
    if changed:
        suffix = "_" + _short_hash(raw)
        out = out[: max_len - len(suffix)] + suffix
    if out.upper() in RAPID_RESERVED or out in URSCRIPT_RESERVED:
        out = out[: max_len - 2] + "_x"
    assert _IDENT_RE.match(out) and len(out) <= max_len, out
    return out


def file_name(text: str, default: str, suffix: str = ".png") -> str:
    """A bare file name with ``[A-Za-z0-9._-]`` only and the given ``suffix``.

    Any directory part is dropped; an empty result becomes ``default``.
    """
    base = str(text).replace("\\", "/").split("/")[-1]
    clean = _BAD_FILE_CHARS.sub("_", base).lstrip(".")
    changed = clean != base
    if clean.lower().endswith(suffix):
        clean = clean[: -len(suffix)]
    clean = clean.strip("._-")
    if not clean:
        return default
    if changed:
        clean = f"{clean}_{_short_hash(str(text))}"
    return clean[: MAX_STRING - len(suffix)] + suffix


def string_literal_text(text: str, max_len: int = MAX_STRING) -> str:
    """``text`` reduced to printable ASCII without ``"``/``\\`` (safe in a string literal)."""
    return _BAD_TEXT_CHARS.sub("?", str(text))[:max_len]


def comment_text(text: str, max_len: int = 120) -> str:
    """``text`` reduced to one line of printable ASCII (safe after ``!`` or ``#``)."""
    return _BAD_TEXT_CHARS.sub("?", str(text))[:max_len]


def signal_name(name: str, field: str, language: str) -> str:
    """A configured controller signal name, checked to be a valid, non-reserved identifier.

    ``field`` names the cell field (``"io.grip_signal"``) for the error message. Signal names
    are refused rather than sanitised: a renamed signal would not be the configured one.
    """
    ok = bool(_IDENT_RE.match(name)) and len(name) <= MAX_IDENTIFIER
    reserved = name.upper() in RAPID_RESERVED if language == "rapid" else name in URSCRIPT_RESERVED
    if not ok or reserved:
        raise InputError(f"cell field '{field}': {comment_text(name)!r} is not a valid "
                         f"{language} signal name (letters, digits, '_', starting with a letter, "
                         f"at most {MAX_IDENTIFIER} characters, not a keyword)")
    return name


def fixed(x: float, digits: int) -> str:
    """``x`` with ``digits`` decimals, never ``-0.000`` (controllers' number literals)."""
    s = f"{x:.{digits}f}"
    return "0." + "0" * digits if s.lstrip("-").strip("0.") == "" else s


def floor_to(x: float, digits: int) -> float:
    """``x`` rounded down to ``digits`` decimals (speeds: never above the validated value)."""
    k = 10 ** digits
    return math.floor(x * k + 1e-9) / k
