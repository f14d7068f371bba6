"""Benchmark of the online loop in simulation on the 21-brick reference wall (UR10e cell).

Frames: W world, O brick. Units in code: s; printed figures in CPU s and ms per brick. Prints
figures only (no timed assertions). Run: ``pytest tests/benchmarks/bench_run.py -m benchmark -s``.
"""

from __future__ import annotations

import csv
import time

import pytest

from drake_masonry.cli.inputs import load_inputs
from drake_masonry.run.backend import SimBackend
from drake_masonry.run.loop import OnlineRun
from drake_masonry.spec.tolerance import load_config


@pytest.mark.benchmark
def test_bench_online_run(tmp_path):
    wall, cell = load_inputs("planning/walls/running_bond_21.yaml")
    c0 = time.process_time()
    backend = SimBackend(wall, cell, load_config(None), cell.seed)
    result = OnlineRun(wall, cell, backend, tmp_path / "run.csv", cell.seed,
                       progress=False).run()
    cpu = time.process_time() - c0
    assert result.status == "completed"
    per_state: dict[str, float] = {}
    for r in csv.DictReader(open(tmp_path / "run.csv")):
        if r["state"] in ("correct", "recheck", "generate"):
            per_state[r["state"]] = per_state.get(r["state"], 0.0) + float(r["end"]) - float(
                r["start"])
    n = len(wall.bricks)
    print(f"\n{wall.name}: {n} bricks, {cpu:.1f} CPU s in all ({cpu / n * 1e3:.0f} ms/brick, "
          "incl. planner/scene set-up and ray-cast scans)")
    print("wall-clock per brick: " + ", ".join(f"{k} {v / n * 1e3:.0f} ms"
                                                for k, v in per_state.items()))
