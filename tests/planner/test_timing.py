"""Tests of drake_masonry.planner.timing on a small inline 6-R arm with UR10e-like link lengths.

Frames: W world, T TCP (on the last joint's axis, so a pure joint-6 move leaves it still).
Units: metres, radians, seconds.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import ruckig
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve

import drake_masonry.planner.timing.path as timing_path
from drake_masonry.plan import Timing
from drake_masonry.planner.timing.joint_move import (
    joint_line_deviation,
    joint_line_gain,
    joint_line_trajectory,
    time_joint_move,
)
from drake_masonry.planner.timing.limits import TCP_SPEED_CAP, JointLimits, PlantTcpModel
from drake_masonry.planner.timing.options import TimingOptions
from drake_masonry.planner.timing.path import spline_path
from drake_masonry.planner.timing.path_move import time_path
from drake_masonry.planner.timing.trajectories import (
    JointLineTrajectory,
    PathTrajectory,
    RuckigTrajectory,
)
from drake_masonry.planner.timing.verify import (
    sample_times,
    sample_trajectory,
    static_timing,
    verify,
    verify_trajectory,
)
from drake_masonry.spec.errors import InputError, PlanningError

_LINK = """
  <link name="{name}">
    <inertial><mass value="1.0"/><origin xyz="0 0 0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>"""
_JOINT = """
  <joint name="{name}" type="revolute">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>
    <limit lower="{lo}" upper="{hi}" effort="100" velocity="3.2"/>
  </joint>"""
# (child, xyz of the joint in the parent [m], axis); lengths 0.18, 0.61, 0.57, 0.17, 0.12, 0.12.
_CHAIN = [("l1", "0 0 0.18", "0 0 1"), ("l2", "0 0 0", "0 1 0"), ("l3", "0.61 0 0", "0 1 0"),
          ("l4", "0.57 0.17 0", "0 1 0"), ("l5", "0 0 -0.12", "0 0 1"), ("l6", "0 0.12 0", "0 1 0")]
TWO_PI = 2.0 * math.pi
LOWER = np.array([-TWO_PI, -TWO_PI, -math.pi, -TWO_PI, -TWO_PI, -TWO_PI])  # [rad]
UPPER = -LOWER


def arm_urdf() -> str:
    parts = ['<?xml version="1.0"?>\n<robot name="arm6">', _LINK.format(name="base")]
    parent = "base"
    for i, (child, xyz, axis) in enumerate(_CHAIN):
        parts.append(_LINK.format(name=child))
        parts.append(_JOINT.format(name=f"j{i + 1}", parent=parent, child=child, xyz=xyz,
                                   axis=axis, lo=LOWER[i], hi=UPPER[i]))
        parent = child
    parts.append(_LINK.format(name="tcp"))
    parts.append('  <joint name="tcp_fixed" type="fixed"><parent link="l6"/><child link="tcp"/>'
                 '<origin xyz="0 0.15 0" rpy="0 0 0"/></joint>')
    parts.append('  <joint name="base_weld" type="fixed"><parent link="world"/>'
                 '<child link="base"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


def make_arm():
    """(plant, frame_T): a finalized 6-DOF plant and its TCP frame."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(arm_urdf(), "urdf")
    plant.Finalize()
    return plant, plant.GetFrameByName("tcp")


_FREE_BOX = """<?xml version="1.0"?>
<sdf version="1.7"><model name="box"><link name="box">
  <inertial><mass>1.0</mass></inertial></link></model></sdf>"""


def make_arm_and_free_box():
    """(plant, frame_T, arm instance): the arm plus a free body (13 positions)."""
    plant = MultibodyPlant(0.0)
    arm_instance = Parser(plant).AddModelsFromString(arm_urdf(), "urdf")[0]
    Parser(plant).AddModelsFromString(_FREE_BOX, "sdf")
    plant.Finalize()
    return plant, plant.GetFrameByName("tcp"), arm_instance


def ur10e_limits() -> JointLimits:
    deg = math.pi / 180.0
    return JointLimits(lower=LOWER, upper=UPPER,
                           velocity=np.array([120, 120, 180, 180, 180, 180]) * deg,
                           acceleration=np.full(6, 5.0), jerk=np.full(6, 50.0))


def t_min_1dof(d: float, v: float, a: float, j: float) -> float:
    """Analytic time-optimal rest-to-rest duration [s] of a jerk-limited move of length d."""
    a_eff = min(a, math.sqrt(v * j))
    if d >= v * (v / a_eff + a_eff / j):
        return d / v + v / a_eff + a_eff / j
    vp = 0.5 * a * (-a / j + math.sqrt((a / j) ** 2 + 4.0 * d / a))
    if vp >= a * a / j:
        return 2.0 * (vp / a + a / j)
    return 4.0 * (d / (2.0 * j)) ** (1.0 / 3.0)


def dense_line_ik(plant, frame_T, q_seed, dp_W, step=2.5e-3):
    """IK samples ``(k, 6)`` [rad] of the straight TCP line from FK(q_seed) by ``dp_W`` [m],
    orientation held, each solved from the previous solution."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q_seed)
    X_WT0 = frame_T.CalcPoseInWorld(ctx)
    n = max(2, math.ceil(np.linalg.norm(dp_W) / step) + 1)
    qs, q_prev = [np.asarray(q_seed, float)], np.asarray(q_seed, float)
    for u in np.linspace(0.0, 1.0, n)[1:]:
        p = X_WT0.translation() + u * np.asarray(dp_W)
        ik = InverseKinematics(plant, with_joint_limits=True)
        ik.AddPositionConstraint(frame_T, np.zeros(3), plant.world_frame(), p - 1e-7, p + 1e-7)
        ik.AddOrientationConstraint(frame_T, RotationMatrix(), plant.world_frame(),
                                    X_WT0.rotation(), 1e-6)
        prog = ik.prog()
        prog.AddQuadraticErrorCost(np.eye(6), q_prev, ik.q())
        result = Solve(prog, q_prev)
        assert result.is_success(), f"IK failed at u={u}"
        q_prev = result.GetSolution(ik.q())
        qs.append(q_prev)
    return np.array(qs), X_WT0


@pytest.fixture(scope="module")
def arm():
    plant, frame_T = make_arm()
    return plant, frame_T, PlantTcpModel(plant, frame_T)


@pytest.fixture(scope="module")
def line(arm):
    plant, frame_T, _ = arm
    q_seed = np.array([0.3, -1.0, 1.6, -0.6, 1.2, 0.2])
    return dense_line_ik(plant, frame_T, q_seed, dp_W=LINE_DP_W)


LINE_DP_W = 0.3 * np.array([0.2, -0.15, 0.16]) / np.linalg.norm([0.2, -0.15, 0.16])  # [m]
Q_A = np.array([0.0, -1.2, 1.5, -0.3, 0.5, 0.0])
Q_B = np.array([2.0, -0.6, 0.8, -1.5, -0.5, 1.0])


def check_rest_to_rest(timing: Timing, q0, q1):
    assert timing.t[0] == 0.0 and timing.t[-1] == pytest.approx(timing.duration, abs=1e-12)
    np.testing.assert_allclose(timing.q[0], q0, atol=1e-9)
    np.testing.assert_allclose(timing.q[-1], q1, atol=1e-9)
    np.testing.assert_allclose(timing.qd[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(timing.qd[-1], 0.0, atol=1e-9)
    assert np.all(np.diff(timing.t) > 0) and np.diff(timing.t).max() <= 0.01 + 1e-12


def test_joint_move_far_is_tcp_capped(arm):
    _, _, tcp = arm
    limits = ur10e_limits()
    dut = time_joint_move(Q_A, Q_B, limits, tcp)
    assert dut.method == "ruckig"
    check_rest_to_rest(dut, Q_A, Q_B)
    report = verify(dut, limits, tcp, v_tcp_max=0.25, dt=1e-3)
    assert report.ok and report.finite and report.within_position_limits
    assert report.max_tcp_speed <= 0.25
    assert 0.23 <= report.max_tcp_speed <= 0.24 + 1e-9  # runs at the target, not far below
    assert report.max_joint_speed_ratio < 0.9  # the TCP, not the joints, limits this move
    assert report.speed_error_bound < 1e-4  # [m/s] finite-difference error at 1 ms
    assert dut.max_tcp_speed == pytest.approx(report.max_tcp_speed)
    # Unconstrained duration is a lower bound (analytic, per joint).
    lower = max(t_min_1dof(abs(d), v, a, j) for d, v, a, j in zip(
        Q_B - Q_A, limits.velocity, limits.acceleration, limits.jerk, strict=True))
    assert dut.duration > lower
    # Straight line in joint space, dense check at 1 ms.
    ts = sample_times(dut.duration, 1e-3)
    assert joint_line_deviation(dut.trajectory.q(ts), Q_A, Q_B - Q_A) <= 1e-9


def test_joint_move_wrist_uses_joint_limits(arm):
    _, _, tcp = arm
    limits = ur10e_limits()
    q1 = Q_A + np.array([0, 0, 0, 0, 0, 2.5])  # joint 6 only: the TCP stays on its axis
    dut = time_joint_move(Q_A, q1, limits, tcp)
    check_rest_to_rest(dut, Q_A, q1)
    assert dut.max_tcp_speed < 1e-6
    assert dut.max_joint_speed_ratio >= 0.95
    t_est = t_min_1dof(2.5, limits.velocity[5], limits.acceleration[5], limits.jerk[5])
    assert t_est <= dut.duration <= 1.01 * t_est
    assert isinstance(dut.trajectory, RuckigTrajectory)  # the 6-DOF phase-synchronised profile
    assert dut.trajectory.traj.degrees_of_freedom == 6 and dut.method == "ruckig"


def test_joint_move_short_multi_joint_not_capped(arm):
    _, _, tcp = arm
    limits = ur10e_limits()
    q1 = Q_A + np.array([0, 0, 0, 0.02, 0.2, 1.5])  # wrist move, small TCP travel
    dut = time_joint_move(Q_A, q1, limits, tcp)
    report = verify(dut, limits, tcp, 0.25)
    assert report.ok and report.max_tcp_speed < 0.2
    # Phase sync: the slowest joint sets the pace; the duration is the max of the analytic
    # single-joint minima within a few per cent.
    t_est = max(t_min_1dof(abs(d), v, a, j) for d, v, a, j in zip(
        q1 - Q_A, limits.velocity, limits.acceleration, limits.jerk, strict=True) if d != 0)
    assert t_est * (1 - 1e-9) <= dut.duration <= 1.05 * t_est


def test_joint_move_scalar_fallback_matches_phase_sync(arm):
    _, _, tcp = arm
    limits = ur10e_limits()
    phase = time_joint_move(Q_A, Q_B, limits, tcp)
    scalar = time_joint_move(Q_A, Q_B, limits, tcp,
                             TimingOptions(joint_synchronization="scalar"))
    assert isinstance(phase.trajectory, RuckigTrajectory)
    assert isinstance(scalar.trajectory, JointLineTrajectory)
    assert scalar.trajectory.s_of_t.traj.degrees_of_freedom == 1
    assert scalar.duration == pytest.approx(phase.duration, rel=1e-3)
    ts = sample_times(scalar.duration, 1e-3)
    assert joint_line_deviation(scalar.trajectory.q(ts), Q_A, Q_B - Q_A) <= 1e-12
    assert verify(scalar, limits, tcp, 0.25).ok


def capped(scale: float) -> tuple[JointLimits, TimingOptions]:
    """The cap at ``scale`` × 0.25 m/s for the UR10e-like limits. The cap may not exceed
    0.25 m/s, so 10× is asked the equivalent way: the same arm 10× slower in time (limits
    scaled by (0.1, 0.01, 0.001), exact for rest-to-rest motions) under the 0.25 m/s cap."""
    limits = ur10e_limits()
    if scale > 1.0:
        limits = limits.scaled(1.0 / scale)
    cap = min(scale, 1.0) * TCP_SPEED_CAP
    return limits, TimingOptions(tcp_speed_max=cap, tcp_speed_target=0.96 * cap)


@pytest.mark.parametrize("scale", [0.1, 1.0, 10.0])
def test_joint_move_cap_boundaries(arm, scale):
    _, _, tcp = arm
    limits, options = capped(scale)
    cap = options.tcp_speed_max
    dut = time_joint_move(Q_A, Q_B, limits, tcp, options)
    report = verify(dut, limits, tcp, cap)
    assert report.ok and report.max_tcp_speed <= cap
    free = joint_line_trajectory(Q_A, Q_B, limits)  # the same move without a TCP cap
    if scale < 10.0:
        # TCP-limited: the path parameter cruises at v_target / G (G = max ‖dp/ds‖), with
        # joint-limited ramps: G / v_target ≤ duration ≤ G / v_target + the free move's time.
        G = joint_line_gain(Q_A, Q_B, tcp)
        cruise = G / (0.96 * cap)
        assert cruise <= dut.duration <= cruise + free.duration
        assert report.max_tcp_speed >= 0.9 * 0.96 * cap  # it really runs at the cap
    else:  # 10× the cap is above what the joints allow here: joint-limited
        assert dut.duration == pytest.approx(free.duration, rel=1e-9)
        assert report.max_joint_speed_ratio >= 0.95


def test_callable_tcp_and_stored_samples(arm):
    plant, frame_T, tcp = arm
    limits = ur10e_limits()
    f = PlantTcpModel(plant, frame_T).p_WT
    dut = time_joint_move(Q_A, Q_B, limits, f)
    assert dut.max_tcp_speed <= 0.24
    # Verification from the stored 10 ms samples only (as after a JSON round trip).
    stored = Timing(dut.method, dut.duration, dut.t, dut.q, dut.qd, dut.max_tcp_speed,
                    dut.max_joint_speed_ratio, dut.verify_dt)
    report = verify(stored, limits, tcp, 0.25)
    assert report.max_tcp_speed == pytest.approx(dut.max_tcp_speed, abs=2e-3)


def test_line_move_toppra(arm, line):
    plant, frame_T, tcp = arm
    path_q, X_WT0 = line
    limits = ur10e_limits()
    dut = time_path(path_q, limits, tcp)  # "auto" with an arm-only plant: TOPP-RA
    assert dut.method == "toppra" and isinstance(dut.trajectory, PathTrajectory)
    # The dense grid: TCP spacing ≤ 2 mm on the 0.3 m line (≥ 150 segments).
    assert dut.trajectory.grid_points >= 151
    check_rest_to_rest(dut, path_q[0], path_q[-1])
    report = verify(dut, limits, tcp, 0.25)
    assert report.ok
    assert report.max_tcp_speed <= 0.25
    assert report.max_joint_speed_ratio <= 1.0 + 1e-6
    # It really runs near the cap in the middle of the line.
    ts = sample_times(dut.duration, 1e-3)
    p = tcp.p_WT(dut.trajectory.q(ts))
    speed = np.linalg.norm(np.gradient(p, ts, axis=0), axis=1)
    mid = (ts > 0.4 * dut.duration) & (ts < 0.6 * dut.duration)
    assert speed[mid].min() >= 0.2
    assert dut.duration >= 0.3 / 0.25
    # The spline stays on the checked samples' polyline to well under a millimetre.
    assert dut.trajectory.path.deviation_tcp < 1e-4  # [m]
    assert dut.trajectory.path.deviation_q < 1e-3  # [rad]
    # And the TCP stays on the straight line.
    d = p - X_WT0.translation()
    u = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    assert np.linalg.norm(d - np.outer(d @ u, u), axis=1).max() < 1e-4


def test_line_method_auto_runs_toppra_only_for_an_arm_only_plant(arm, line):
    """"auto": TOPP-RA for a PlantTcpModel whose plant has exactly the 6 joints; Ruckig for
    any other TCP model (an analytic FK as the planner's, or a plant with a free body)."""
    plant, frame_T, tcp = arm
    path_q, _ = line
    limits = ur10e_limits()
    assert time_path(path_q, limits, tcp).method == "toppra"
    analytic = time_path(path_q, limits, tcp.p_WT)  # the same FK as a plain callable
    assert analytic.method == "ruckig" and analytic.trajectory.grid_points == 0
    assert analytic.max_tcp_speed <= 0.25
    plant13, frame13, arm_instance = make_arm_and_free_box()
    assert plant13.num_positions() == 13
    tcp13 = PlantTcpModel(plant13, frame13, model_instance=arm_instance)
    with_box = time_path(path_q, limits, tcp13)
    assert with_box.method == "ruckig"
    assert with_box.duration == pytest.approx(analytic.duration, rel=1e-9)
    with pytest.raises(InputError, match="'toppra' needs tcp = a PlantTcpModel of an arm-only"):
        time_path(path_q, limits, tcp13, TimingOptions(line_method="toppra"))
    with pytest.raises(InputError, match="'toppra' needs tcp = a PlantTcpModel"):
        time_path(path_q, limits, tcp.p_WT, TimingOptions(line_method="toppra"))


def test_line_move_fallback(arm, line):
    plant, frame_T, tcp = arm
    path_q, _ = line
    limits = ur10e_limits()
    dut = time_path(path_q, limits, tcp, TimingOptions(line_method="ruckig"))
    assert dut.method == "ruckig"
    check_rest_to_rest(dut, path_q[0], path_q[-1])
    report = verify(dut, limits, tcp, 0.25)
    assert report.ok and 0.2 <= report.max_tcp_speed <= 0.25
    toppra = time_path(path_q, limits, tcp, TimingOptions(line_method="toppra"))
    assert toppra.duration <= dut.duration * 1.01


@pytest.mark.parametrize("scale", [0.1, 1.0, 10.0])
def test_line_move_cap_boundaries(arm, line, scale):
    _, _, tcp = arm
    path_q, _ = line
    limits, options = capped(scale)
    cap = options.tcp_speed_max
    dut = time_path(path_q, limits, tcp, options)
    assert dut.method == "toppra"
    report = verify(dut, limits, tcp, cap)
    assert report.ok and report.max_tcp_speed <= cap
    if scale <= 1.0:  # TCP-limited: near 0.3 m / target plus the ramps
        assert 0.3 / cap <= dut.duration <= 1.3 * 0.3 / (0.96 * cap)
    else:  # joint-limited: some joint runs at (or accelerates at) its limit
        assert report.max_tcp_speed < 0.96 * cap
        assert max(report.max_joint_speed_ratio, report.max_joint_accel_ratio) >= 0.95


def test_static_timing():
    dut = static_timing(Q_A, 0.5)
    assert dut.method == "static" and dut.duration == 0.5 and dut.max_tcp_speed == 0.0
    np.testing.assert_array_equal(dut.q, np.tile(Q_A, (len(dut.t), 1)))
    assert dut.t[-1] == 0.5 and len(dut.t) == 51  # every 10 ms
    coarse = static_timing(Q_A, 0.5, TimingOptions(store_dt=0.1, verify_dt=2e-3))
    np.testing.assert_allclose(coarse.t, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], atol=1e-12)
    assert coarse.verify_dt == 2e-3


def test_zero_length_move(arm):
    _, _, tcp = arm
    dut = time_joint_move(Q_A, Q_A.copy(), ur10e_limits(), tcp)
    assert dut.duration == 0.0 and dut.max_tcp_speed == 0.0


def test_bad_input(arm):
    plant, frame_T, tcp = arm
    limits = ur10e_limits()
    q_nan = Q_B.copy()
    q_nan[2] = np.nan
    with pytest.raises(InputError, match="q1: contains NaN"):
        time_joint_move(Q_A, q_nan, limits, tcp)
    with pytest.raises(InputError, match=r"expected shape \(6,\)"):
        time_joint_move(Q_A, Q_B[:5], limits, tcp)
    with pytest.raises(InputError, match="q1: joint 3"):
        time_joint_move(Q_A, Q_B + np.array([0, 0, 4.0, 0, 0, 0]), limits, tcp)
    with pytest.raises(InputError, match="at least 2 samples"):
        time_path(Q_A[None, :], limits, tcp)
    path = np.linspace(Q_A, Q_B, 5)
    path[3, 1] = np.nan
    with pytest.raises(InputError, match="sample 3 contains NaN"):
        time_path(path, limits, tcp)
    with pytest.raises(InputError, match="JointLimits.velocity"):
        JointLimits(LOWER, UPPER, np.zeros(6), np.ones(6), np.ones(6))
    with pytest.raises(InputError, match="tcp: expected an object with p_WT"):
        time_path(path[:3], limits, "tcp")


def test_timing_options_defaults_and_frozen():
    dut = TimingOptions()
    assert TCP_SPEED_CAP == 0.25  # [m/s] ISO 10218-1 reduced speed
    assert dut.tcp_speed_max == TCP_SPEED_CAP and dut.tcp_speed_target == 0.24
    assert dut.verify_dt == 1e-3 and dut.store_dt == 0.01
    assert dut.line_method == "auto" and dut.joint_synchronization == "phase"
    with pytest.raises(dataclasses.FrozenInstanceError):
        dut.tcp_speed_max = 0.3
    # Lowering the cap is allowed at every scale; the cap itself is the ceiling.
    for cap in (0.1 * TCP_SPEED_CAP, TCP_SPEED_CAP):
        assert TimingOptions(tcp_speed_max=cap, tcp_speed_target=cap).tcp_speed_max == cap


@pytest.mark.parametrize(("fields", "match"), [
    ({"tcp_speed_max": 0.2500001}, r"tcp_speed_max: 0.2500001 m/s is not in \(0, 0.25\] m/s; "
                                    r"the TCP speed cap \(ISO 10218-1 reduced speed\) may be "
                                    "lowered, never raised"),
    ({"tcp_speed_max": 2.5}, "may be lowered, never raised"),
    ({"tcp_speed_max": 0.0}, r"tcp_speed_max: 0.0 m/s is not in \(0, 0.25\]"),
    ({"tcp_speed_target": 0.3}, r"tcp_speed_target: 0.3 m/s is not in \(0, tcp_speed_max = "
                                r"0.25\] m/s"),
    ({"tcp_speed_max": 0.1, "tcp_speed_target": 0.12}, "tcp_speed_target: 0.12 m/s"),
    ({"tcp_speed_target": -0.1}, "tcp_speed_target: -0.1 m/s is not in"),
    ({"verify_dt": 0.0}, "TimingOptions.verify_dt: must be > 0, got 0.0"),
    ({"verify_dt": -1e-3}, "TimingOptions.verify_dt: must be > 0"),
    ({"store_dt": 0.0}, "TimingOptions.store_dt: must be > 0"),
    ({"grid_spacing_tcp": -2e-3}, "TimingOptions.grid_spacing_tcp: must be > 0"),
    ({"tcp_speed_max": math.nan}, "TimingOptions.tcp_speed_max: must be finite, got nan"),
    ({"tcp_speed_target": math.nan}, "TimingOptions.tcp_speed_target: must be finite"),
    ({"verify_dt": math.nan}, "TimingOptions.verify_dt: must be finite, got nan"),
    ({"store_dt": math.inf}, "TimingOptions.store_dt: must be finite, got inf"),
    ({"tcp_speed_max": "0.25"}, "TimingOptions.tcp_speed_max: expected a number, got '0.25'"),
    ({"max_iterations": 0}, "TimingOptions.max_iterations: must be an integer >= 1, got 0"),
    ({"min_grid_segments": 2.5}, "TimingOptions.min_grid_segments: must be an integer >= 1"),
    ({"line_method": "fast"}, "TimingOptions.line_method: must be one of auto|toppra|ruckig, "
                              "got 'fast'"),
    ({"joint_synchronization": "time"}, "TimingOptions.joint_synchronization: must be one of "
                                        "phase|scalar"),
])
def test_timing_options_reject_bad_values(fields, match):
    with pytest.raises(InputError, match=match):
        TimingOptions(**fields)


def test_path_trajectory_scaling_is_exact_and_keeps_the_path(arm, line):
    """``PathTrajectory.scaled(k)``: q(t) of the scaled one is q(k t) of the original,
    velocities ·k, accelerations ·k², the same SplinePath (and its deviations)."""
    _, _, tcp = arm
    path_q, _ = line
    base = time_path(path_q, ur10e_limits(), tcp, TimingOptions(line_method="ruckig"))
    traj = base.trajectory
    slow = traj.scaled(0.5)
    assert slow.path is traj.path and slow.method == "ruckig"
    assert slow.duration == pytest.approx(2.0 * traj.duration, rel=1e-12)
    t = np.linspace(0.0, traj.duration, 57)
    q, qd, qdd = traj.evaluate(t)
    q2, qd2, qdd2 = slow.evaluate(2.0 * t)
    np.testing.assert_allclose(q2, q, atol=1e-12)
    np.testing.assert_allclose(qd2, 0.5 * qd, atol=1e-12)
    np.testing.assert_allclose(qdd2, 0.25 * qdd, atol=1e-12)
    assert slow.scaled(2.0).duration == pytest.approx(traj.duration, rel=1e-12)


def test_path_leaving_position_limits_is_a_planning_error(arm):
    _, _, tcp = arm
    limits = ur10e_limits()
    tight = JointLimits(Q_A - 1e-3, Q_A + np.array([0.0, 0, 0, 0, 0.3, 1.0]) + 1e-3,
                            limits.velocity, limits.acceleration, limits.jerk)
    # Samples within the limits, but the spline through them dips 25 mrad below joint 5's
    # lower limit near the start.
    path = np.tile(Q_A, (7, 1))
    path[:, 4] = Q_A[4] + np.linspace(0.0, 0.3, 7)
    path[:, 5] = Q_A[5] + np.array([0, 0.2, 1, 1, 1, 0.2, 0.0])
    with pytest.raises(PlanningError, match="position limits"):
        time_path(path, tight, tcp, TimingOptions(line_method="ruckig"))


def test_fallback_profile_samples_scale_with_the_path(arm, line, monkeypatch):
    """The fallback's limit estimation samples ARC_SAMPLES_PER_SEGMENT per spline segment
    (not a fixed 2001) and gives the same timing as the dense estimate to 1 %; the result is
    still verified at 1 ms."""
    _, _, tcp = arm
    path_q, _ = line
    limits = ur10e_limits()
    ruckig = TimingOptions(line_method="ruckig")
    dut = time_path(path_q, limits, tcp, ruckig)
    monkeypatch.setattr(timing_path, "ARC_SAMPLES_PER_SEGMENT", 10_000)  # capped at 2001 samples
    dense = time_path(path_q, limits, tcp, ruckig)
    assert dut.duration == pytest.approx(dense.duration, rel=1e-2)
    report = verify(dut, limits, tcp, 0.25, dt=1e-3)
    assert report.ok and report.n_samples >= dut.duration / 1e-3
    assert dut.verify_dt == 1e-3


def _ruckig_move(q0, q1, limits: JointLimits, sync) -> ruckig.Trajectory:
    """Ruckig's rest-to-rest 6-DOF move ``q0 → q1`` [rad] with synchronisation ``sync``."""
    inp = ruckig.InputParameter(6)
    inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
    inp.current_velocity = inp.current_acceleration = [0.0] * 6
    inp.target_velocity = inp.target_acceleration = [0.0] * 6
    inp.max_velocity, inp.max_acceleration = limits.velocity.tolist(), limits.acceleration.tolist()
    inp.max_jerk, inp.synchronization = limits.jerk.tolist(), sync
    traj = ruckig.Trajectory(6)
    assert ruckig.Ruckig(6).calculate(inp, traj) in (ruckig.Result.Working, ruckig.Result.Finished)
    return traj


@pytest.mark.parametrize("sync", [ruckig.Synchronization.Phase, ruckig.Synchronization.Time])
def test_ruckig_evaluation_equals_at_time(sync):
    """The vectorised phase evaluation (one phase lookup for phase-synchronised DOFs, one per
    DOF otherwise) equals Ruckig's ``at_time``, on sorted and shuffled times, and is at rest
    beyond both ends."""
    limits = ur10e_limits()
    traj = _ruckig_move(Q_A, Q_B, limits, sync)
    dut = RuckigTrajectory(traj, limits)
    t = np.concatenate((np.linspace(0.0, dut.duration, 1237), np.random.default_rng(3).uniform(
        0.0, dut.duration, 200)))
    for times in (np.sort(t), t):
        q, qd, qdd = dut.evaluate(times)
        ref = np.array([traj.at_time(float(ti)) for ti in times])  # (n, 3, 6)
        for got, want, tol in ((q, ref[:, 0], 1e-12), (qd, ref[:, 1], 1e-11),
                               (qdd, ref[:, 2], 1e-10)):
            np.testing.assert_allclose(got, want, rtol=0.0, atol=tol)
        np.testing.assert_array_equal(dut.q(times), q)
    q, qd, qdd = dut.evaluate(np.array([-0.1, dut.duration + 0.1]))
    np.testing.assert_allclose(q, [Q_A, Q_B], atol=1e-12)
    assert not qd.any() and not qdd.any()


def test_spline_segments_equal_drakes_spline(arm, line):
    """``SplinePath.cubic`` (segment coefficients from the slopes of Drake's spline) equals
    Drake's ``vector_values`` of the spline and its derivatives, sorted or not."""
    _, _, tcp = arm
    path_q, _ = line
    for samples in (path_q, path_q[[0, -1]]):  # the C2 spline, and a straight segment
        path = spline_path(samples, tcp)
        s = np.concatenate((np.linspace(0.0, 1.0, 2001), path.breaks))
        for ss in (np.sort(s), s):
            q, dq, ddq = path.cubic.derivatives(ss)
            np.testing.assert_array_equal(path.cubic.positions(ss), q)
            pp = path.q_of_s
            for got, want in ((q, pp.vector_values(ss)), (dq, pp.MakeDerivative(1).vector_values(
                    ss)), (ddq, pp.MakeDerivative(2).vector_values(ss))):
                np.testing.assert_allclose(got, want.T, rtol=0.0,
                                           atol=1e-12 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("verify_dt", [1e-3, 5e-4])
def test_joint_move_is_verified_on_its_own_samples(arm, verify_dt):
    """The figures of a joint move are those of a fresh verification of its trajectory at
    ``verify_dt`` (at 1 ms the samples of the joint-line check are reused: same numbers)."""
    _, _, tcp = arm
    limits = ur10e_limits()
    dut = time_joint_move(Q_A, Q_B, limits, tcp, TimingOptions(verify_dt=verify_dt))
    report = verify_trajectory(dut.trajectory, limits, tcp, TCP_SPEED_CAP, verify_dt)
    assert report.ok and dut.verify_dt == verify_dt
    assert report.n_samples == len(sample_times(dut.duration, verify_dt))
    assert (dut.max_tcp_speed, dut.max_joint_speed_ratio) == \
        (report.max_tcp_speed, report.max_joint_speed_ratio)


def test_verification_uses_given_samples_only_on_its_own_grid(arm):
    """Samples handed to ``verify_trajectory`` are used only if they are the trajectory's
    own grid at the requested period: a 1 ms sampling asked to verify at 0.5 ms, or of
    another trajectory, is sampled afresh (never a coarser or foreign verification)."""
    _, _, tcp = arm
    limits = ur10e_limits()
    traj = joint_line_trajectory(Q_A, Q_B, limits)
    other = joint_line_trajectory(Q_A, Q_A + 0.5 * (Q_B - Q_A), limits)
    fine = verify_trajectory(traj, limits, tcp, TCP_SPEED_CAP, 5e-4)
    for samples in (sample_trajectory(traj, 1e-3), sample_trajectory(other, 5e-4)):
        dut = verify_trajectory(traj, limits, tcp, TCP_SPEED_CAP, 5e-4, samples)
        assert dut == fine and dut.n_samples == len(sample_times(traj.duration, 5e-4))
    own = verify_trajectory(traj, limits, tcp, TCP_SPEED_CAP, 1e-3,
                            sample_trajectory(traj, 1e-3))
    assert own == verify_trajectory(traj, limits, tcp, TCP_SPEED_CAP, 1e-3)


def test_verification_figures_equal_a_per_sample_reference(arm, line):
    """The verified figures are, to the bit, those of the plain per-sample computation: the
    trajectory evaluated at ``[-h, t, t[-1] + h]`` (at rest beyond the ends), the TCP speed
    the largest ``np.linalg.norm`` of the central differences, the joint ratios the largest
    ``|qd| / velocity`` and ``|qdd| / acceleration`` over the samples at ``t``; and
    ``states`` stacks what ``evaluate`` returns."""
    _, _, tcp = arm
    limits = ur10e_limits()
    path_q, _ = line
    for traj in (time_joint_move(Q_A, Q_B, limits, tcp).trajectory,
                 time_path(path_q, limits, tcp, TimingOptions(line_method="ruckig")).trajectory,
                 time_path(path_q, limits, tcp, TimingOptions(line_method="toppra")).trajectory):
        t = sample_times(traj.duration, 1e-3)
        h = t[1] - t[0]
        q, qd, qdd = traj.evaluate(np.concatenate(([-h], t, [t[-1] + h])))
        np.testing.assert_array_equal(traj.states(t), np.stack([x.T for x in traj.evaluate(t)]))
        p = tcp.p_WT(q)
        speed = np.linalg.norm((p[2:] - p[:-2]) / (2.0 * h), axis=1).max()
        dut = verify_trajectory(traj, limits, tcp, TCP_SPEED_CAP, 1e-3)
        assert dut.n_samples == len(t) and dut.ok
        assert dut.max_tcp_speed == speed
        assert dut.max_joint_speed_ratio == (np.abs(qd[1:-1]) / limits.velocity).max()
        assert dut.max_joint_accel_ratio == (np.abs(qdd[1:-1]) / limits.acceleration).max()
