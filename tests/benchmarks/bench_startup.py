"""Benchmark (prints, never asserts a time): start-up of the command line.

Run: ``pytest tests/benchmarks/bench_startup.py -m benchmark -s``. CPU seconds (user + system)
of each child process (``resource.RUSAGE_CHILDREN``), median of 5; ``validate`` once (its
planning dominates). Then the parts of that ``validate --json`` run, timed
(``time.process_time``) in a fresh interpreter that runs the command's steps one by one:
imports, reading the inputs, the plan, the export gate, the table, the JSON.
"""

import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drake_masonry import PLANNING_DIR

ROOT = Path(__file__).resolve().parents[2]


def _child_cpu(argv: list[str]) -> float:
    """CPU seconds of ``python -m drake_masonry.cli *argv`` in a fresh interpreter."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, "-m", "drake_masonry.cli", *argv], env=env, check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


@pytest.mark.benchmark
def test_bench_startup(tmp_path):
    print(f"\n[bench_startup] {time.strftime('%Y-%m-%d')} 2-core machine")
    for argv in (["--help"], ["validate", "--help"], ["validate", "missing.yaml"]):
        cpu = statistics.median(_child_cpu(argv) for _ in range(5))
        print(f"  drake-masonry {' '.join(argv)}: {cpu:.2f} CPU s")
    wall = PLANNING_DIR / "walls" / "nonstandard_28.yaml"
    cpu = _child_cpu(["validate", str(wall), "--quiet", "--json", str(tmp_path / "p.json")])
    print(f"  drake-masonry validate nonstandard_28 --json: {cpu:.2f} CPU s")


_PARTS = """
import json, os, sys, time
T = time.process_time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the CLI does
c = [T()]
from drake_masonry.cli.commands.validate import apply_export_gate
from drake_masonry.cli.inputs import load_inputs
from drake_masonry.planner.planner import plan_build
from drake_masonry.reports.table import format_table
from drake_masonry.spec.io import atomic_write_text
import drake_masonry.export.gate
import gc
c.append(T())
wall, cell = load_inputs(sys.argv[1])
c.append(T())
gc.freeze()  # as validated_plan does, for the plan and the gate
plan = plan_build(wall, cell, keep_samples=False)
c.append(T())
apply_export_gate(plan, cell)
gc.unfreeze()
c.append(T())
format_table(plan, None)
c.append(T())
atomic_write_text(sys.argv[2], plan.to_json() + "\\n")
c.append(T())
names = ("import", "inputs", "plan", "export gate", "table", "JSON")
print(json.dumps({n: b - a for n, a, b in zip(names, c, c[1:])}))
"""


@pytest.mark.benchmark
def test_bench_validate_parts(tmp_path):
    """CPU per part of ``validate nonstandard_28 --json`` (best of 3 fresh interpreters)."""
    wall = PLANNING_DIR / "walls" / "nonstandard_28.yaml"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    runs = [json.loads(subprocess.run(
        [sys.executable, "-c", _PARTS, str(wall), str(tmp_path / "p.json")], env=env,
        check=True, capture_output=True, text=True).stdout.splitlines()[-1]) for _ in range(3)]
    print(f"\n[bench_startup] validate nonstandard_28 --json by part, {time.strftime('%Y-%m-%d')}, "
          "best of 3 (CPU s):")
    for name in runs[0]:
        print(f"  {name:12s} {min(r[name] for r in runs):.3f}")
