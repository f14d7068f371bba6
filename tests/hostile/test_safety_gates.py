"""One test per safety gate, each failing when its gate is removed (checked by mutation
testing: ``docs/safety.md``). Tiny inline scenes: a two-brick wall in the shipped UR10e cell.

Frames: W world, B robot base, T TCP, O brick. Units: metres, radians, seconds.
Gates: the planner's collision rejection for each step kind (target pose, straight line,
joint move), the dense speed verification, the safety-zone keep-out and the held brick in
the scene, and the exporter's refusals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

import drake_masonry.planner.planner as planner_mod
from drake_masonry.planner.timing.limits import RATIO_TOL
from drake_masonry.planner.timing.trajectories import JointTrajectory
from drake_masonry.planner.timing.verify import VerifyReport, verify_trajectory
from drake_masonry.spec.cell import shipped_ur10e_cell
from drake_masonry.spec.wall import running_bond

BRICK = (0.194, 0.092, 0.057)


@pytest.fixture(scope="module")
def dut():
    cell = shipped_ur10e_cell()
    return planner_mod.Planner(running_bond(1, 2), cell)


def _X_WT_down(p_W) -> RigidTransform:
    """TCP at ``p_W`` [m], pointing straight down (T's +z along -W z), as at a grasp."""
    return RigidTransform(RotationMatrix.MakeXRotation(math.pi), np.asarray(p_W, float))


def _attempt(dut, p_W, holding=None):
    """A planning attempt standing at the TCP position ``p_W`` [m] (first IK branch)."""
    sols = dut.arm.ik_all(dut.X_BW @ _X_WT_down(p_W) @ dut.X_TF, q_ref=dut.cell.robot.q_home)
    assert sols, p_W
    att = planner_mod._Attempt(branch=sols[0].branch, flip=False, q=sols[0].q, holding=holding)
    dut.scene.set_holding(holding)
    return att


TOP = 0.4  # [m] the construction platform's top in the shipped cell
FREE = [0.45, 0.05, TOP + 0.30]  # [m] TCP well above the platform
INSIDE = [0.45, 0.05, TOP - 0.05]  # [m] TCP 50 mm inside the platform


# ------------------------------------------------------------------ planner: step kinds
def test_target_pose_in_collision_is_rejected(dut):
    att = _attempt(dut, FREE)
    q = dut.ik(att, "free", _X_WT_down(FREE), dut.cell.motion.clearance_margin)
    assert dut.checker.check_config(q, dut.cell.motion.clearance_margin).ok
    with pytest.raises(planner_mod._StepFailed) as e:
        dut.ik(att, "grasp", _X_WT_down(INSIDE), dut.cell.motion.clearance_margin)
    f = e.value.failure
    assert f.step == "grasp" and f.reason.startswith("in collision at the target pose")
    assert "construction_platform" in e.value.failure.reason


def test_straight_line_through_an_obstacle_is_rejected(dut):
    m = dut.cell.motion
    att = _attempt(dut, FREE)
    dut.linear(att, "down_free", _X_WT_down([0.45, 0.05, TOP + 0.2]), m.clearance_margin)
    assert len(att.steps) == 1 and att.steps[0].check.ok
    for _ in range(2):  # the second time the line comes from the memo: still checked
        att = _attempt(dut, FREE)
        with pytest.raises(planner_mod._StepFailed) as e:
            dut.linear(att, "place", _X_WT_down(INSIDE), m.clearance_margin)
        f = e.value.failure
        assert f.step == "place" and f.reason.startswith("collision: clearance")
        assert att.steps == []


def test_joint_move_into_an_obstacle_is_rejected(dut):
    m = dut.cell.motion
    q_in = _attempt(dut, INSIDE).q
    att = _attempt(dut, FREE)
    q_free = att.q.copy()
    assert dut.joint(att, "j", q_free + [0.05, 0, 0, 0, 0, 0], m.clearance_margin) is not None
    att = _attempt(dut, FREE)
    assert dut.joint(att, "j", q_in, m.clearance_margin, raise_on_fail=False) is None
    assert np.array_equal(att.q, q_free) and att.steps == []
    with pytest.raises(planner_mod._StepFailed) as e:
        dut.joint(att, "traverse", q_in, m.clearance_margin)
    assert e.value.failure.step == "traverse" and "collision: clearance" in e.value.failure.reason


def test_required_clearance_is_enforced_not_only_contact(dut):
    """A pose 20 mm above the platform top passes at 5 mm required, fails at 50 mm."""
    att = _attempt(dut, FREE)
    p = [0.45, 0.05, TOP + dut.cell.tool.gripper.finger_tip_z + 0.02]  # tips 20 mm above
    dut.ik(att, "ok", _X_WT_down(p), 0.005)
    with pytest.raises(planner_mod._StepFailed, match="< 50.0 mm"):
        dut.ik(att, "tight", _X_WT_down(p), 0.05)


# ------------------------------------------------------------------ scene: keep-out, held brick
def test_safety_zone_is_a_keep_out(dut):
    zone = dut.cell.safety_zone
    p = [0.45, zone.X_WC.xyz[1] - zone.size[1] / 2 + 0.10, 0.9]  # TCP 100 mm inside the zone
    q = _attempt(dut, p).q
    pairs = {frozenset(c[:2]) for c in dut.scene.collision_pairs(q)}
    assert any("safety_zone" in pr for pr in pairs), pairs
    chk = dut.checker.check_config(q, dut.cell.motion.clearance_margin)
    assert not chk.ok and "safety_zone" in chk.pair


def test_held_brick_moves_with_the_tool_and_collides(dut):
    # Fingertips 6 mm above the platform top, the held brick's bottom 6 mm below it.
    tip = dut.cell.tool.gripper.finger_tip_z
    p = [0.45, 0.05, TOP + tip + 0.006]
    att = _attempt(dut, p, holding=None)
    assert not dut.scene.in_collision(att.q)
    att = _attempt(dut, p, holding=BRICK)
    pairs = {frozenset(c[:2]) for c in dut.scene.collision_pairs(att.q)}
    assert frozenset({"held_brick", "construction_platform"}) in pairs
    assert not dut.checker.check_config(att.q, 0.0).ok
    q_up = _attempt(dut, [p[0], p[1], p[2] + 0.02], holding=BRICK).q  # lifted 20 mm
    assert not dut.scene.in_collision(q_up)
    dut.scene.set_holding(None)


# ------------------------------------------------------------------ speed verification
class _Spin(JointTrajectory):
    """Joint 1 turning at ``w`` [rad/s] for ``duration`` [s] from ``q0``."""

    def __init__(self, q0, w, duration):
        self.q0, self.w, self.duration = np.asarray(q0, float), w, duration

    def _eval(self, t):
        n = len(t)
        q = np.tile(self.q0, (n, 1))
        q[:, 0] += self.w * t
        qd = np.zeros((n, 6))
        qd[:, 0] = self.w
        return q, qd, np.zeros((n, 6))


@pytest.mark.parametrize("factor", [0.1, 1.0, 10.0])
def test_speed_verification_measures_and_gates_the_tcp_speed(dut, factor):
    q0 = dut.cell.robot.q_home
    r = float(np.linalg.norm(dut.tcp.X_WT(q0).translation()[:2] - dut.cell.robot.X_WB.xyz[:2]))
    w = 0.2 / r  # [rad/s]: 0.2 m/s at the TCP
    limits = dut.limits
    rep = verify_trajectory(_Spin(q0, w * factor, 0.5), limits, dut.tcp, 0.25, 1e-3)
    assert rep.max_tcp_speed == pytest.approx(0.2 * factor, rel=1e-3)
    assert rep.ok == (factor <= 1.0)


def _report(**kw) -> VerifyReport:
    base = dict(max_tcp_speed=0.25, max_joint_speed_ratio=1.0, max_joint_accel_ratio=1.0,
                within_position_limits=True, finite=True, v_tcp_max=0.25)
    return VerifyReport(**(base | kw))


@pytest.mark.parametrize("kw, ok", [
    ({}, True), ({"max_tcp_speed": 0.25 + 1e-12}, False),
    ({"max_joint_speed_ratio": 1.0 + RATIO_TOL}, True),
    ({"max_joint_speed_ratio": 1.0 + 2 * RATIO_TOL}, False),
    ({"max_joint_accel_ratio": 1.0 + RATIO_TOL}, True),
    ({"max_joint_accel_ratio": 1.0 + 2 * RATIO_TOL}, False),
    ({"within_position_limits": False}, False), ({"finite": False}, False),
    ({"max_tcp_speed": math.nan}, False)])
def test_verify_report_ok_at_each_boundary(kw, ok):
    assert _report(**kw).ok is ok


def test_non_finite_trajectory_fails_verification(dut):
    rep = verify_trajectory(_Spin(dut.cell.robot.q_home, math.nan, 0.5), dut.limits, dut.tcp,
                            0.25, 1e-3)
    assert not rep.finite and not rep.ok


def test_position_limits_are_verified(dut):
    q0 = np.array(dut.cell.robot.q_home, float)
    q0[0] = dut.limits.upper[0] - 0.01
    rep = verify_trajectory(_Spin(q0, 0.1, 0.5), dut.limits, dut.tcp, 0.25, 1e-3)
    assert not rep.within_position_limits and not rep.ok
    rep = verify_trajectory(_Spin(q0, -0.1, 0.5), dut.limits, dut.tcp, 0.25, 1e-3)
    assert rep.within_position_limits


# ------------------------------------------------------------------ what each gate records
HELD_ON_PLATFORM = frozenset({frozenset({"held_brick", "construction_platform"})})


def _held_touching(dut):
    """(attempt, TCP position): holding a brick whose bottom is 6 mm inside the platform."""
    p = [0.45, 0.05, TOP + dut.cell.tool.gripper.finger_tip_z + 0.006]
    return _attempt(dut, p, holding=BRICK), p


def test_allowed_contacts_are_the_only_exception(dut):
    """Only the named pair is ignored (as at the lift off the pickup platform)."""
    att, p = _held_touching(dut)
    q = dut.ik(att, "grasp", _X_WT_down(p), 0.0, ignore=HELD_ON_PLATFORM)
    assert dut.checker.check_config(q, 0.0, HELD_ON_PLATFORM).ok
    with pytest.raises(planner_mod._StepFailed, match="held_brick"):
        dut.ik(att, "grasp", _X_WT_down(p), 0.0)
    att, p = _held_touching(dut)
    up = _X_WT_down([p[0], p[1], p[2] + 0.03])
    step = dut.linear(att, "lift", up, 0.0, ignore=HELD_ON_PLATFORM)
    assert step.check.ok and step.check.allowed_contacts
    att, _ = _held_touching(dut)
    with pytest.raises(planner_mod._StepFailed, match="held_brick"):
        dut.linear(att, "lift", up, 0.0)
    dut.scene.set_holding(None)


def test_failure_names_step_clearance_bodies_and_progress(dut):
    m = dut.cell.motion
    att = _attempt(dut, FREE)
    dut.linear(att, "first", _X_WT_down([0.45, 0.05, TOP + 0.25]), m.clearance_margin)
    chk = dut.checker.check_config(_attempt(dut, INSIDE).q, m.clearance_margin)
    with pytest.raises(planner_mod._StepFailed) as e:
        dut.ik(att, "grasp", _X_WT_down(INSIDE), m.clearance_margin)
    assert e.value.n_steps == 1
    assert e.value.failure.reason == (
        f"in collision at the target pose: clearance {chk.min_clearance * 1e3:.1f} mm < "
        f"{m.clearance_margin * 1e3:.1f} mm between {chk.pair[0]} and {chk.pair[1]}")
    assert set(e.value.failure.bodies) == set(chk.pair)
    q_in = _attempt(dut, INSIDE).q
    with pytest.raises(planner_mod._StepFailed) as e:
        dut.joint(att, "traverse", q_in, m.clearance_margin)
    assert e.value.n_steps == 1 and len(e.value.failure.bodies) == 2
    assert e.value.failure.reason.endswith(
        f"< {m.clearance_margin * 1e3:.1f} mm between {e.value.failure.bodies[0]} and "
        f"{e.value.failure.bodies[1]}")


def test_passed_steps_carry_their_check_and_verified_timing(dut):
    m = dut.cell.motion
    att = _attempt(dut, FREE, holding=BRICK)
    q0 = att.q.copy()
    goal = _X_WT_down([0.45, 0.05, TOP + 0.2])
    lin = dut.linear(att, "down", goal, m.clearance_margin, category="scanning",
                     laser_on=True, zone="transit", speed=0.1)
    assert lin.check.ok and lin.check.required == m.clearance_margin
    assert lin.timing is not None and 0 < lin.timing.max_tcp_speed <= m.tcp_speed_max
    assert lin.tcp_speed == 0.1 and lin.laser_on and lin.holding
    assert (lin.category, lin.zone) == ("scanning", "transit")
    assert np.array_equal(lin.path_q[0], q0) and np.array_equal(lin.path_q[-1], att.q)
    assert lin.X_WT_start.IsNearlyEqualTo(dut.tcp.X_WT(q0), 1e-9)
    assert lin.X_WT_end.IsNearlyEqualTo(goal, 1e-9)
    att2 = _attempt(dut, FREE, holding=BRICK)  # the same line again: from the memo
    again = dut.linear(att2, "down", goal, m.clearance_margin, speed=0.1)
    assert np.array_equal(again.path_q, lin.path_q) and again.timing is lin.timing
    assert (again.category, again.zone, again.laser_on) == ("traversal", "fine", False)
    q1 = att.q + [0.05, 0, 0, 0, 0, 0]
    jm = dut.joint(att, "turn", q1, m.clearance_margin, category="scanning", zone="transit")
    assert jm.check.ok and jm.holding and (jm.category, jm.zone) == ("scanning", "transit")
    assert 0 < jm.timing.max_tcp_speed <= m.tcp_speed_max
    assert np.array_equal(jm.path_q, np.vstack([lin.path_q[-1], q1]))
    assert jm.X_WT_end.IsNearlyEqualTo(dut.tcp.X_WT(q1), 1e-9)
    assert att.steps == [lin, jm] and np.array_equal(att.q, q1)
    dut.scene.set_holding(None)
    att = _attempt(dut, FREE)
    jm = dut.joint(att, "turn", att.q + [0.05, 0, 0, 0, 0, 0], m.clearance_margin)
    assert not jm.holding and (jm.category, jm.zone) == ("traversal", "fine")


def test_verification_reports_every_quantity(dut):
    q0 = dut.cell.robot.q_home
    r = float(np.linalg.norm(dut.tcp.X_WT(q0).translation()[:2] - dut.cell.robot.X_WB.xyz[:2]))
    w, dt = 0.2 / r, 1e-3
    rep = verify_trajectory(_Spin(q0, w, 0.5), dut.limits, dut.tcp, 0.25, dt)
    assert rep.n_samples == 501 and rep.v_tcp_max == 0.25 and rep.finite
    assert rep.max_joint_speed_ratio == pytest.approx(w / dut.limits.velocity[0], rel=1e-12)
    assert rep.max_joint_accel_ratio == 0.0
    # The start from rest is a velocity step of 0.2 m/s: third difference 0.2 dt, jerk
    # 0.2 / dt², bound dt² / 6 of it = 0.2 / 6 m/s.
    assert rep.speed_error_bound == pytest.approx(0.2 / 6, rel=1e-3)
    bad = verify_trajectory(_Spin(q0, math.nan, 0.5), dut.limits, dut.tcp, 0.25, dt)
    assert (bad.finite, bad.within_position_limits, bad.n_samples, bad.v_tcp_max) == \
        (False, False, 501, 0.25)
    assert all(math.isnan(x) for x in (bad.max_tcp_speed, bad.max_joint_speed_ratio,
                                       bad.max_joint_accel_ratio, bad.speed_error_bound))


@pytest.mark.parametrize("side", ["lower", "upper"])
def test_position_limits_have_a_nanoradian_slack(dut, side):
    lim = getattr(dut.limits, side)[0]
    sign = 1.0 if side == "upper" else -1.0
    for excess, ok in ((0.0, True), (0.5e-9, True), (2e-9, False)):
        q0 = np.array(dut.cell.robot.q_home, float)
        q0[0] = lim + sign * excess
        rep = verify_trajectory(_Spin(q0, 0.0, 0.1), dut.limits, dut.tcp, 0.25, 1e-3)
        assert rep.within_position_limits is ok, (side, excess)


def test_a_lower_cell_cap_and_target_govern_the_timed_line():
    cell = shipped_ur10e_cell()
    cell.motion.tcp_speed_target = 0.08
    cell.motion.tcp_speed_max = 0.1
    slow = planner_mod.Planner(running_bond(1, 2), cell)
    att = _attempt(slow, FREE)
    out: list = []
    step = slow.linear(att, "down", _X_WT_down([0.45, 0.05, TOP + 0.1]),
                       cell.motion.clearance_margin, out=out)
    assert out == [step] and att.steps == []  # recorded where asked
    assert step.tcp_speed == 0.08
    assert 0.07 < step.timing.max_tcp_speed <= 0.08 * (1 + 1e-3)
