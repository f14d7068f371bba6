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
    cpus, walls, phases = [], [], []
    for _ in range(5):
        c0, t0 = time.process_time(), time.perf_counter()
        planner = Planner(wall, cell)
        plan = planner.plan()
        cpus.append(time.process_time() - c0)
        walls.append(time.perf_counter() - t0)
        phases.append(dict(planner.stopwatch.totals))
        assert plan.ok
    med = statistics.median(cpus)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB -> MiB
    print(f"\n[bench_validate] {time.strftime('%Y-%m-%d')} 2-core machine, nonstandard_28 on "
          f"ur10e_cell, {len(cpus)} runs, single process, Planner(...).plan() in-process")
    print(f"  CPU: median {med:.2f} s, best {min(cpus):.2f} s "
          f"(runs: {', '.join(f'{c:.2f}' for c in cpus)}); "
          f"wall-clock median {statistics.median(walls):.2f} s")
    wall_med = statistics.median(walls)
    for k in ("ik", "collision", "timing"):
        v = statistics.median(p[k] for p in phases)
        print(f"  {k:<10} {v:6.2f} s wall-clock ({v / wall_med * 100:4.1f} %)")
    rest = wall_med - sum(statistics.median(p[k] for p in phases) for k in ("ik", "collision",
                                                                              "timing"))
    print(f"  other      {rest:6.2f} s  (projection search, occlusion rays, bookkeeping)")
    print(f"  peak resident memory of the process: {peak:.0f} MiB (includes Drake)")
    chk = planner.checker
    print(f"  signed-distance queries: {chk.n_queries}; samples certified in the far field "
          f"without a query: {chk.n_far}; checks reused without a query "
          f"(incremental re-checking): {chk.recheck.n_reused}")
