"""The export gate: what the controller will do must be what was checked.

Frames: W world, B robot base, F flange, T TCP. Units: metres, radians, seconds.

:func:`task_problems` lists why one brick task may not be exported, :func:`check_exportable`
raises :class:`ExportRefused` for a plan with any such brick. Beyond ``task.ok``: every motion
has six finite joint values at both ends inside the joint limits, a passed collision check and
a validated timing under the cell's TCP speed cap; its checked path runs from ``q_start`` to
``q_end`` along the line the controller interpolates (joint-linear for a joint move, the
straight TCP line for a linear move, whose commanded speed is within the cap); the planner's
``X_WT_end`` agrees with FK of ``q_end`` in this cell; consecutive motions (and bricks) join;
a track cell's stations are reached by checked relocations; every projection has its pose and
footprint. The FK and line checks of a brick's motions run batched (one FK per brick).
"""

from __future__ import annotations

import math

import numpy as np

from drake_masonry.export import names
from drake_masonry.export.track import track_problems
from drake_masonry.kinematics.tcp import CellTcp
from drake_masonry.plan import BrickTask, BuildPlan, Grip, LinearMove, MotionStep, Project
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import PlanningError

#: Joint continuity between consecutive motions [rad].
CONTINUITY_TOL = 1e-5
#: Agreement of the planner's X_WT_end/X_WT_start with FK of the joint values [m], [rad].
POSE_TOL = (1e-4, 1e-3)
#: Distance of a JointMove's path samples from the joint line [rad].
JOINT_LINE_TOL = 1e-6
#: Distance of a LinearMove's TCP samples from the straight line [m].
TCP_LINE_TOL = 2e-4
#: Tolerance on the speed cap for the verified timing [m/s] (rounding in the verifier).
SPEED_TOL = 1e-9


class ExportRefused(PlanningError):
    """The plan (or a brick task) did not validate: nothing is exported.

    ``problems`` maps each failing brick id to its reasons (the CLI exits with code 1).
    """

    def __init__(self, problems: dict[str, list[str]]):
        self.problems = problems
        parts = [f"brick '{names.comment_text(b)}': {'; '.join(r)}" for b, r in problems.items()]
        super().__init__(f"refusing to export: {len(problems)} brick(s) did not validate: "
                         + " | ".join(parts))

    @property
    def bricks(self) -> list[str]:
        return list(self.problems)


def _bad_joint_values(m: MotionStep) -> str | None:
    """The first of ``q_start``, ``q_end`` that is missing or not 6 finite values (None: both
    are)."""
    for name in ("q_start", "q_end"):
        v = getattr(m, name)
        if v is None or np.shape(v) != (6,) or not np.isfinite(v).all():
            return name
    return None


def _checked_path(m: MotionStep) -> np.ndarray | None:
    """The motion's checked path ``(n, 6)`` [rad] (n ≥ 2), or None."""
    path = m.path_q
    if path is None or np.ndim(path) != 2 or np.shape(path)[1] != 6 or len(path) < 2:
        return None
    return np.asarray(path, float)


def _record_problems(m: MotionStep, where: str, cap: float) -> list[str]:
    """What the motion's records say: its collision check and its validated timing."""
    out = []
    if m.check is None:
        out.append(f"{where}: no collision check")
    elif not m.check.ok:
        out.append(f"{where}: collision check failed (clearance "
                   f"{m.check.min_clearance * 1e3:.2f} mm < {m.check.required * 1e3:.2f} mm)")
    if m.timing is None:
        out.append(f"{where}: no validated timing")
    elif not (m.timing.max_tcp_speed <= cap + SPEED_TOL):
        out.append(f"{where}: verified TCP speed {m.timing.max_tcp_speed:.4f} m/s > cap "
                   f"{cap:.4f} m/s")
    return out


def _line_deviations(ms: list[MotionStep], paths: list[np.ndarray], kin: CellTcp
                     ) -> np.ndarray:
    """Per motion, the largest distance of its checked path from the line the controller
    follows: TCP samples from the straight segment between the end points' TCPs [m] for a
    :class:`LinearMove` (in W: a rigid transform keeps distances), joint samples from the
    joint line [rad] otherwise; one batched FK for all the linear ones. NaN propagates (and
    passes every ``>`` test, as for one motion at a time)."""
    lin = np.array([isinstance(m, LinearMove) for m in ms])
    out = np.empty(len(ms))
    for mask, tcp in ((lin, True), (~lin, False)):
        idx = np.flatnonzero(mask)
        if not idx.size:
            continue
        n = np.array([len(paths[i]) for i in idx])
        seg = np.repeat(np.arange(idx.size), n)
        ends = np.array([[ms[i].q_start, ms[i].q_end] for i in idx], float)  # (k, 2, 6)
        X = np.concatenate([paths[i] for i in idx])
        if tcp:
            P = kin.p_WT(np.concatenate([ends.reshape(-1, 6), X]))
            ends, X = P[:2 * idx.size].reshape(-1, 2, 3), P[2 * idx.size:]
        a, d = ends[:, 0], ends[:, 1] - ends[:, 0]
        L2 = np.einsum("kj,kj->k", d, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where((L2 > 0.0)[seg], np.einsum("nj,nj->n", X - a[seg], d[seg]) / L2[seg],
                         0.0)
        r = X - (a[seg] + np.clip(s, 0.0, 1.0)[:, None] * d[seg])
        dev = np.linalg.norm(r, axis=1) if tcp else np.abs(r).max(axis=1)
        out[idx] = np.maximum.reduceat(dev, np.cumsum(n) - n)
    return out


def _end_pose_errors(ms: list[MotionStep], kin: CellTcp) -> tuple[np.ndarray, np.ndarray]:
    """``(dp [m], angle [rad])`` per motion between ``X_WT_end`` and FK of ``q_end`` (NaN
    where the motion has no ``X_WT_end``), one batched FK."""
    dp, da = np.full(len(ms), np.nan), np.full(len(ms), np.nan)
    idx = [i for i, m in enumerate(ms) if m.X_WT_end is not None]
    if idx:
        X_BF = kin.arm.fk_batch(np.array([ms[i].q_end for i in idx], float))
        X_WT = kin.X_WB.GetAsMatrix4() @ X_BF @ kin.X_FT.GetAsMatrix4()
        X_end = np.array([ms[i].X_WT_end.GetAsMatrix4() for i in idx])
        dp[idx] = np.linalg.norm(X_end[:, :3, 3] - X_WT[:, :3, 3], axis=1)
        M = np.swapaxes(X_WT[:, :3, :3], 1, 2) @ X_end[:, :3, :3]
        w = np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0],
                      M[:, 1, 0] - M[:, 0, 1]], axis=1)
        da[idx] = np.arctan2(np.linalg.norm(w, axis=1) / 2,
                             (np.trace(M, axis1=1, axis2=2) - 1.0) / 2)
    return dp, da


def _motion_problems(ms: list[MotionStep], kin: CellTcp, cap: float) -> list[list[str]]:
    """The problems of each motion of ``ms`` (one list per motion, in its order): joint values,
    records, joint limits, the checked path (present, from ``q_start`` to ``q_end``, on the
    controller's line), ``X_WT_end`` against FK and a linear move's commanded speed."""
    out: list[list[str]] = []
    good, paths = [], []
    for m in ms:
        where = f"step '{names.comment_text(m.label)}'"
        bad = _bad_joint_values(m)
        if bad is not None:
            out.append([f"{where}: {bad} is missing or not 6 finite joint values"])
            continue
        out.append(_record_problems(m, where, cap))
        good.append(len(out) - 1)
        paths.append(_checked_path(m))
    if not good:
        return out
    g = [ms[i] for i in good]
    Q = np.array([[m.q_start, m.q_end] for m in g], float)  # (k, 2, 6)
    arm = kin.arm
    in_limits = np.all((Q >= arm.lower - 1e-9) & (Q <= arm.upper + 1e-9), axis=(1, 2))
    on = [j for j, p in enumerate(paths) if p is not None]
    dev = np.full(len(g), np.nan)
    dev[on] = _line_deviations([g[j] for j in on], [paths[j] for j in on], kin)
    dp, da = _end_pose_errors(g, kin)
    for j, (i, m) in enumerate(zip(good, g, strict=True)):
        where, probs = f"step '{names.comment_text(m.label)}'", out[i]
        if not in_limits[j]:
            probs.append(f"{where}: joint target outside the joint limits")
        path = paths[j]
        if path is None:
            probs.append(f"{where}: no checked path")
            continue
        if (np.max(np.abs(path[0] - Q[j, 0])) > CONTINUITY_TOL
                or np.max(np.abs(path[-1] - Q[j, 1])) > CONTINUITY_TOL):
            probs.append(f"{where}: checked path does not run from q_start to q_end")
        if dp[j] > POSE_TOL[0] or da[j] > POSE_TOL[1]:
            probs.append(f"{where}: X_WT_end disagrees with FK of q_end by {dp[j] * 1e3:.3f} mm, "
                         f"{math.degrees(da[j]):.4f} deg (wrong cell?)")
        probs += _line_problems(m, where, dev[j], cap)
    return out


def _line_problems(m: MotionStep, where: str, dev: float, cap: float) -> list[str]:
    """A motion's path off the controller's line by ``dev`` ([m] TCP for a
    :class:`LinearMove`, [rad] joints otherwise), and a linear move's commanded speed."""
    if not isinstance(m, LinearMove):
        if dev > JOINT_LINE_TOL:
            return [f"{where}: checked path is not joint-linear (deviation {dev:.2e} rad; "
                    "a controller MoveAbsJ/movej would not follow it)"]
        return []
    out = []
    if not (0.0 < m.tcp_speed <= cap + SPEED_TOL):
        out.append(f"{where}: commanded tcp_speed {m.tcp_speed} m/s not in (0, {cap}]")
    if dev > TCP_LINE_TOL:
        out.append(f"{where}: checked path leaves the straight TCP line by "
                   f"{dev * 1e3:.3f} mm (a controller MoveL/movel would not follow it)")
    return out


def task_problems(task: BrickTask, cell: Workcell, q_prev=None, s_prev=None) -> list[str]:
    """Why ``task`` may not be exported (empty when it may); ``q_prev`` [rad] the previous end,
    ``s_prev`` [m] the previous brick's track station."""
    out = []
    if task.failure is not None:
        out.append(f"failed validation at step '{names.comment_text(task.failure.step)}': "
                   f"{names.comment_text(task.failure.reason, 200)}")
    out += track_problems(task, cell, s_prev)
    kin = CellTcp.of(cell, task.station or 0.0)
    cap = cell.motion.tcp_speed_max
    motions = task.motions()
    if not motions:
        out.append("no motions")
    q = None if q_prev is None else np.asarray(q_prev, float)
    for m, probs in zip(motions, _motion_problems(motions, kin, cap), strict=True):
        out.extend(probs)
        if q is not None and m.q_start is not None and np.shape(m.q_start) == (6,) \
                and np.max(np.abs(np.asarray(m.q_start) - q)) > CONTINUITY_TOL:
            out.append(f"step '{names.comment_text(m.label)}': q_start is not where the previous "
                       "motion ended (the move in between was never checked)")
        q = m.q_end if m.q_end is not None and np.shape(m.q_end) == (6,) else None
    projections = [s for s in task.steps if isinstance(s, Project)]
    for s in projections:
        if s.X_WP is None or s.footprint_W is None or np.shape(s.footprint_W) != (4, 3):
            out.append(f"step '{names.comment_text(s.label)}': projection without pose or "
                       "footprint")
    if any(isinstance(s, Grip) for s in task.steps) and (
            task.X_WOpickup is None or not projections):
        out.append("no pickup pose or projected footprint to size the brick payload")
    return out


def check_exportable(plan: BuildPlan, cell: Workcell) -> None:
    """Raise :class:`ExportRefused` unless every brick validated and matches ``cell``.

    Beyond ``task.ok`` this checks what the controller will actually do: every motion has a
    passed collision check and a validated timing under the cap, its path is the one the
    controller interpolates (joint-linear / straight TCP line), consecutive motions join, and
    the planner's poses agree with FK of the joint values in this cell.
    """
    problems: dict[str, list[str]] = {}
    if plan.robot != cell.robot.model:
        problems["<plan>"] = [f"plan is for robot '{names.comment_text(plan.robot)}', the cell "
                              f"has '{cell.robot.model}'"]
    if not plan.tasks:
        problems["<plan>"] = problems.get("<plan>", []) + ["plan has no bricks"]
    q_prev = None
    s_prev = None if cell.track is None else 0.0  # the carriage starts at 0
    for task in plan.tasks:
        probs = task_problems(task, cell, q_prev, s_prev)
        if probs:
            problems[task.brick_id] = probs
        ms = task.motions()
        q_prev = ms[-1].q_end if ms else q_prev
        s_prev = task.station
    if problems:
        raise ExportRefused(problems)
