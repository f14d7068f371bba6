"""Benchmark of the tolerance Monte Carlo on nonstandard_28 and running_bond_21.

Frames: W world, O brick. Units in code: m, s; printed figures in trials/s, bricks/s, ms,
KiB. Prints figures only (no timed assertions), with the date and the machine. Run:
``pytest tests/benchmarks/bench_tolerance.py -m benchmark -s``.

Per-core rates are trials (bricks) per CPU second of this process (``time.process_time``,
printed as ``CPU s``), serial; bricks/s counts every brick whose cycle ran (open-loop trials
stop at the first collision); the stage parts are CPU ms per trial. The parallel line runs
:meth:`Simulator.run` with one worker per core and prints its wall-clock time and the
workers' CPU seconds (equal to the serial CPU when the parallel run costs nothing extra; the
wall-clock time shows how many cores were free on a shared machine).
"""

from __future__ import annotations

import datetime
import os
import platform
import time
import tracemalloc

import pytest

from drake_masonry.cli.inputs import load_inputs
from drake_masonry.parallel import default_workers
from drake_masonry.spec.tolerance import load_config
from drake_masonry.tolerance.study import Simulator

TARGET = 100.0  # adaptive trials/s per core (model sensor)


def _serial(sim: Simulator, mode: str, trials: int) -> dict:
    """CPU-time rates and per-stage wall-clock parts of ``trials`` serial trials."""
    sim.run_trial(mode, 10_000)  # warm-up (imports, caches)
    parts = dict.fromkeys(("sense", "correct", "recheck", "physics"), 0.0)
    bricks = 0
    t0 = time.process_time()
    for i in range(trials):
        r = sim.run_trial(mode, i)
        bricks += r.n_attempted
        for k in parts:
            parts[k] += r.timing[k]
    cpu = time.process_time() - t0
    tracemalloc.start()
    for i in range(3):
        sim.run_trial(mode, trials + i)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {"trials_per_s": trials / cpu, "bricks_per_s": bricks / cpu, "peak": peak,
            "cpu": cpu, "ms": {k: v / trials * 1e3 for k, v in parts.items()}}


def _machine() -> str:
    """Date (UTC), processor, cores and load of this machine, for the printed figures."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    cpu = platform.processor() or platform.machine()
    if os.path.exists("/proc/cpuinfo"):
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")),
                       cpu)
    return (f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, {cpu}, "
            f"{os.cpu_count()} cores, load {load:.1f}, Python {platform.python_version()}")


#: (mode, sensor, recheck, trials) per wall; raycast (≈ 0.5 s a trial) on the first wall only.
CASES = [("open-loop", "model", "descent", 400), ("adaptive", "model", "descent", 300),
         ("adaptive", "model", "none", 300)]
WALLS = ("planning/walls/nonstandard_28.yaml", "planning/walls/running_bond_21.yaml")


@pytest.mark.benchmark
def test_bench_tolerance_trials_per_second():
    base = load_config()
    print(f"\n{_machine()}; target >= {TARGET:.0f} adaptive trials/s per core on "
          "nonstandard_28 (model sensor)")
    print("wall             mode        sensor    recheck  trials   CPU s  trials/s/core  "
          "bricks/s/core   sense  correct  recheck  physics [CPU ms/trial]  peak [KiB]")
    for k, path in enumerate(WALLS):
        wall, cell = load_inputs(path)
        cases = CASES + ([("adaptive", "raycast", "descent", 5)] if k == 0 else [])
        for mode, sensor, recheck, n in cases:
            cfg = base.model_copy(update={"sensor": sensor, "recheck": recheck})
            r = _serial(Simulator(wall, cell, cfg), mode, n)
            ms = r["ms"]
            print(f"{wall.name:16s} {mode:11s} {sensor:9s} {recheck:8s} {n:6d} {r['cpu']:7.2f} "
                  f"{r['trials_per_s']:14.1f} {r['bricks_per_s']:14.0f} {ms['sense']:7.2f} "
                  f"{ms['correct']:8.2f} {ms['recheck']:8.2f} {ms['physics']:8.2f}"
                  f"                {r['peak'] / 1024:8.0f}")
    wall, cell = load_inputs(WALLS[0])
    workers = default_workers()
    sim = Simulator(wall, cell, base)
    n = 400
    t0, c0 = time.perf_counter(), os.times()
    sim.run(modes=["adaptive"], trials=n, workers=workers)
    dt, c1 = time.perf_counter() - t0, os.times()
    cpu = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
    print(f"parallel ({wall.name}): {n} adaptive trials on {workers} workers: {dt:.2f} s wall = "
          f"{n / dt:.1f} trials/s; workers' CPU {cpu:.2f} s = {n / cpu:.1f} trials/s per core "
          f"(start-up included)")
