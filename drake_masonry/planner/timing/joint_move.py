"""Timing of joint moves (MoveAbsJ/movej): phase-synchronised, jerk-limited Ruckig profiles
whose path parameter cruises at the TCP cap.

Units: s, rad, m/s.
"""

from __future__ import annotations

import math

import numpy as np
import ruckig

from drake_masonry.plan import Timing
from drake_masonry.planner.timing.limits import NDOF, JointLimits, as_tcp_model, check_caps, check_q
from drake_masonry.planner.timing.trajectories import RuckigTrajectory, ruckig_1dof
from drake_masonry.planner.timing.verify import (
    make_timing,
    sample_times,
    static_timing,
    verify_trajectory,
)
from drake_masonry.spec.errors import PlanningError


def joint_line_deviation(q: np.ndarray, q0: np.ndarray, dq: np.ndarray) -> float:
    """Max distance [rad] of samples ``q`` ``(n, 6)`` from the segment ``q0 → q0 + dq``."""
    s = np.clip((q - q0) @ dq / (dq @ dq), 0.0, 1.0)
    return float(np.abs(q - q0 - s[:, None] * dq).max())


def _ruckig_phase(q0, q1, limits: JointLimits) -> ruckig.Trajectory | None:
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




def _joint_line_trajectory(q0, q1, limits: JointLimits, force_scalar: bool = False
                           ) -> RuckigTrajectory:
    """Time-optimal (for the limits) rest-to-rest straight line in joint space."""
    dq = q1 - q0
    if not force_scalar:
        traj = _ruckig_phase(q0, q1, limits)
        if traj is not None:
            rt = RuckigTrajectory(traj, limits)
            ts = sample_times(rt.duration, 1e-3)
            if joint_line_deviation(rt.q(ts), q0, dq) <= 1e-9:
                rt.phase_synchronised = True
                return rt
    # Scalar path s ∈ [0, 1]: q = q0 + s dq, limits of s = min_i limit_i / |dq_i|.
    moving = np.abs(dq) > 0.0
    ad = np.abs(dq[moving])
    traj = ruckig_1dof(1.0, float((limits.velocity[moving] / ad).min()),
                        float((limits.acceleration[moving] / ad).min()),
                        float((limits.jerk[moving] / ad).min()))
    rt = RuckigTrajectory(traj, limits, q0=q0, dq=dq)
    rt.phase_synchronised = False
    return rt


COARSE_DT = 0.01  # [s] sampling period of the TCP-cap scaling iterations


def time_joint_move(q0: np.ndarray, q1: np.ndarray, limits: JointLimits, tcp,
                    v_tcp_max: float = 0.25, v_tcp_target: float = 0.24,
                    verify_dt: float = 1e-3, store_dt: float = 0.01,
                    max_iterations: int = 8, force_scalar: bool = False) -> Timing:
    """Times the joint-space straight line ``q0 → q1`` (``(6,)`` [rad] each), rest to rest.

    Ruckig with phase synchronisation under ``limits`` (velocity, acceleration, jerk); if the
    sampled path leaves the segment by more than 1e-9 rad (Ruckig falls back to time
    synchronisation silently when phase synchronisation is impossible) or ``force_scalar``,
    a 1-DOF profile of the path parameter is used instead (exactly linear). If that move
    is faster than ``v_tcp_target`` [m/s] at the TCP, the joint velocity limits are lowered
    to ``|Δq_i| · v_tcp_target / G`` (``G`` = :func:`joint_line_gain`, so the path parameter
    cruises at the TCP cap while accelerations and jerks stay at the joint limits) and the
    move recomputed. Then, while the max sampled TCP speed still exceeds the target, the
    limits are scaled by (k, k², k³) with ``k = v_tcp_target / measured`` (exact time
    scaling of a rest-to-rest move) and the move recomputed.

    ``tcp``: a :class:`TcpModel` or a callable ``(n, 6) -> (n, 3)`` [m].
    ``verify_dt`` [s]: verification sampling period; ``store_dt`` [s]: period of the samples
    stored in the returned :class:`~drake_masonry.plan.Timing` (plus the exact end point).
    Raises :class:`InputError` on bad input, :class:`PlanningError` if the result does not
    verify (TCP speed ≤ ``v_tcp_max``, joint limits held).
    """
    q0 = check_q(q0, "q0", limits)
    q1 = check_q(q1, "q1", limits)
    check_caps(v_tcp_max, v_tcp_target)
    tcp = as_tcp_model(tcp)
    if np.array_equal(q0, q1):
        return static_timing(q0, 0.0, store_dt, verify_dt)
    lim = limits
    traj = _joint_line_trajectory(q0, q1, lim, force_scalar)
    coarse_dt = max(verify_dt, min(COARSE_DT, traj.duration / 50.0))
    if verify_trajectory(traj, limits, tcp, v_tcp_max, coarse_dt).max_tcp_speed > v_tcp_target:
        # Too fast for the TCP cap: cruise the path parameter at v_tcp_target / G instead.
        lim = _cap_path_speed(q0, q1, limits, tcp, v_tcp_target)
        traj = _joint_line_trajectory(q0, q1, lim, force_scalar)
    # The scaling iterations sample at a coarse period (the gap between v_tcp_target and
    # v_tcp_max absorbs the coarse sampling); the result is then verified at verify_dt and,
    # should it still exceed the target, scaled again on the fine samples.
    coarse_dt = max(verify_dt, min(COARSE_DT, traj.duration / 50.0))
    dt = coarse_dt
    report = None
    for _ in range(max_iterations):
        report = verify_trajectory(traj, limits, tcp, v_tcp_max, dt)
        if not report.finite:
            raise PlanningError("time_joint_move: non-finite samples in the trajectory")
        if report.max_tcp_speed <= v_tcp_target:
            if dt == verify_dt:
                break
            dt = verify_dt
            continue
        # Exact time scaling; the small margin absorbs the sampling phase of the new grid.
        k = v_tcp_target / report.max_tcp_speed * (1.0 - 1e-4)
        lim = lim.scaled(k)
        traj = _joint_line_trajectory(q0, q1, lim, force_scalar)
    if report is None or dt != verify_dt or report.max_tcp_speed > v_tcp_target:
        report = verify_trajectory(traj, limits, tcp, v_tcp_max, verify_dt)
    if not report.ok:
        raise PlanningError(f"time_joint_move: the timed move does not verify: {report}")
    return make_timing("ruckig", traj, report, store_dt, verify_dt)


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
    """Limits whose velocities keep the path speed ``ṡ ≤ v_tcp_target / G``.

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


