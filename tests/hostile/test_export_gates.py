"""The exporter's refusals, one by one: each broken motion or plan must be refused with its
reason (and the intact one accepted), so that removing any refusal fails a test.

Frames: W world, B robot base, T TCP. Units: metres, radians, seconds.
"""

from __future__ import annotations

import copy
import functools

import export_fixtures as fx
import numpy as np
import pytest

import drake_masonry.export.gate as mut
from drake_masonry.plan import Failure, JointMove, LinearMove, Project


@pytest.fixture(scope="module")
def cell():
    return fx.load_cell("irb4600")


@functools.lru_cache(maxsize=None)
def _pristine(model: str):
    cell = fx.load_cell(model)
    return fx.make_task(cell, "B1", 0), fx.make_plan(cell)


def _fresh(task):
    """A copy of ``task`` whose steps, checks and timings may be edited (arrays are shared:
    the edits below replace them, never write into them)."""
    def motion(m):
        m = copy.copy(m)
        m.check, m.timing = copy.copy(m.check), copy.copy(m.timing)
        return m

    steps = []
    for s in task.steps:
        s = copy.copy(s)
        if hasattr(s, "moves"):
            s.moves = [motion(m) for m in s.moves]
        elif hasattr(s, "path_q"):
            s = motion(s)
        steps.append(s)
    out = copy.copy(task)
    out.steps = steps
    return out


def _task(cell):
    """A fresh copy of a valid one-brick task in ``cell``."""
    return _fresh(_pristine(cell.robot.model)[0])


def _plan(cell, fail: str | None = None):
    """A fresh copy of a valid two-brick plan (brick ``fail`` failed validation)."""
    plan = copy.copy(_pristine(cell.robot.model)[1])
    plan.tasks = [_fresh(t) for t in plan.tasks]
    for t in plan.tasks:
        if t.brick_id == fail:
            t.failure = Failure(step="place", reason="collision with the wall")
    return plan


def _step(task, kind, label=None):
    return next(s for s in task.steps if isinstance(s, kind) and (label is None or
                                                                   s.label == label))


def test_intact_task_and_plan_are_exportable(cell):
    assert mut.task_problems(_task(cell), cell) == []
    mut.check_exportable(_plan(cell), cell)


def _set(attr, value):
    def edit(m):
        setattr(m, attr, value)
    return edit


def _nudge_path(row, dq):
    def edit(m):
        m.path_q = np.array(m.path_q, float)
        m.path_q[row] += dq
    return edit


def _failed_check(m):
    m.check.ok = False
    m.check.min_clearance = -0.001


def _over_cap(v):
    return lambda m: setattr(m.timing, "max_tcp_speed", v)


CAP = 0.25  # [m/s] the shipped cells' cap
MOTION_CASES = [  # (step kind, edit, expected reason)
    (JointMove, _set("check", None), "no collision check"),
    (JointMove, _failed_check, "collision check failed (clearance -1.00 mm"),
    (LinearMove, _failed_check, "collision check failed"),
    (JointMove, _set("timing", None), "no validated timing"),
    (JointMove, _over_cap(CAP * 1.01), "verified TCP speed 0.2525 m/s > cap 0.2500 m/s"),
    (LinearMove, _over_cap(CAP * 10), "verified TCP speed 2.5000 m/s > cap"),
    (JointMove, _over_cap(float("nan")), "verified TCP speed nan m/s > cap"),
    (JointMove, _set("q_start", None), "q_start is missing or not 6 finite joint values"),
    (JointMove, _set("q_end", np.full(6, np.nan)), "q_end is missing or not 6 finite"),
    (JointMove, _set("path_q", None), "no checked path"),
    (LinearMove, _set("tcp_speed", 0.26), "commanded tcp_speed 0.26 m/s not in (0, 0.25]"),
    (LinearMove, _set("tcp_speed", 0.0), "commanded tcp_speed 0.0 m/s not in"),
    (JointMove, _nudge_path(5, 0.01), "checked path is not joint-linear"),
    (LinearMove, _nudge_path(5, 0.01), "checked path leaves the straight TCP line"),
    (JointMove, _nudge_path(0, 0.01), "checked path does not run from q_start to q_end"),
    (JointMove, _nudge_path(-1, 0.01), "checked path does not run from q_start to q_end"),
]


def _has(probs: list[str], start: str) -> bool:
    """Some problem begins with ``start`` (whole words: a garbled message does not count)."""
    return any(p.startswith(start) for p in probs)


@pytest.mark.parametrize("kind, edit, reason", MOTION_CASES)
def test_broken_motion_is_refused(cell, kind, edit, reason):
    task = _task(cell)
    step = _step(task, kind)
    edit(step)
    probs = mut.task_problems(task, cell)
    assert _has(probs, f"step '{step.label}': {reason}"), probs
    plan = _plan(cell)
    edit(_step(plan.tasks[1], kind))
    with pytest.raises(mut.ExportRefused) as e:
        mut.check_exportable(plan, cell)
    assert e.value.bricks == ["A2"]


def test_speed_exactly_at_the_cap_is_exportable(cell):
    task = _task(cell)
    _step(task, JointMove).timing.max_tcp_speed = CAP
    _step(task, LinearMove).tcp_speed = CAP
    assert mut.task_problems(task, cell) == []


def test_joint_target_outside_the_limits_is_refused(cell):
    task = _task(cell)
    m = _step(task, JointMove)
    q = np.array(m.q_end, float)
    q[0] = 10.0  # [rad] beyond any joint 1 limit
    m.q_end = q
    assert _has(mut.task_problems(task, cell),
                f"step '{m.label}': joint target outside the joint limits")


def test_pose_disagreeing_with_fk_is_refused(cell):
    from pydrake.math import RigidTransform

    task = _task(cell)
    m = _step(task, LinearMove)
    m.X_WT_end = m.X_WT_end @ RigidTransform([0.0, 0.0, 0.001])  # 1 mm off
    assert _has(mut.task_problems(task, cell),
                f"step '{m.label}': X_WT_end disagrees with FK of q_end by 1.000 mm")


def test_failed_task_gap_and_projection_are_refused(cell):
    task = _task(cell)
    first = task.motions()[0].label
    assert _has(mut.task_problems(task, cell, q_prev=cell.robot.q_home + 0.01),
                f"step '{first}': q_start is not where the previous motion ended")
    assert mut.task_problems(task, cell, q_prev=cell.robot.q_home) == []
    task = _task(cell)
    proj = _step(task, Project)
    proj.X_WP = None
    assert mut.task_problems(task, cell) == [
        f"step '{proj.label}': projection without pose or footprint"]
    task = _task(cell)
    task.steps = [s for s in task.steps if isinstance(s, Project)]
    assert mut.task_problems(task, cell) == ["no motions"]
    plan = _plan(cell, fail="A1")
    with pytest.raises(mut.ExportRefused) as e:
        mut.check_exportable(plan, cell)
    assert e.value.problems == {"A1": ["failed validation at step 'place': collision with "
                                       "the wall"]}


def test_a_brick_without_motions_does_not_break_the_join_check(cell):
    plan = _plan(cell)
    plan.tasks[0].steps = [s for s in plan.tasks[0].steps if isinstance(s, Project)]
    with pytest.raises(mut.ExportRefused) as e:
        mut.check_exportable(plan, cell)
    assert e.value.problems == {"A1": ["no motions"]}  # A2 joins at home like A1 began


def test_plan_for_another_robot_or_without_bricks_is_refused(cell):
    plan = _plan(cell)
    plan.robot = "ur10e"
    with pytest.raises(mut.ExportRefused) as e:
        mut.check_exportable(plan, cell)
    assert e.value.problems == {"<plan>": ["plan is for robot 'ur10e', the cell has 'irb4600'"]}
    plan.tasks = []
    with pytest.raises(mut.ExportRefused) as e:
        mut.check_exportable(plan, cell)
    assert e.value.problems == {"<plan>": ["plan is for robot 'ur10e', the cell has 'irb4600'",
                                           "plan has no bricks"]}
    plan.robot = "irb4600"
    with pytest.raises(mut.ExportRefused) as e:
        mut.check_exportable(plan, cell)
    assert e.value.problems == {"<plan>": ["plan has no bricks"]}


def test_bricks_must_join(cell):
    plan = _plan(cell)
    first = plan.tasks[0]
    last = [s for s in first.steps if isinstance(s, JointMove)][-1]
    q = np.array(last.q_end, float) + 0.01
    last.q_end = q
    last.path_q = np.vstack([last.path_q[0], q])
    with pytest.raises(mut.ExportRefused) as e:
        mut.check_exportable(plan, cell)
    assert "A2" in e.value.bricks


def test_failed_check_reason_gives_both_clearances(cell):
    task = _task(cell)
    m = _step(task, JointMove)
    _failed_check(m)
    assert _has(mut.task_problems(task, cell), f"step '{m.label}': collision check failed "
                f"(clearance -1.00 mm < {m.check.required * 1e3:.2f} mm)")


def test_tolerances_are_inclusive(cell):
    task = _task(cell)
    _step(task, JointMove).timing.max_tcp_speed = CAP + mut.SPEED_TOL
    _step(task, LinearMove).tcp_speed = CAP + mut.SPEED_TOL
    assert mut.task_problems(task, cell) == []
    task = _task(cell)
    m = _step(task, JointMove)
    m.path_q = np.vstack([m.q_start, m.q_end])  # the shortest checked path: both ends
    assert mut.task_problems(task, cell) == []


@pytest.mark.parametrize("end", ["q_start", "q_end"])
def test_joint_limits_have_a_nanoradian_slack(cell, end):
    from drake_masonry.kinematics.arm import arm_kinematics

    upper = arm_kinematics(cell.robot.model).upper
    for excess, ok in ((0.5e-9, True), (2e-9, False)):
        task = _task(cell)
        m = _step(task, JointMove)
        q = np.array(getattr(m, end), float)
        q[0] = upper[0] + excess
        setattr(m, end, q)
        probs = mut.task_problems(task, cell)
        assert _has(probs, f"step '{m.label}': joint target outside the joint limits") != ok


def test_motions_within_a_brick_must_join(cell):
    task = _task(cell)
    second = task.motions()[1]
    second.q_start = np.asarray(second.q_start, float) + 0.01
    second.path_q = np.vstack([second.q_start, np.asarray(second.path_q)[1:]])
    assert _has(mut.task_problems(task, cell),
                f"step '{second.label}': q_start is not where the previous motion ended")
