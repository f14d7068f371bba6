"""Benchmark (prints, never asserts a time): ``validate`` of nonstandard_28 on the UR10e cell.

Run: ``pytest tests/benchmarks/bench_validate.py -m benchmark -s``
"""

import resource
import statistics
import time

import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.cli.inputs import load_inputs
from drake_masonry.planner.planner import Planner


@pytest.mark.benchmark
def test_bench_validate_nonstandard_28():
    wall, cell = load_inputs(PLANNING_DIR / "walls" / "nonstandard_28.yaml")
    walls, phases = [], []
    for _ in range(3):
        t0 = time.perf_counter()
        planner = Planner(wall, cell)
        plan = planner.plan()
        walls.append(time.perf_counter() - t0)
        phases.append(dict(planner.stopwatch.totals))
        assert plan.ok
    med = statistics.median(walls)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB -> MiB
    print(f"\n[bench_validate] {time.strftime('%Y-%m-%d')} 2-core machine, nonstandard_28 on "
          f"ur10e_cell, {len(walls)} runs, single process")
    print(f"  wall-clock: median {med:.2f} s (runs: {', '.join(f'{w:.2f}' for w in walls)})")
    for k in ("ik", "collision", "timing"):
        v = statistics.median(p[k] for p in phases)
        print(f"  {k:<10} {v:6.2f} s  ({v / med * 100:4.1f} %)")
    rest = med - sum(statistics.median(p[k] for p in phases) for k in ("ik", "collision",
                                                                         "timing"))
    print(f"  other      {rest:6.2f} s  (projection search, occlusion rays, bookkeeping)")
    print(f"  peak resident memory of the process: {peak:.0f} MiB (includes Drake)")
    print(f"  signed-distance queries: {planner.checker.n_queries}")
