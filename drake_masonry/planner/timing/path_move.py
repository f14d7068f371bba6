"""Timing of straight TCP lines (LinearMove, MoveL/movel) along a C2 spline through the IK
samples: a jerk-limited Ruckig profile of the path parameter, or Drake TOPP-RA for a TCP
model that is an arm-only Drake plant.

What runs when (:func:`time_path`, ``TimingOptions.line_method``):

- ``"ruckig"``, and ``"auto"`` with any TCP model but an arm-only :class:`PlantTcpModel` —
  e.g. the planner's analytic ``kinematics.CellTcp``, so every LinearMove of a plan is timed
  this way: a 1-DOF jerk-limited Ruckig profile of ``s`` whose velocity, acceleration and
  jerk limits follow from the spline's derivative bounds and the TCP target speed.
- ``"toppra"``, and ``"auto"`` with a :class:`PlantTcpModel` whose plant has exactly the 6
  joint positions: Drake ``Toppra`` with the joint velocity and acceleration limits
  (``ToppraDiscretization.kInterpolation``) and ``AddFrameTranslationalSpeedLimit`` at the
  TCP target speed, on a dense grid (TCP spacing ≤ ``grid_spacing_tcp``). It does not limit
  jerk. "auto" falls back to Ruckig if TOPP-RA finds no parameterisation.

Either way the result is verified by sampling and time-scaled until it passes.

Frames: W world, T TCP. Units: s, rad, m, m/s.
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
    check_q,
)
from drake_masonry.planner.timing.options import TimingOptions
from drake_masonry.planner.timing.path import SplinePath, spline_path
from drake_masonry.planner.timing.trajectories import (
    PathTrajectory,
    PolynomialTrajectory,
    RuckigTrajectory,
    ruckig_1dof,
)
from drake_masonry.planner.timing.verify import (
    VerifyReport,
    make_timing,
    static_timing,
    verify_trajectory,
)
from drake_masonry.spec.errors import InputError, PlanningError


def time_path(path_q: np.ndarray, limits: JointLimits, tcp,
              options: TimingOptions | None = None) -> Timing:
    """Times a dense joint path ``path_q`` ``(k, 6)`` [rad] (the IK samples of a straight TCP
    line), rest to rest; returns its verified :class:`~drake_masonry.plan.Timing`, whose
    ``trajectory`` is a :class:`PathTrajectory` (method "ruckig" or "toppra").

    The geometric path is a C2 cubic spline through the samples over a normalised
    joint-space chord length ``s ∈ [0, 1]`` (:class:`SplinePath`: it interpolates every
    sample and carries its measured deviation from the sample polyline). ``s(t)`` comes from
    Ruckig or TOPP-RA as ``options.line_method`` and ``tcp`` decide (see the module
    docstring). The result is sampled every ``options.verify_dt`` [s]; while the TCP speed
    exceeds ``options.tcp_speed_max`` or a joint velocity/acceleration ratio exceeds 1, it is
    time-scaled (exact, keeps the path) and verified again.

    ``tcp``: a :class:`TcpModel` (a :class:`PlantTcpModel` of an arm-only plant makes
    TOPP-RA available) or a callable ``(n, 6) -> (n, 3)`` [m]. Raises :class:`InputError` on
    bad input and :class:`PlanningError` if no verified timing is found (e.g. the spline
    leaves the joint position limits).
    """
    options = options or TimingOptions()
    path_q, chord = _distinct_samples(_checked_path(path_q, limits))
    tcp = as_tcp_model(tcp)
    use_toppra = _use_toppra(tcp, options)
    if len(path_q) < 2:
        return static_timing(path_q[0], 0.0, options)
    path = spline_path(path_q, tcp, chord)
    traj = _toppra_timing(path, limits, tcp, options) if use_toppra else None
    if traj is None and options.line_method == "toppra":
        raise PlanningError("time_path: TOPP-RA found no feasible parameterisation")
    if traj is None:
        traj = ruckig_path_timing(path, limits, options.tcp_speed_target)
    traj, report = _scale_until_verified(traj, limits, tcp, options)
    return make_timing(traj, report, options)


def _checked_path(path_q, limits: JointLimits) -> np.ndarray:
    """``path_q`` as a finite ``(k ≥ 2, 6)`` array whose end points are within ``limits``."""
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
    return path_q


def _distinct_samples(path_q: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """``path_q`` without repeated samples (zero chord; the spline needs increasing breaks)
    and its chord lengths ``(k − 1,)`` [rad] (``None`` if samples were dropped)."""
    chord = np.linalg.norm(np.diff(path_q, axis=0), axis=1)
    keep = chord > 1e-12
    if keep.all():
        return path_q.copy(), chord  # (a copy, as the filtered array: not the caller's)
    return path_q[np.concatenate(([True], keep))], None


def _use_toppra(tcp: TcpModel, options: TimingOptions) -> bool:
    arm_plant = isinstance(tcp, PlantTcpModel) and tcp.arm_only
    if options.line_method == "toppra" and not arm_plant:
        raise InputError("time_path: line_method 'toppra' needs tcp = a PlantTcpModel of an "
                         "arm-only plant (exactly 6 positions)")
    return arm_plant and options.line_method != "ruckig"


def toppra_trajectory(q_of_s: PiecewisePolynomial, limits: JointLimits, plant, frame_T,
                      v_tcp_target: float, grid: np.ndarray) -> PiecewisePolynomial | None:
    """Drake TOPP-RA ``s(t)`` of the path ``q_of_s`` on ``grid`` ``(m,)``: joint velocity and
    acceleration limits (``kInterpolation``) and, if ``frame_T`` is given, the translational
    speed of ``frame_T`` ≤ ``v_tcp_target`` [m/s] (at the grid points only). ``None`` if
    infeasible. ``plant``: a MultibodyPlant whose positions are the path's 6 rows."""
    toppra = Toppra(q_of_s, plant, grid)
    toppra.AddJointVelocityLimit(-limits.velocity, limits.velocity)
    toppra.AddJointAccelerationLimit(-limits.acceleration, limits.acceleration,
                                     ToppraDiscretization.kInterpolation)
    if frame_T is not None:
        toppra.AddFrameTranslationalSpeedLimit(frame_T, v_tcp_target)
    return toppra.SolvePathParameterization()


def toppra_grid(q_of_s: PiecewisePolynomial, n_segments: int) -> np.ndarray:
    """TOPP-RA grid points ``(m,)`` over the path parameter: Drake's curvature-adaptive
    ``CalcGridPoints`` with at least ``n_segments`` segments of at most 1/n_segments."""
    options = CalcGridPointsOptions()
    span = q_of_s.end_time() - q_of_s.start_time()
    options.max_seg_length = span / n_segments
    options.min_points = n_segments + 1
    options.max_iter = 30
    return np.asarray(Toppra.CalcGridPoints(q_of_s, options)).reshape(-1)


def _toppra_timing(path: SplinePath, limits: JointLimits, tcp: PlantTcpModel,
                   options: TimingOptions) -> PathTrajectory | None:
    """TOPP-RA on a grid with TCP spacing ≤ ``options.grid_spacing_tcp`` [m] (and at least
    ``options.min_grid_segments`` segments); ``None`` if infeasible."""
    L_tcp = float(np.linalg.norm(np.diff(tcp.p_WT(path.samples), axis=0), axis=1).sum())
    n_seg = max(options.min_grid_segments, math.ceil(L_tcp / options.grid_spacing_tcp))
    grid = toppra_grid(path.q_of_s, n_seg)
    s_traj = toppra_trajectory(path.q_of_s, limits, tcp.plant, tcp.frame_T,
                               options.tcp_speed_target, grid)
    if s_traj is None:
        return None
    return PathTrajectory(path, PolynomialTrajectory(s_traj), "toppra", grid_points=len(grid))


def ruckig_path_timing(path: SplinePath, limits: JointLimits,
                       v_tcp_target: float) -> PathTrajectory:
    """A jerk-limited 1-DOF Ruckig profile of ``s`` along the spline, with limits of
    ``ṡ, s̈, s⃛`` from the path's derivative bounds (at the arc samples and the breaks),
    its TCP gain ``path.tcp_gain`` and the TCP target ``v_tcp_target`` [m/s]
    (conservative; :func:`time_path` then time-scales on the verified ratios)."""
    breaks = path.breaks
    d1, d2 = path.d1_max, path.d2_max  # (6,) max |q'(s)|, |q''(s)|
    dp = path.tcp_gain  # max ‖dp/ds‖ [m]
    eps = 1e-12
    sd_max = float(np.min(limits.velocity / np.maximum(d1, eps)))
    if dp > eps:
        sd_max = min(sd_max, v_tcp_target / dp)
    # Leave half of each joint's acceleration for the centripetal part q'' ṡ².
    sd_max = min(sd_max, float(np.min(np.sqrt(0.5 * limits.acceleration / np.maximum(d2, eps)))))
    sdd_max = float(np.min((limits.acceleration - d2 * sd_max ** 2) / np.maximum(d1, eps)))
    sddd_max = float(np.min(limits.jerk / np.maximum(d1, eps)))
    # s runs from breaks[0] = 0 (see spline_path) to breaks[-1].
    rt = ruckig_1dof(breaks[-1] - breaks[0], sd_max, sdd_max, sddd_max)
    return PathTrajectory(path, RuckigTrajectory(rt, limits), "ruckig")


def _scale_until_verified(traj: PathTrajectory, limits: JointLimits, tcp: TcpModel,
                          options: TimingOptions) -> tuple[PathTrajectory, VerifyReport]:
    """Verifies ``traj`` every ``options.verify_dt`` and slows it down (exact time scaling)
    until it passes, at most ``options.max_iterations`` times."""
    for _ in range(options.max_iterations):
        report = verify_trajectory(traj, limits, tcp, options.tcp_speed_max, options.verify_dt)
        if not report.finite:
            raise PlanningError("time_path: non-finite samples in the trajectory")
        if not report.within_position_limits:
            raise PlanningError("time_path: the spline through the samples leaves the joint "
                                "position limits")
        k = _slow_down_factor(report, options)
        if k == 1.0:
            break
        traj = traj.scaled(k)
    else:
        report = verify_trajectory(traj, limits, tcp, options.tcp_speed_max, options.verify_dt)
    if not report.ok:
        raise PlanningError(f"time_path: the timed path does not verify: {report}")
    return traj, report


def _slow_down_factor(report: VerifyReport, options: TimingOptions) -> float:
    """``k ≤ 1`` that brings the TCP speed back to the target and the joint velocity and
    acceleration ratios under 1 (velocities scale by k, accelerations by k²)."""
    k = 1.0
    if report.max_tcp_speed > options.tcp_speed_max:
        k = min(k, options.tcp_speed_target / report.max_tcp_speed)
    if report.max_joint_speed_ratio > 1.0:
        k = min(k, (1.0 - 1e-3) / report.max_joint_speed_ratio)
    if report.max_joint_accel_ratio > 1.0:
        k = min(k, math.sqrt((1.0 - 1e-3) / report.max_joint_accel_ratio))
    return k
