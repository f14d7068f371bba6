"""Time spent per phase of planning (IK, collision checking, timing), for the benchmarks and
the phase figures of the docs.

Units: seconds (wall-clock, ``time.perf_counter``).
"""

from __future__ import annotations

import time


class Stopwatch:
    """Accumulates wall-clock time [s] per phase in :attr:`totals`:
    ``with stopwatch("ik"): ...``."""

    def __init__(self):
        self.totals = {"ik": 0.0, "collision": 0.0, "timing": 0.0}

    def __call__(self, phase: str) -> _Lap:
        return _Lap(self.totals, phase)


class _Lap:
    """One timed ``with`` block of a :class:`Stopwatch` (a plain class: 0.6 µs a block against
    2.7 µs for a generator-based context manager, at thousands of blocks per wall)."""

    __slots__ = ("totals", "phase", "t0")

    def __init__(self, totals: dict, phase: str):
        self.totals, self.phase = totals, phase

    def __enter__(self) -> None:
        self.t0 = time.perf_counter()

    def __exit__(self, *exc) -> None:
        self.totals[self.phase] += time.perf_counter() - self.t0
