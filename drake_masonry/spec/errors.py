"""Errors that reach the user as one clear line (the CLI maps them to exit code 2).
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: a malformed file, a NaN, a degenerate scan, an unreachable brick, ...

    The message is one line that names the file/field/brick at fault. The CLI prints it as
    ``error: <message>`` and exits with code 2, without a traceback.
    """


class PlanningError(RuntimeError):
    """A plan could not be produced for a reason that is not bad input (reported, exit 1)."""
