"""Benchmark (prints, never asserts a time): forward kinematics and dense line IK per CPU
second, on the UR10e and the IRB 4600.

- FK single (``fk_matrix``, ``fk_jacobian``) and batched (``fk_batch`` and the cell TCP's
  ``p_WT``, which the timing verification and the spline deviation call on every trajectory)
  for the batch sizes the planner uses (median 170, up to a few thousand samples);
- ``ik_all`` (one pose, every branch wrapped into the limits);
- ``line_ik`` (batched analytic IK on the start's branch) against ``newton_line_ik`` (the Newton
  stepping it replaces) on the same successful random lines (0.3 m / 0.5 rad) in the same run.

Run: ``pytest tests/benchmarks/bench_fk.py -m benchmark -s``. Figures: best of the repeats,
CPU seconds (``time.process_time``).
Frames: W world, B base, F flange, T TCP. Units: m, rad.
"""

import time

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_masonry import PLANNING_DIR
from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.line_ik import LineIKError, line_ik, newton_line_ik
from drake_masonry.kinematics.tcp import CellTcp
from drake_masonry.spec.cell import Workcell

CELLS = {"ur10e": "ur10e_cell.yaml", "irb4600": "irb4600_cell.yaml"}


def _cpu_rate(fn, n: int, budget: float = 0.3) -> float:
    """Best over repeats (≥ 3, about ``budget`` CPU s in all): ``n`` / CPU seconds of ``fn()``."""
    best, spent, k = float("inf"), 0.0, 0
    while k < 3 or spent < budget:
        t0 = time.process_time()
        fn()
        dt = time.process_time() - t0
        best, spent, k = min(best, dt), spent + dt, k + 1
    return n / best


def _lines(arm, n: int, seed: int = 5):
    """``n`` random lines (q0, X0, X1) that the Newton stepping can follow."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q0 = rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi))
        X0 = arm.fk(q0)
        X1 = RigidTransform(X0.rotation() @ RotationMatrix(RollPitchYaw(rng.normal(size=3) * 0.5)),
                            X0.translation() + rng.normal(size=3) * 0.3)
        try:
            newton_line_ik(arm, X0, X1, q0)
        except LineIKError:
            continue
        out.append((q0, X0, X1))
    return out


@pytest.mark.benchmark
def test_bench_fk_and_line_ik():
    print(f"\n[bench_fk] {time.strftime('%Y-%m-%d')} 2-core machine, CPU s, best of repeats")
    for name, cell_file in CELLS.items():
        arm = arm_kinematics(name)
        tcp = CellTcp.of(Workcell.load(PLANNING_DIR / "cells" / cell_file))
        rng = np.random.default_rng(0)
        Q = rng.uniform(-3, 3, (5000, 6))
        one = [Q[i] for i in range(200)]
        single = _cpu_rate(lambda arm=arm, one=one: [arm.fk_matrix(q) for q in one], len(one))
        jac = _cpu_rate(lambda arm=arm, one=one: [arm.fk_jacobian(q) for q in one], len(one))
        print(f"  {name:8s} single: fk_matrix {single:9,.0f} /s, fk_jacobian {jac:9,.0f} /s")
        for n in (170, 1000, 5000):
            batch = _cpu_rate(lambda arm=arm, n=n: arm.fk_batch(Q[:n]), n)
            p_wt = _cpu_rate(lambda tcp=tcp, n=n: tcp.p_WT(Q[:n]), n)
            print(f"  {name:8s} n = {n:5d}: fk_batch {batch:12,.0f} poses/s, p_WT "
                  f"{p_wt:12,.0f} points/s")
        X = [arm.fk(q) for q in one]
        ik = _cpu_rate(lambda arm=arm, X=X, one=one: [arm.ik_all(x, q) for x, q in zip(X, one)],
                       len(X))
        print(f"  {name:8s} ik_all (one pose, all branches in limits): {ik:9,.0f} poses/s")
        lines = _lines(arm, 100)
        rates = {}
        for label, fn in (("line_ik", line_ik), ("newton_line_ik", newton_line_ik)):
            rates[label] = _cpu_rate(lambda fn=fn, arm=arm, lines=lines: [
                fn(arm, X0, X1, q0) for q0, X0, X1 in lines], len(lines), budget=1.0)
        n_samples = np.mean([len(line_ik(arm, X0, X1, q0)) for q0, X0, X1 in lines])
        print(f"  {name:8s} lines ({n_samples:.0f} samples each on average): line_ik "
              f"{rates['line_ik']:7,.0f} lines/s, newton_line_ik {rates['newton_line_ik']:7,.0f} "
              f"lines/s ({rates['line_ik'] / rates['newton_line_ik']:.1f}x)")
