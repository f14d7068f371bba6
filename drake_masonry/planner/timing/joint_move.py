"""Timing of joint moves (JointMove, MoveAbsJ/movej): phase-synchronised, jerk-limited Ruckig
profiles whose path parameter cruises at the TCP target speed.

What runs (:func:`time_joint_move`): Ruckig with phase synchronisation, so the joints move
on the joint-space straight line ``q0 → q1`` (the line that was collision-checked); where
Ruckig cannot keep that line, or ``TimingOptions.joint_synchronization == "scalar"``, a 1-DOF
Ruckig profile of the path parameter ``s`` with ``q = q0 + s (q1 − q0)``. Ruckig limits joint
space only: the TCP cap is enforced around it (cruise limits, then exact time scaling) and
verified by sampling.

Frames: W world, T TCP. Units: s, rad, m, m/s.
"""

from __future__ import annotations

import math

import numpy as np
import ruckig

from drake_masonry.plan import Timing
from drake_masonry.planner.timing.limits import NDOF, JointLimits, TcpModel, as_tcp_model, check_q
from drake_masonry.planner.timing.options import TimingOptions
from drake_masonry.planner.timing.trajectories import (
    JointLineTrajectory,
    JointTrajectory,
    RuckigTrajectory,
    ruckig_1dof,
)
from drake_masonry.planner.timing.verify import (
    VerifyReport,
    make_timing,
    sample_times,
    sample_trajectory,
    static_timing,
    verify_trajectory,
)
from drake_masonry.spec.errors import PlanningError

COARSE_DT = 0.01  # [s] sampling period of the TCP-cap scaling iterations
LINE_CHECK_DT = 1e-3  # [s] sampling period of the check that Ruckig kept the joint line


def time_joint_move(q0: np.ndarray, q1: np.ndarray, limits: JointLimits, tcp,
                    options: TimingOptions | None = None) -> Timing:
    """Times the joint-space straight line ``q0 → q1`` (``(6,)`` [rad] each), rest to rest;
    returns its verified :class:`~drake_masonry.plan.Timing`, whose ``trajectory`` is a
    :class:`RuckigTrajectory` (phase-synchronised) or a :class:`JointLineTrajectory`.

    Ruckig with phase synchronisation under ``limits`` (velocity, acceleration, jerk); if the
    sampled path leaves the segment by more than 1e-9 rad (Ruckig falls back to time
    synchronisation silently when phase synchronisation is impossible) or
    ``options.joint_synchronization == "scalar"``, a 1-DOF profile of the path parameter is
    used instead (exactly linear). If that move is faster than ``options.tcp_speed_target``
    [m/s] at the TCP, the joint velocity limits are lowered to ``|Δq_i| · v_target / G``
    (``G`` = :func:`joint_line_gain`, so the path parameter cruises at the TCP target while
    accelerations and jerks stay at the joint limits) and the move recomputed. Then, while
    the max sampled TCP speed still exceeds the target, the limits are scaled by (k, k², k³)
    with ``k = v_target / measured`` (exact time scaling of a rest-to-rest move) and the move
    recomputed.

    ``tcp``: a :class:`TcpModel` or a callable ``(n, 6) -> (n, 3)`` [m]. Raises
    :class:`InputError` on bad input, :class:`PlanningError` if the result does not verify
    (TCP speed ≤ ``options.tcp_speed_max``, joint limits held).
    """
    options = options or TimingOptions()
    q0 = check_q(q0, "q0", limits)
    q1 = check_q(q1, "q1", limits)
    tcp = as_tcp_model(tcp)
    if np.array_equal(q0, q1):
        return static_timing(q0, 0.0, options)
    scalar = options.joint_synchronization == "scalar"
    lim = limits
    line = _joint_line(q0, q1, lim, scalar, keep_samples=False)
    v_target = options.tcp_speed_target
    if _max_tcp_speed(line[0], limits, tcp, options) > v_target:
        # Too fast for the TCP cap: cruise the path parameter at v_target / G instead.
        lim = _cap_path_speed(q0, q1, limits, tcp, v_target)
        line = _joint_line(q0, q1, lim, scalar)
    traj, report = _scale_to_target(line, lim, q0, q1, limits, tcp, options)
    if not report.ok:
        raise PlanningError(f"time_joint_move: the timed move does not verify: {report}")
    return make_timing(traj, report, options)


def _coarse_dt(traj: JointTrajectory, options: TimingOptions) -> float:
    return max(options.verify_dt, min(COARSE_DT, traj.duration / 50.0))


def _max_tcp_speed(traj: JointTrajectory, limits: JointLimits, tcp: TcpModel,
                   options: TimingOptions) -> float:
    """Max ‖v_WT‖ [m/s] of ``traj`` sampled at the coarse period."""
    report = verify_trajectory(traj, limits, tcp, options.tcp_speed_max,
                               _coarse_dt(traj, options))
    return report.max_tcp_speed


def _scale_to_target(line: tuple, lim: JointLimits, q0, q1, limits: JointLimits,
                     tcp: TcpModel, options: TimingOptions
                     ) -> tuple[JointTrajectory, VerifyReport]:
    """Recomputes the move under limits scaled by (k, k², k³) until its sampled TCP speed is
    at most the target; returns it with its report at ``options.verify_dt``.

    The scaling iterations sample at a coarse period (the gap between target and cap absorbs
    the coarse sampling); the result is then verified at ``verify_dt`` and, should it still
    exceed the target, scaled again on the fine samples. ``line``: ``(trajectory, its
    samples every LINE_CHECK_DT or None)`` as from :func:`_joint_line`, the trajectory
    computed with ``lim``; ``limits``: the joint limits it is verified against.
    """
    scalar = options.joint_synchronization == "scalar"
    v_target, verify_dt = options.tcp_speed_target, options.verify_dt
    traj, samples = line
    dt = _coarse_dt(traj, options)
    report = None
    for _ in range(options.max_iterations):
        # (the line check's samples are used only where they are this period's grid)
        report = verify_trajectory(traj, limits, tcp, options.tcp_speed_max, dt, samples)
        if not report.finite:
            raise PlanningError("time_joint_move: non-finite samples in the trajectory")
        if report.max_tcp_speed <= v_target:
            if dt == verify_dt:
                break
            dt = verify_dt
            continue
        # Exact time scaling; the small margin absorbs the sampling phase of the new grid.
        lim = lim.scaled(v_target / report.max_tcp_speed * (1.0 - 1e-4))
        traj, samples = _joint_line(q0, q1, lim, scalar)
    if report is None or dt != verify_dt or report.max_tcp_speed > v_target:
        report = verify_trajectory(traj, limits, tcp, options.tcp_speed_max, verify_dt, samples)
    return traj, report


def joint_line_trajectory(q0: np.ndarray, q1: np.ndarray, limits: JointLimits,
                          scalar: bool = False) -> RuckigTrajectory | JointLineTrajectory:
    """Time-optimal (for ``limits``, no TCP cap) rest-to-rest straight line ``q0 → q1``
    (``(6,)`` [rad]) in joint space: phase-synchronised Ruckig where it stays on the line
    within 1e-9 rad at LINE_CHECK_DT (1 ms) samples, else (or if ``scalar``) the 1-DOF
    profile of ``s``."""
    return _joint_line(q0, q1, limits, scalar, keep_samples=False)[0]


def _joint_line(q0: np.ndarray, q1: np.ndarray, limits: JointLimits, scalar: bool,
                keep_samples: bool = True) -> tuple:
    """:func:`joint_line_trajectory` and, if ``keep_samples`` and it is the
    phase-synchronised profile, the samples every LINE_CHECK_DT its line check took (with
    velocities and accelerations, for the verification at that period; else ``None``)."""
    dq = q1 - q0
    if not scalar:
        traj = _ruckig_phase(q0, q1, limits)
        if traj is not None:
            rt = RuckigTrajectory(traj, limits)
            if keep_samples:
                samples = sample_trajectory(rt, LINE_CHECK_DT)
                q = samples.q  # the samples and the end points once more (at rest beyond)
            else:
                samples, q = None, rt.q(sample_times(rt.duration, LINE_CHECK_DT))
            if joint_line_deviation(q, q0, dq) <= 1e-9:
                return rt, samples
    # Scalar path s ∈ [0, 1]: q = q0 + s dq, limits of s = min_i limit_i / |dq_i|.
    moving = np.abs(dq) > 0.0
    ad = np.abs(dq[moving])
    traj = ruckig_1dof(1.0, float((limits.velocity[moving] / ad).min()),
                       float((limits.acceleration[moving] / ad).min()),
                       float((limits.jerk[moving] / ad).min()))
    return JointLineTrajectory(RuckigTrajectory(traj, limits), q0, dq), None


def _ruckig_phase(q0, q1, limits: JointLimits) -> ruckig.Trajectory | None:
    """Ruckig's phase-synchronised rest-to-rest 6-DOF move, or ``None`` if it fails."""
    inp = ruckig.InputParameter(NDOF)
    inp.current_position = q0.tolist()
    inp.current_velocity = [0.0] * NDOF
    inp.current_acceleration = [0.0] * NDOF
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * NDOF
    inp.target_acceleration = [0.0] * NDOF
    inp.max_velocity = limits.velocity.tolist()
    inp.max_acceleration = limits.acceleration.tolist()
    inp.max_jerk = limits.jerk.tolist()
    inp.synchronization = ruckig.Synchronization.Phase
    traj = ruckig.Trajectory(NDOF)
    try:
        result = ruckig.Ruckig(NDOF).calculate(inp, traj)
    except ruckig.RuckigError:
        return None
    return traj if result in (ruckig.Result.Working, ruckig.Result.Finished) else None


def joint_line_deviation(q: np.ndarray, q0: np.ndarray, dq: np.ndarray) -> float:
    """Max distance [rad] of samples ``q`` ``(n, 6)`` from the segment ``q0 → q0 + dq``."""
    d = q.T - q0[:, None]  # (6, n): one row per joint
    s = np.clip(dq @ d / (dq @ dq), 0.0, 1.0)
    d -= dq[:, None] * s
    return float(max(d.max(), -d.min()))


def joint_line_gain(q0: np.ndarray, q1: np.ndarray, tcp, step: float = 0.005,
                    min_segments: int = 200) -> float:
    """``G = max_s ‖dp_WT/ds‖`` [m] along ``q(s) = q0 + s (q1 − q0)``, ``s ∈ [0, 1]``.

    Finite differences on segments of at most ``step`` [rad] of the leading joint (and at
    least ``min_segments``), plus a safety factor for the curvature between samples (1 % —
    the gain of a 6-R arm varies smoothly at this resolution; results are verified by
    sampling anyway). ``tcp``: a :class:`TcpModel` (e.g. ``kinematics.CellTcp``).
    """
    q0 = np.asarray(q0, float)
    q1 = np.asarray(q1, float)
    n = max(min_segments, math.ceil(float(np.max(np.abs(q1 - q0))) / step))
    s = np.linspace(0.0, 1.0, n + 1)
    p = as_tcp_model(tcp).p_WT(q0[None, :] + s[:, None] * (q1 - q0)[None, :])
    return 1.01 * float(np.linalg.norm(np.diff(p, axis=0), axis=1).max() * n)


def _cap_path_speed(q0, q1, limits: JointLimits, tcp, v_tcp_target: float) -> JointLimits:
    """Limits whose velocities keep the path speed ``ṡ ≤ v_tcp_target / G`` [1/s].

    With phase synchronisation every joint moves as ``q_i = q0_i + s(t) Δq_i``, so joint
    velocity limits ``|Δq_i| · ṡ_max`` bound ``ṡ`` and hence ``‖v_WT‖ = ‖dp/ds‖ ṡ ≤ G ṡ_max``:
    the TCP cap becomes a cruise speed while the accelerations and jerks stay at the joint
    limits (much faster than slowing the whole motion down uniformly).
    """
    G = joint_line_gain(q0, q1, tcp)
    dq = np.abs(q1 - q0)
    if G <= 0.0:
        return limits
    sd_max = v_tcp_target / G
    vel = limits.velocity.copy()
    moving = dq > 1e-12
    vel[moving] = np.minimum(vel[moving], dq[moving] * sd_max)
    return JointLimits(limits.lower.copy(), limits.upper.copy(), vel,
                       limits.acceleration.copy(), limits.jerk.copy())
