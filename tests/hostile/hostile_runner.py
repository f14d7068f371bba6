"""Run command lines of ``drake-masonry`` in forked children with resource limits.

Units: seconds [s], bytes. ``python hostile_runner.py CASES.json RESULTS.json``: CASES is a
list of ``{"id", "argv", "cwd"}``; each case runs ``drake_masonry.cli.main.main(argv)`` in a
child forked from this process (the package is imported once, so a case's time is its own
work), with the address space capped at this process's plus ``--memory`` bytes and a wall
clock alarm of ``--timeout`` seconds. RESULTS gets per case: exit code (or the signal),
stdout, stderr, wall time [s] and the child's peak resident memory above its resident memory
at the fork [bytes] (None if the child died before writing it, e.g. on the alarm).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import sys
import tempfile
import time
import traceback

import drake_masonry.cli.main as cli
import drake_masonry.export  # noqa: F401 - heavy imports done once, before the forks
import drake_masonry.planner.planner  # noqa: F401
import drake_masonry.reports.coverage  # noqa: F401
import drake_masonry.reports.cyclelog  # noqa: F401
import drake_masonry.tolerance.study  # noqa: F401


def _status_kb(key: str) -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith(key))


def _child(case: dict, out: str, err: str, mem: str, memory: int, timeout: float) -> None:
    """In the forked child: limits, redirections, the command line; never returns.

    Writes to ``mem`` its peak resident memory above its resident memory at the start [bytes].
    """
    rc = 1
    rss0 = _status_kb("VmRSS:") * 1024
    try:
        limit = _status_kb("VmSize:") * 1024 + memory
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        signal.alarm(int(timeout))
        os.chdir(case["cwd"])
        for fd, path in ((1, out), (2, err)):
            os.dup2(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), fd)
        sys.stdout = open(1, "w", closefd=False)
        sys.stderr = open(2, "w", closefd=False)
        rc = cli.main(case["argv"])
    except SystemExit as e:
        rc = e.code if isinstance(e.code, int) else 1
    except BaseException:
        traceback.print_exc()
        rc = 1
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        with open(mem, "w") as f:
            f.write(str(_status_kb("VmHWM:") * 1024 - rss0))
        os._exit(rc)


def run_case(case: dict, memory: int, timeout: float) -> dict:
    """Fork, run one case, and collect what it did."""
    with tempfile.TemporaryDirectory() as tmp:
        out, err, mem = (os.path.join(tmp, n) for n in ("out", "err", "mem"))
        t0 = time.monotonic()
        pid = os.fork()
        if pid == 0:
            _child(case, out, err, mem, memory, timeout)
        _, status = os.waitpid(pid, 0)
        wall = time.monotonic() - t0
        texts = [open(p, errors="replace").read() if os.path.exists(p) else ""
                 for p in (out, err, mem)]
    return {"id": case["id"], "rc": os.waitstatus_to_exitcode(status), "stdout": texts[0],
            "stderr": texts[1], "seconds": wall,
            "memory": int(texts[2]) if texts[2] else None}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("cases")
    p.add_argument("results")
    p.add_argument("--memory", type=int, default=500 * 2**20, help="bytes above the parent")
    p.add_argument("--timeout", type=float, default=10.0, help="alarm per case [s]")
    a = p.parse_args()
    with open(a.cases) as f:
        cases = json.load(f)
    results = [run_case(c, a.memory, a.timeout) for c in cases]
    with open(a.results, "w") as f:
        json.dump(results, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
