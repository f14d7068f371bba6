"""Dense verification of timed motions: joint limits, TCP speed, no NaN, sampled every
``dt`` (1 ms by default); and the :class:`~drake_masonry.plan.Timing` record of a verified one.

Frames: W world, T TCP. Units: s, rad, m, m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_masonry.plan import Timing
from drake_masonry.planner.timing.limits import (
    RATIO_TOL,
    TCP_SPEED_CAP,
    JointLimits,
    TcpModel,
    as_tcp_model,
    check_q,
)
from drake_masonry.planner.timing.options import TimingOptions
from drake_masonry.planner.timing.trajectories import (
    JointTrajectory,
    PolynomialTrajectory,
    StaticTrajectory,
)
from drake_masonry.spec.errors import InputError


@dataclass(frozen=True)
class VerifyReport:
    """Outcome of sampling a timed motion every ``dt`` (see :func:`verify`)."""

    max_tcp_speed: float  # [m/s] max ‖v_WT‖ over the samples (central differences)
    max_joint_speed_ratio: float  # max_i,t |qd_i| / velocity_i
    max_joint_accel_ratio: float  # max_i,t |qdd_i| / acceleration_i
    within_position_limits: bool
    finite: bool
    n_samples: int = 0
    v_tcp_max: float = math.inf  # [m/s] the cap checked against
    speed_error_bound: float = 0.0  # [m/s] estimated bound of the finite-difference error

    @property
    def ok(self) -> bool:
        """Finite, within the position limits, ‖v_WT‖ ≤ ``v_tcp_max`` and joint velocity and
        acceleration ratios ≤ 1 (+ ``RATIO_TOL`` rounding slack)."""
        return bool(self.finite and self.within_position_limits
                    and self.max_tcp_speed <= self.v_tcp_max
                    and self.max_joint_speed_ratio <= 1.0 + RATIO_TOL
                    and self.max_joint_accel_ratio <= 1.0 + RATIO_TOL)


def sample_times(duration: float, dt: float) -> np.ndarray:
    """``(n,)`` uniform times [s] from 0 to ``duration`` inclusive with step ≤ ``dt`` [s]."""
    n = _intervals(duration, dt)
    if n == 0:
        return np.zeros(1)
    t = np.arange(n + 1, dtype=float) * (duration / n)  # = np.linspace(0, duration, n + 1)
    t[-1] = duration
    return t


def _intervals(duration: float, dt: float) -> int:
    """The number of steps of :func:`sample_times` (0 for a zero duration)."""
    return 0 if duration <= 0.0 else max(1, math.ceil(duration / dt - 1e-9))


def _storage_times(duration: float, dt: float) -> np.ndarray:
    """Times every ``dt`` [s] from 0, plus the exact end point."""
    if duration <= 0.0:
        return np.zeros(1)
    t = np.arange(0.0, duration, dt)
    if duration - t[-1] < 1e-9:
        t = t[:-1]
    return np.append(t, duration)


def stored_trajectory(timing: Timing) -> JointTrajectory:
    """``timing.trajectory`` if present, else one from the stored samples only (as after a
    JSON round trip): a cubic Hermite through ``(t, q, qd)``."""
    if timing.trajectory is not None:
        return timing.trajectory
    if len(timing.t) < 2:
        return StaticTrajectory(timing.q[0], timing.duration)
    return PolynomialTrajectory(PiecewisePolynomial.CubicHermite(
        np.asarray(timing.t), np.asarray(timing.q).T, np.asarray(timing.qd).T))


@dataclass(frozen=True)
class Samples:
    """A trajectory sampled for verification (:func:`sample_trajectory`): uniform times ``t``
    with step ``h`` and the motion at rest one step beyond each end.

    ``x`` holds the states at ``t`` and one column more at each end, evaluated at ``t[0]``
    and ``t[-1]``: the positions there are those at rest beyond the ends (for the central
    differences); the rates there repeat those of the end samples, so they change no
    extreme of the rates at ``t``."""

    t: np.ndarray  # (n,) [s] 0 … duration
    h: float  # [s] the step
    x: np.ndarray  # (3, 6, n + 2) q [rad], qd [rad/s], qdd [rad/s²] at t[0], t, t[-1]

    @property
    def q(self) -> np.ndarray:
        """``(n + 2, 6)`` [rad] at −h, t, t[-1] + h."""
        return self.x[0].T


def sample_trajectory(traj: JointTrajectory, dt: float) -> Samples:
    """``traj`` sampled every ``dt`` [s] or less (:func:`sample_times`) for
    :func:`verify_trajectory`."""
    t = sample_times(traj.duration, dt)
    h = t[1] - t[0] if len(t) > 1 else dt
    return Samples(t, float(h), traj.states(np.concatenate((t[:1], t, t[-1:]))))


def verify_trajectory(traj: JointTrajectory, limits: JointLimits, tcp: TcpModel,
                      v_tcp_max: float, dt: float, samples: Samples | None = None
                      ) -> VerifyReport:
    """Samples ``traj`` every ``dt`` [s] and reports against ``limits`` and the cap
    ``v_tcp_max`` [m/s] (see :func:`verify`): the TCP speed from central differences of
    ``tcp.p_WT`` at every sample, the joint rates and position limits at every sample.

    ``samples``: ``sample_trajectory(traj, dt)`` if the caller already took them (the joint
    moves' line check does, at 1 ms), so they are not evaluated twice; samples on any other
    grid than this duration's at ``dt`` are not used (``traj`` is sampled instead)."""
    if samples is None or not (len(samples.t) == _intervals(traj.duration, dt) + 1
                               and samples.t[-1] == traj.duration):
        samples = sample_trajectory(traj, dt)
    h, n = samples.h, len(samples.t)
    # Per-joint extremes of q, qd, qdd (a NaN or inf anywhere shows in them): finiteness,
    # position limits and the peak rates from 6 values each instead of every sample.
    lo, hi = samples.x.min(axis=2), samples.x.max(axis=2)  # (3, 6) each
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return VerifyReport(math.nan, math.nan, math.nan, False, False, n, v_tcp_max, math.nan)
    qd_abs, qdd_abs = np.maximum(hi[1:], -lo[1:])  # (6,) max |qd|, max |qdd|
    p = tcp.p_WT(samples.q)
    finite = bool(np.isfinite(p).all())
    speed, jerk = _peak_speed_and_jerk(p, h)
    return VerifyReport(
        max_tcp_speed=speed,
        max_joint_speed_ratio=float((qd_abs / limits.velocity).max()),
        max_joint_accel_ratio=float((qdd_abs / limits.acceleration).max()),
        within_position_limits=_within(lo[0], hi[0], limits), finite=finite, n_samples=n,
        v_tcp_max=v_tcp_max,
        speed_error_bound=float(h ** 2 / 6.0 * jerk))


def _within(q_lo: np.ndarray, q_hi: np.ndarray, limits: JointLimits) -> bool:
    """Whether the per-joint extremes ``q_lo``, ``q_hi`` ``(6,)`` [rad] lie within the
    position limits (1e-9 rad rounding slack)."""
    tol = 1e-9  # [rad]
    return (all(q >= b - tol for q, b in zip(q_lo.tolist(), limits.lower.tolist(), strict=True))
            and all(q <= b + tol for q, b in zip(q_hi.tolist(), limits.upper.tolist(),
                                                 strict=True)))


def _peak_speed_and_jerk(p: np.ndarray, h: float) -> tuple[float, float]:
    """``(max ‖v‖ [m/s], max ‖Δ³p‖ / h³ [m/s³])`` of TCP positions ``p`` ``(n + 2, 3)`` [m]
    sampled every ``h`` [s]: the central differences at the ``n`` inner samples, the third
    differences for the bound of their error.

    Each max ‖x‖ is the root of the largest squared norm ``(x0² + x1²) + x2²``: the same
    float as the largest ``np.linalg.norm(x, axis=1)``, one root."""
    x = np.ascontiguousarray(p.T)  # (3, n + 2): one contiguous row per coordinate
    v = x[:, 2:] - x[:, :-2]
    v /= 2.0 * h  # (3, n) [m/s] central differences at t
    v *= v
    v[0] += v[1]
    v[0] += v[2]
    speed = float(np.sqrt(v[0].max()))
    if x.shape[1] < 4:
        return speed, 0.0
    d = np.diff(x, n=3, axis=1)
    d *= d
    d[0] += d[1]
    d[0] += d[2]
    return speed, float(np.sqrt(d[0].max())) / h ** 3


def verify(timing: Timing, limits: JointLimits, tcp, v_tcp_max: float = TCP_SPEED_CAP,
           dt: float = 1e-3) -> VerifyReport:
    """Samples ``timing`` every ``dt`` [s] (uniform, both end points included) and reports the
    max TCP speed ‖v_WT‖ [m/s] (central differences of ``tcp.p_WT``; the motion is at rest
    before 0 and after the end), the max joint velocity/acceleration ratios (from the
    trajectory's derivatives), whether the positions stay within ``limits`` and whether
    everything is finite. ``v_tcp_max`` [m/s] is the cap that ``VerifyReport.ok`` checks.

    Uses ``timing.trajectory`` if present, else a cubic Hermite through the stored
    ``(t, q, qd)`` samples (:func:`stored_trajectory`). ``tcp``: a :class:`TcpModel` or a
    callable ``(n, 6) -> (n, 3)`` [m].
    """
    return verify_trajectory(stored_trajectory(timing), limits, as_tcp_model(tcp), v_tcp_max,
                             dt)


def make_timing(traj: JointTrajectory, report: VerifyReport, options: TimingOptions
                ) -> Timing:
    """The :class:`Timing` of a verified trajectory: its samples every ``options.store_dt``
    (plus the exact end point) and the verified figures of ``report``."""
    t = _storage_times(traj.duration, options.store_dt)
    q, qd, _ = traj.evaluate(t)
    return Timing(method=traj.method, duration=float(traj.duration), t=t, q=q, qd=qd,
                  max_tcp_speed=report.max_tcp_speed,
                  max_joint_speed_ratio=report.max_joint_speed_ratio,
                  verify_dt=options.verify_dt, trajectory=traj)


def static_timing(q: np.ndarray, duration: float, options: TimingOptions | None = None
                  ) -> Timing:
    """A hold at ``q`` ``(6,)`` [rad] for ``duration`` [s] (grip, wait): TCP speed 0.

    ``options``: its ``store_dt`` [s] is the period of the stored samples; its ``verify_dt``
    [s] is only recorded."""
    options = options or TimingOptions()
    q = check_q(q, "q")
    if not (np.isfinite(duration) and duration >= 0.0):
        raise InputError(f"static_timing: duration must be finite and >= 0, got {duration}")
    traj = StaticTrajectory(q, duration)
    t = _storage_times(duration, options.store_dt)
    return Timing("static", float(duration), t, traj.q(t), traj.qd(t), 0.0, 0.0,
                  options.verify_dt, traj)
