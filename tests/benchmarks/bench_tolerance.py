"""Benchmark of the tolerance Monte Carlo on nonstandard_28 (single process).

Frames: W world, O brick. Units in code: m, s; printed figures in trials/s, ms, MiB. Prints
figures only (no timed assertions). Run:
``pytest tests/benchmarks/bench_tolerance.py -m benchmark -s``.
"""

from __future__ import annotations

import resource

import pytest

from drake_masonry.cli.inputs import load_inputs
from drake_masonry.spec.tolerance import load_config
from drake_masonry.tolerance.study import benchmark


@pytest.mark.benchmark
def test_bench_tolerance_trials_per_second():
    wall, cell = load_inputs("planning/walls/nonstandard_28.yaml")
    base = load_config()
    print(f"\n{wall.name}: {len(wall.bricks)} bricks; target >= 5 adaptive trials/s")
    print("mode        sensor    recheck   trials/s  ms/trial  sense  correct  recheck  "
          "physics  other [ms/trial]  peak traced [KiB]")
    cases = [("open-loop", "model", "descent", 100), ("adaptive", "model", "descent", 100),
             ("adaptive", "model", "none", 100), ("adaptive", "raycast", "descent", 10)]
    for mode, sensor, recheck, n in cases:
        cfg = base.model_copy(update={"sensor": sensor, "recheck": recheck})
        r = benchmark(wall, cell, cfg, mode, n)
        ms = 1e3 / r["trials_per_s"]
        p = {k: v * 1e3 for k, v in r["parts_s"].items()}
        other = ms - sum(p.values())
        print(f"{mode:11s} {sensor:9s} {recheck:8s} {r['trials_per_s']:9.1f} {ms:9.1f} "
              f"{p['sense']:6.1f} {p['correct']:8.1f} {p['recheck']:8.1f} {p['physics']:8.1f} "
              f"{other:6.1f}            {r['peak_bytes'] / 1024:8.0f}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"process peak RSS {rss:.0f} MiB (includes drake/trimesh imports)")
    print("'sense' = measurement model or ray-cast scans + estimates; 'physics' = true-world "
          "descent sweep (FCL), bed model, footprint tests; 'other' = sampling, bookkeeping.")
