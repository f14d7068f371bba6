"""Benchmark (prints, never asserts a time): ``validate`` of facade_1000 (1,093 bricks) on the
IRB 4600 track cell — the reach pre-check, the station choice and the whole build, its
stations planned on every core (``BENCH_JOBS`` workers to choose; 1: one process), the
plan without the timed samples, as ``validate --json F`` (no ``--trajectories``) keeps it.

Run: ``pytest tests/benchmarks/bench_track.py -m benchmark -s`` (minutes).
"""

import os
import resource
import time

import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.cli.inputs import check_reach, load_inputs
from drake_masonry.plan import Relocate
from drake_masonry.planner.build import default_jobs
from drake_masonry.planner.planner import Planner
from drake_masonry.planner.stations import plan_stations


def _cpu() -> float:
    """CPU seconds (user + system) of this process and its finished worker processes."""
    return sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),
                                                 resource.getrusage(resource.RUSAGE_CHILDREN)))


@pytest.mark.benchmark
def test_bench_validate_facade_on_the_track():
    wall, cell = load_inputs(PLANNING_DIR / "walls" / "facade_1000.yaml",
                             PLANNING_DIR / "cells" / "irb4600_track_cell.yaml")
    jobs = int(os.environ.get("BENCH_JOBS", default_jobs(len(wall.bricks))))
    t0 = time.process_time()
    check_reach(wall, cell, "facade_1000")
    t_pre = time.process_time() - t0
    t0 = time.process_time()
    stations = plan_stations(wall, cell)
    t_st = time.process_time() - t0
    t0, w0 = _cpu(), time.perf_counter()
    plan = Planner(wall, cell).plan(jobs=jobs, keep_samples=False)  # as validate --json F
    cpu, wall_s = _cpu() - t0, time.perf_counter() - w0
    peak = max(resource.getrusage(who).ru_maxrss for who in (
        resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)) / 1024  # Linux: KiB -> MiB
    moves = sum(isinstance(s, Relocate) for t in plan.tasks for s in t.steps)
    print(f"\n[bench_track] {time.strftime('%Y-%m-%d')} 2-core machine, facade_1000 "
          f"({len(wall.bricks)} bricks) on irb4600_track_cell, {jobs} worker process(es)")
    print(f"  reach pre-check {t_pre * 1e3:.1f} ms CPU; stations {t_st:.2f} s CPU: "
          + ", ".join(f"{s.s:g} m ({len(s.bricks)})" for s in stations))
    print(f"  build: {cpu:.1f} s CPU over all processes "
          f"({cpu / len(wall.bricks) * 1e3:.0f} ms/brick), {wall_s:.1f} s wall-clock; "
          f"{moves} relocations; {len(plan.failed())} bricks failed: "
          f"{', '.join(t.brick_id for t in plan.failed())}; build time "
          f"{plan.total_time / 3600:.1f} h")
    print(f"  peak resident memory of one process: {peak:.0f} MiB (includes Drake)")
