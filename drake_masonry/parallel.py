"""Work spread over the cores of this machine: forked worker processes that inherit the
caller's state (a Drake planner, a study) instead of pickling it.

Units: none (counts of processes).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator


def default_workers() -> int:
    """The cores this process may run on (Linux affinity, else the CPU count)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def can_fork() -> bool:
    """Whether worker processes can be forked here (they then inherit the caller's state,
    which need not be picklable: a Drake planner, a plan's trajectory objects)."""
    return "fork" in multiprocessing.get_all_start_methods()


def pool_map(fn: Callable, *iterables, workers: int, chunksize: int) -> Iterator:
    """``fn`` over ``zip(*iterables)`` in ``workers`` processes (forked where the platform
    allows, so ``fn`` and the state it holds are inherited, not pickled); results in order.
    (The executor is imported here: a run on one core never loads it.)"""
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context(
        "fork" if can_fork() else None)
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(fn,)) as pool:
        yield from pool.map(_worker_call, *iterables, chunksize=chunksize)


_WORKER_FN: Callable | None = None


def _init_worker(fn: Callable) -> None:
    global _WORKER_FN
    _WORKER_FN = fn


def _worker_call(*args):
    return _WORKER_FN(*args)
