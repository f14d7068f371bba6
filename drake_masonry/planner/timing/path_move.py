"""Timing of straight TCP lines (MoveL/movel): a jerk-limited Ruckig profile of the path
parameter along a C2 spline through the IK samples, or TOPP-RA with an arm-only plant.

Units: s, rad, m, m/s.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.optimization import (
    CalcGridPointsOptions,
    Toppra,
    ToppraDiscretization,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_masonry.plan import Timing
from drake_masonry.planner.timing.limits import (
    NDOF,
    JointLimits,
    PlantTcpModel,
    TcpModel,
    as_tcp_model,
    check_caps,
    check_q,
)
from drake_masonry.planner.timing.trajectories import (
    PathTrajectory,
    RuckigTrajectory,
    TimeScaledTrajectory,
    ruckig_1dof,
)
from drake_masonry.planner.timing.verify import make_timing, static_timing, verify_trajectory
from drake_masonry.spec.errors import InputError, PlanningError


def spline_path(path_q: np.ndarray) -> tuple[PiecewisePolynomial, np.ndarray]:
    """C2 cubic spline (not-a-knot ends) through the samples, over ``s ∈ [0, 1]`` proportional
    to the cumulative joint-space chord length. Returns the path and the breaks ``(k,)``."""
    chord = np.linalg.norm(np.diff(path_q, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(chord))) / chord.sum()
    if len(path_q) == 2:
        return PiecewisePolynomial.FirstOrderHold(s, path_q.T), s
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(s, path_q.T, False), s


def path_deviation(path: PiecewisePolynomial, breaks: np.ndarray, path_q: np.ndarray,
                    tcp: TcpModel, n_per_seg: int = 4) -> tuple[float, float]:
    """Max deviation of the spline from the sample polyline: in joint space [rad] (against
    linear interpolation of the samples) and of the TCP [m] (distance from the chord between
    the TCP positions of the two adjacent samples)."""
    u = (np.arange(1, n_per_seg) / n_per_seg)[None, :]  # interior fractions of a segment
    s = (breaks[:-1, None] + u * np.diff(breaks)[:, None]).reshape(-1)
    seg = np.repeat(np.arange(len(breaks) - 1), n_per_seg - 1)
    uu = np.tile(u[0], len(breaks) - 1)
    q_spline = path.vector_values(s).T
    q_lin = path_q[seg] + uu[:, None] * (path_q[seg + 1] - path_q[seg])
    dev_q = float(np.abs(q_spline - q_lin).max())
    p_samples = tcp.p_WT(path_q)
    p = tcp.p_WT(q_spline)
    a, b = p_samples[seg], p_samples[seg + 1]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    w = np.clip(((p - a) * ab).sum(axis=1) / L2, 0.0, 1.0)
    dev_tcp = float(np.linalg.norm(p - a - w[:, None] * ab, axis=1).max())
    return dev_q, dev_tcp


def toppra_trajectory(path, limits: JointLimits, plant, frame_T, v_tcp_target: float,
            grid: np.ndarray) -> PiecewisePolynomial | None:
    toppra = Toppra(path, plant, grid)
    toppra.AddJointVelocityLimit(-limits.velocity, limits.velocity)
    toppra.AddJointAccelerationLimit(-limits.acceleration, limits.acceleration,
                                     ToppraDiscretization.kInterpolation)
    if frame_T is not None:
        toppra.AddFrameTranslationalSpeedLimit(frame_T, v_tcp_target)
    return toppra.SolvePathParameterization()


def toppra_grid(path, n_segments: int) -> np.ndarray:
    """TOPP-RA grid points ``(m,)`` over the path parameter: Drake's curvature-adaptive
    ``CalcGridPoints`` with at least ``n_segments`` segments of at most 1/n_segments."""
    options = CalcGridPointsOptions()
    span = path.end_time() - path.start_time()
    options.max_seg_length = span / n_segments
    options.min_points = n_segments + 1
    options.max_iter = 30
    return np.asarray(Toppra.CalcGridPoints(path, options)).reshape(-1)


ARC_SAMPLES_PER_SEGMENT = 16  # samples of the spline per segment for the profile's limits


def _arc_profile(path, limits: JointLimits, tcp: TcpModel, v_tcp_target: float
                 ) -> PathTrajectory:
    """Fallback: a jerk-limited 1-DOF Ruckig profile of ``s`` along the spline with limits of
    ``ṡ, s̈, s⃛`` derived from the path's derivative bounds (conservative; the caller then
    time-scales on the verified ratios)."""
    # Samples: ARC_SAMPLES_PER_SEGMENT per spline segment (uniform in s, ≤ 2001) plus every
    # break, where |q''| of the cubic (piecewise linear q'') has its maxima.
    breaks = np.asarray(path.get_segment_times())
    n = int(min(2000, ARC_SAMPLES_PER_SEGMENT * (len(breaks) - 1)))
    s = np.linspace(path.start_time(), path.end_time(), max(n, 16) + 1)
    sb = np.union1d(s, breaks)
    d1 = np.abs(path.MakeDerivative(1).vector_values(sb)).max(axis=1)  # (6,) max |q'(s)|
    d2 = np.abs(path.MakeDerivative(2).vector_values(sb)).max(axis=1)  # (6,) max |q''(s)|
    p = tcp.p_WT(path.vector_values(s).T)
    dp = np.linalg.norm(np.diff(p, axis=0), axis=1).max() / (s[1] - s[0])  # max ‖dp/ds‖ [m]
    eps = 1e-12
    sd_max = float(np.min(limits.velocity / np.maximum(d1, eps)))
    if dp > eps:
        sd_max = min(sd_max, v_tcp_target / dp)
    # Leave half of each joint's acceleration for the centripetal part q'' ṡ².
    sd_max = min(sd_max, float(np.min(np.sqrt(0.5 * limits.acceleration / np.maximum(d2, eps)))))
    sdd_max = float(np.min((limits.acceleration - d2 * sd_max ** 2) / np.maximum(d1, eps)))
    sddd_max = float(np.min(limits.jerk / np.maximum(d1, eps)))
    # s runs from path.start_time() = 0 (see spline_path) to path.end_time().
    rt = ruckig_1dof(path.end_time() - path.start_time(), sd_max, sdd_max, sddd_max)
    return PathTrajectory(path, RuckigTrajectory(rt, limits), rt.duration)


def time_path(path_q: np.ndarray, limits: JointLimits, tcp=None, plant=None,
              plant_context=None, frame_T=None, v_tcp_max: float = 0.25,
              v_tcp_target: float = 0.24, verify_dt: float = 1e-3, store_dt: float = 0.01,
              grid_spacing_tcp: float = 2e-3, min_grid_segments: int = 100,
              method: str = "auto", max_iterations: int = 8) -> Timing:
    """Times a dense joint path ``path_q`` ``(k, 6)`` [rad] (the IK samples of a straight TCP
    line, LinearMove), rest to rest.

    The geometric path is a C2 cubic spline through the samples over a normalised
    joint-space chord length ``s ∈ [0, 1]``; it interpolates every sample, and its deviation
    from the sample polyline is measured and kept on the trajectory
    (``trajectory.path_deviation_q`` [rad], ``trajectory.path_deviation_tcp`` [m]).

    ``method="auto"``/``"toppra"``: Drake TOPP-RA with the joint velocity and acceleration
    limits (``kInterpolation``) and, given ``plant`` and ``frame_T``, the TCP speed limit
    ``v_tcp_target`` [m/s] on a grid with TCP spacing ≤ ``grid_spacing_tcp`` [m] (and at least
    ``min_grid_segments`` segments). TOPP-RA needs a plant whose positions are exactly the 6
    joints (the arm and welded tool only, no free bodies); without one, "auto" uses the
    fallback. TOPP-RA does not limit jerk. ``"ruckig"``: the fallback, a jerk-limited 1-DOF
    profile of ``s``.

    Either way the result is sampled every ``verify_dt`` [s]; if the TCP speed exceeds
    ``v_tcp_max`` or a joint velocity/acceleration ratio exceeds 1 the motion is time-scaled
    (exact, keeps the path) and verified again. ``tcp``: a :class:`TcpModel` or a callable
    ``(n, 6) -> (n, 3)`` [m]; defaults to :class:`PlantTcpModel` (``plant``, ``frame_T``,
    ``plant_context``). Raises :class:`InputError` on bad input and :class:`PlanningError`
    if no verified timing is found (e.g. a spline position outside the joint limits).
    """
    path_q = np.asarray(path_q, dtype=float)
    if path_q.ndim != 2 or path_q.shape[1] != NDOF:
        raise InputError(f"path_q: expected shape (k, 6), got {path_q.shape}")
    if len(path_q) < 2:
        raise InputError(f"path_q: need at least 2 samples, got {len(path_q)}")
    if not np.isfinite(path_q).all():
        bad = int(np.flatnonzero(~np.isfinite(path_q).all(axis=1))[0])
        raise InputError(f"path_q: sample {bad} contains NaN/inf")
    for i in (0, len(path_q) - 1):
        check_q(path_q[i], f"path_q[{i}]", limits)
    check_caps(v_tcp_max, v_tcp_target)
    if method not in ("auto", "toppra", "ruckig"):
        raise InputError(f"time_path: method must be auto|toppra|ruckig, got {method!r}")
    if tcp is None:
        if plant is None or frame_T is None:
            raise InputError("time_path: give tcp, or plant and frame_T")
        tcp = PlantTcpModel(plant, frame_T, plant_context)
    tcp = as_tcp_model(tcp)

    # Drop repeated samples (zero chord): the spline needs strictly increasing breaks.
    keep = np.concatenate(([True], np.linalg.norm(np.diff(path_q, axis=0), axis=1) > 1e-12))
    path_q = path_q[keep]
    if len(path_q) < 2:
        return static_timing(path_q[0], 0.0, store_dt, verify_dt)
    path, breaks = spline_path(path_q)
    dev_q, dev_tcp = path_deviation(path, breaks, path_q, tcp)

    use_toppra = method == "toppra" or (
        method == "auto" and plant is not None and plant.num_positions() == NDOF)
    traj, used = None, "ruckig"
    grid = np.zeros(0)
    if use_toppra:
        if plant is None or plant.num_positions() != NDOF:
            raise InputError("time_path(method='toppra'): needs a plant with exactly 6 positions")
        L_tcp = float(np.linalg.norm(np.diff(tcp.p_WT(path_q), axis=0), axis=1).sum())
        n_seg = max(min_grid_segments, math.ceil(L_tcp / grid_spacing_tcp))
        grid = toppra_grid(path, n_seg)
        s_traj = toppra_trajectory(path, limits, plant, frame_T, v_tcp_target, grid)
        if s_traj is not None:
            traj = PathTrajectory(path, s_traj, s_traj.end_time() - s_traj.start_time())
            used = "toppra"
        elif method == "toppra":
            raise PlanningError("time_path: TOPP-RA found no feasible parameterisation")
    if traj is None:
        traj = _arc_profile(path, limits, tcp, v_tcp_target)
    traj.path_deviation_q, traj.path_deviation_tcp = dev_q, dev_tcp
    traj.grid_points = len(grid)

    for _ in range(max_iterations):
        report = verify_trajectory(traj, limits, tcp, v_tcp_max, verify_dt)
        if not report.finite:
            raise PlanningError("time_path: non-finite samples in the trajectory")
        if not report.within_position_limits:
            raise PlanningError("time_path: the spline through the samples leaves the joint "
                                "position limits")
        k = 1.0
        if report.max_tcp_speed > v_tcp_max:
            k = min(k, v_tcp_target / report.max_tcp_speed)
        if report.max_joint_speed_ratio > 1.0:
            k = min(k, (1.0 - 1e-3) / report.max_joint_speed_ratio)
        if report.max_joint_accel_ratio > 1.0:
            k = min(k, math.sqrt((1.0 - 1e-3) / report.max_joint_accel_ratio))
        if k == 1.0:
            break
        traj = TimeScaledTrajectory(traj, k)
    else:
        report = verify_trajectory(traj, limits, tcp, v_tcp_max, verify_dt)
    if not report.ok:
        raise PlanningError(f"time_path: the timed path does not verify: {report}")
    return make_timing(used, traj, report, store_dt, verify_dt)
