"""Benchmarks of drake_masonry.planner.timing (prints figures; no timed assertions).

Run: ``pytest tests/benchmarks/bench_timing.py -m benchmark -s``. Figures are CPU seconds
(``time.process_time``), median of the repeats, printed in ms; and the planner's own timing
calls of nonstandard_28 on the UR10e cell replayed: ``time_path`` / ``time_joint_move`` calls
per CPU second, with the CPU share of the cell's TCP forward kinematics.
Frames: W world, T TCP. Units: seconds, radians, metres (printed in ms / mm where said).
"""

from __future__ import annotations

import sys
import time
from functools import partial
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "planner"))
import test_timing as helpers  # noqa: E402  (the inline arm and limits of the unit tests)
from pydrake.multibody.optimization import CalcGridPointsOptions, Toppra

import drake_masonry.planner.planner as planner_mod
from drake_masonry import PLANNING_DIR
from drake_masonry.cli.inputs import load_inputs
from drake_masonry.kinematics.tcp import CellTcp
from drake_masonry.planner.timing.joint_move import time_joint_move
from drake_masonry.planner.timing.limits import PlantTcpModel
from drake_masonry.planner.timing.options import TimingOptions
from drake_masonry.planner.timing.path import path_deviation, spline_path
from drake_masonry.planner.timing.path_move import time_path, toppra_grid, toppra_trajectory
from drake_masonry.planner.timing.trajectories import PathTrajectory, PolynomialTrajectory
from drake_masonry.planner.timing.verify import verify, verify_trajectory

pytestmark = pytest.mark.benchmark
REPEATS = 7


def _median_time(f, repeats=REPEATS):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.process_time()
        out = f()
        times.append(time.process_time() - t0)
    return float(np.median(times)), out


@pytest.fixture(scope="module")
def arm():
    plant, frame_T = helpers.make_arm()
    return plant, frame_T, PlantTcpModel(plant, frame_T), helpers.ur10e_limits()


def test_bench_joint_moves(arm):
    plant, frame_T, tcp, limits = arm
    cases = {
        "far (TCP-capped)": (helpers.Q_A, helpers.Q_B),
        "wrist only": (helpers.Q_A, helpers.Q_A + np.array([0, 0, 0, 0, 0, 2.5])),
    }
    print()
    for name, (q0, q1) in cases.items():
        t_med, dut = _median_time(partial(time_joint_move, q0, q1, limits, tcp))
        t_ver, rep = _median_time(partial(verify, dut, limits, tcp, 0.25))
        print(f"joint move {name:17s}: {t_med * 1e3:7.1f} ms (median of {REPEATS}), "
              f"verify {t_ver * 1e3:6.1f} ms; duration {dut.duration:.3f} s, "
              f"max |v_WT| {rep.max_tcp_speed:.4f} m/s, joint speed ratio "
              f"{rep.max_joint_speed_ratio:.3f}, FD error bound {rep.speed_error_bound:.1e} m/s")
    # The same joint line timed by TOPP-RA (no jerk limit; TCP cap as a constraint, not by
    # uniform time scaling).
    q0, q1 = cases["far (TCP-capped)"]
    t_med, dut = _median_time(lambda: time_path(np.linspace(q0, q1, 200), limits, tcp), 3)
    print(f"joint line far by TOPP-RA   : {t_med * 1e3:7.1f} ms (median of 3); duration "
          f"{dut.duration:.3f} s, max |v_WT| {dut.max_tcp_speed:.4f} m/s")


def test_bench_line_move(arm):
    plant, frame_T, tcp, limits = arm
    q_seed = np.array([0.3, -1.0, 1.6, -0.6, 1.2, 0.2])
    t_ik, (path_q, _) = _median_time(lambda: helpers.dense_line_ik(
        plant, frame_T, q_seed, helpers.LINE_DP_W), 1)
    print(f"\ndense IK of a 0.3 m line, {len(path_q)} samples: {t_ik * 1e3:.0f} ms")
    path = spline_path(path_q, tcp)
    dev_q, dev_tcp = path_deviation(path.cubic, path_q, tcp, n_per_seg=8)
    print(f"cubic spline vs sample polyline: {dev_q:.2e} rad, TCP {dev_tcp * 1e3:.2e} mm")
    for n_seg in (None, 150, 300):
        if n_seg is None:
            grid = np.asarray(Toppra.CalcGridPoints(path.q_of_s, CalcGridPointsOptions()))
            grid = grid.reshape(-1)
        else:
            grid = toppra_grid(path.q_of_s, n_seg)
        for target in (0.25, 0.24):
            t_med, s = _median_time(partial(toppra_trajectory, path.q_of_s, limits, plant,
                                            frame_T, target, grid), 3)
            traj = PathTrajectory(path, PolynomialTrajectory(s), "toppra", len(grid))
            rep = verify_trajectory(traj, limits, tcp, 0.25, 1e-3)
            print(f"TOPP-RA grid {len(grid):5d} pts, target {target:.2f}: {t_med * 1e3:6.1f} ms;"
                  f" raw max |v_WT| {rep.max_tcp_speed:.5f} m/s, accel ratio "
                  f"{rep.max_joint_accel_ratio:.4f}, duration {traj.duration:.4f} s")
    for method in ("toppra", "ruckig"):
        options = TimingOptions(line_method=method)
        t_med, dut = _median_time(partial(time_path, path_q, limits, tcp, options))
        rep = verify(dut, limits, tcp, 0.25)
        print(f"time_path({method:6s}) end to end: {t_med * 1e3:6.1f} ms (median of "
              f"{REPEATS}); duration {dut.duration:.4f} s, max |v_WT| "
              f"{rep.max_tcp_speed:.5f} m/s, accel ratio {rep.max_joint_accel_ratio:.4f}")


@pytest.fixture(scope="module")
def plan_calls():
    """Every ``time_path`` / ``time_joint_move`` call ``(kind, function, args)`` of one plan
    of nonstandard_28 on the UR10e cell."""
    wall, cell = load_inputs(PLANNING_DIR / "walls" / "nonstandard_28.yaml")
    calls = []

    def record(kind, f):
        def wrapper(*args):
            calls.append((kind, f, args))
            return f(*args)
        return wrapper

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(planner_mod, "time_path", record("path", time_path))
        mp.setattr(planner_mod, "time_joint_move", record("joint", time_joint_move))
        assert planner_mod.Planner(wall, cell).plan().ok
    return calls


def test_bench_plan_timing_calls(plan_calls, monkeypatch):
    """``time_path`` and ``time_joint_move`` calls per CPU second on the calls one plan of
    nonstandard_28 makes (best of 3 replays), and how much of it the TCP FK takes."""
    calls = plan_calls
    fk = {"cpu": 0.0, "samples": 0}
    p_WT = CellTcp.p_WT

    def timed_p_WT(self, Q):
        c0 = time.process_time()
        p = p_WT(self, Q)
        fk["cpu"] += time.process_time() - c0
        fk["samples"] += len(p)
        return p

    monkeypatch.setattr(CellTcp, "p_WT", timed_p_WT)
    print(f"\n[bench_timing] {time.strftime('%Y-%m-%d')} 2-core machine, the timing calls of "
          "one plan of nonstandard_28 (ur10e_cell) replayed, best of 3")
    for kind in ("path", "joint"):
        todo = [(f, args) for k, f, args in calls if k == kind]
        best = (float("inf"), 0.0, 0)
        for _ in range(3):
            fk.update(cpu=0.0, samples=0)
            c0 = time.process_time()
            for f, args in todo:
                f(*args)
            cpu = time.process_time() - c0
            best = min(best, (cpu, fk["cpu"], fk["samples"]))
        cpu, fk_cpu, n_fk = best
        name = "time_path" if kind == "path" else "time_joint_move"
        print(f"  {name:<15} {len(todo):4d} calls in {cpu:.3f} CPU s: {len(todo) / cpu:6.0f} "
              f"calls/s; TCP FK {fk_cpu:.3f} s ({fk_cpu / cpu * 100:.0f} %, {n_fk} samples)")
