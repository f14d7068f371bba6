"""Trajectory types produced by the timing functions: joint position, velocity and
acceleration as functions of time, each type with the fields it carries declared.

Units: s, rad, rad/s, rad/s²; path parameters ``s`` are dimensionless.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np
import ruckig
from pydrake.trajectories import PiecewisePolynomial

from drake_masonry.planner.timing.limits import NDOF, JointLimits
from drake_masonry.planner.timing.path import SplinePath
from drake_masonry.spec.errors import PlanningError


class JointTrajectory(abc.ABC):
    """A rest-to-rest joint trajectory on ``[0, duration]`` [s], constant outside.

    ``q(t)``, ``qd(t)``, ``qdd(t)`` take a scalar or ``(n,)`` times [s] and return ``(6,)`` or
    ``(n, 6)`` float [rad], [rad/s], [rad/s²] (``(m,)`` / ``(n, m)`` for an m-row profile).
    """

    duration: float  # [s]
    method: str  # the timing that produced it, as in Timing.method

    @abc.abstractmethod
    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, qdd)`` at times ``t`` (n,) [s] within ``[0, duration]`` (any order)."""

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, qdd)`` at times ``t`` [s] in one pass (shapes as for :meth:`q`)."""
        ta = np.atleast_1d(np.asarray(t, dtype=float))
        if ta.min() >= 0.0 and ta.max() <= self.duration:  # (False with a NaN)
            q, qd, qdd = self._eval(ta)
        else:
            q, qd, qdd = self._eval(np.clip(ta, 0.0, self.duration))
            # at rest outside [0, duration]
            outside = np.flatnonzero((ta < 0.0) | (ta > self.duration))
            qd[outside] = 0.0
            qdd[outside] = 0.0
        if np.ndim(t) == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def states(self, t: np.ndarray) -> np.ndarray:
        """``(3, m, n)``: positions, velocities and accelerations, one row per DOF, at times
        ``t`` ``(n,)`` [s] within ``[0, duration]`` (not clipped: the verification's grids),
        in one array (types that evaluate into one override this)."""
        return np.stack([x.T for x in self._eval(t)])

    def _eval_q(self, t: np.ndarray) -> np.ndarray:
        """Positions only at times ``t`` (n,) [s] within ``[0, duration]`` (types that
        can skip the derivatives override this)."""
        return self._eval(t)[0]

    def q(self, t):
        """Positions [rad] at ``t`` [s]."""
        q = self._eval_q(np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration))
        return q[0] if np.ndim(t) == 0 else q

    def qd(self, t):
        """Velocities [rad/s] at ``t`` [s]."""
        return self.evaluate(t)[1]

    def qdd(self, t):
        """Accelerations [rad/s²] at ``t`` [s]."""
        return self.evaluate(t)[2]

    def __call__(self, t):
        return self.q(t)


class StaticTrajectory(JointTrajectory):
    """Standing still at ``q_hold`` ``(6,)`` [rad] for ``duration`` [s]."""

    method = "static"
    q_hold: np.ndarray  # (6,) [rad]

    def __init__(self, q: np.ndarray, duration: float):
        self.q_hold = np.asarray(q, dtype=float).reshape(NDOF)
        self.duration = float(duration)

    def _eval(self, t):
        z = np.zeros((len(t), NDOF))
        return np.tile(self.q_hold, (len(t), 1)), z, z.copy()


class PolynomialTrajectory(JointTrajectory):
    """A Drake ``PiecewisePolynomial`` ``pp`` (m rows) shifted to start at ``t = 0``: TOPP-RA's
    ``s(t)``, or a cubic Hermite through stored samples ``(t, q, qd)``."""

    method = "polynomial"
    pp: PiecewisePolynomial  # over [pp.start_time(), pp.end_time()] [s]

    def __init__(self, pp: PiecewisePolynomial):
        self.pp = pp
        self._d1, self._d2 = pp.MakeDerivative(1), pp.MakeDerivative(2)
        self._t0 = pp.start_time()
        self.duration = float(pp.end_time() - pp.start_time())

    def _eval(self, t):
        tt = t + self._t0
        return (self.pp.vector_values(tt).T, self._d1.vector_values(tt).T,
                self._d2.vector_values(tt).T)


@dataclass(frozen=True)
class _Phases:
    """The seven phases of constant jerk of every DOF (Ruckig's representation of a
    rest-to-rest profile without brake pre-trajectory): phase k of DOF d starts at
    ``ts[d, k]`` [s] in the state ``(p, v, a) = coef[(3, 2, 1), d, k]`` with jerk
    ``coef[0, d, k]``; ``end[:, d]`` is the state ``(p, v, a)`` from ``ts[d, 7]`` on."""

    ts: np.ndarray  # (m, 8) [s]
    coef: np.ndarray  # (4, m, 7) per phase: j, a, v, p
    end: np.ndarray  # (3, m) (p, v, a) at the end
    shared: bool  # every DOF has the same phase times (phase synchronisation): one lookup


def _phase_tables(traj: ruckig.Trajectory) -> _Phases | None:
    """The phases of every DOF, or ``None`` if the trajectory is not one section of
    seven-phase profiles without brake (then it is evaluated by ``at_time``)."""
    profiles = traj.profiles
    if len(profiles) != 1 or any(pr.brake.duration > 0.0 for pr in profiles[0]):
        return None
    # per DOF: t (7 durations), j (7), a, v, p (8 each: the phase starts and the end)
    rows = np.array([pr.t + pr.j + pr.a + pr.v + pr.p for pr in profiles[0]])  # (m, 38)
    ts = np.zeros((len(rows), 8))
    np.cumsum(rows[:, :7], axis=1, out=ts[:, 1:])
    j, a, v, p = rows[:, 7:14], rows[:, 14:22], rows[:, 22:30], rows[:, 30:38]
    coef = np.stack((j, a[:, :7], v[:, :7], p[:, :7]))
    return _Phases(ts, coef, np.stack((p[:, 7], v[:, 7], a[:, 7])), bool((ts == ts[0]).all()))


def _eval_phases(ph: _Phases, t: np.ndarray, derivatives: bool = True) -> np.ndarray:
    """``(pos, vel, acc)`` stacked ``(3, m, n)`` at times ``t`` ``(n,)`` [s] in any order
    (``(1, m, n)`` positions only if not ``derivatives``). Out-of-order samples are sorted
    first (the verification grids already are), so each phase is a contiguous run of
    samples; DOFs that share the phase times are evaluated together, one row per DOF."""
    order = None
    if len(t) > 1 and not (t[1:] >= t[:-1]).all():
        order = np.argsort(t, kind="stable")
        t = t[order]
    m = len(ph.ts)
    out = np.empty((3 if derivatives else 1, m, len(t)))
    for rows in [slice(None)] if ph.shared else [slice(d, d + 1) for d in range(m)]:
        _eval_phases_sorted(ph, rows, t, out)
    if order is not None:
        unsorted = np.empty_like(out)
        unsorted[:, :, order] = out
        out = unsorted
    return out


def _eval_phases_sorted(ph: _Phases, rows: slice, t: np.ndarray, out: np.ndarray) -> None:
    """Writes DOFs ``rows`` (sharing the phase times) of ``out`` ``(k, m, n)`` at sorted ``t``:
    the phase values repeated over each phase's run of samples (one repeat), the cubic in
    place in ``out``."""
    ts = ph.ts[rows][0]
    # phase k holds ts[k] ≤ t < ts[k+1] (k = 0..6; phase 0 also t < 0), then t ≥ ts[7]: the end
    bounds = t.searchsorted(ts[1:])  # (7,)
    m = int(bounds[-1])  # samples before the end time
    counts = bounds.copy()
    counts[1:] -= bounds[:-1]
    dt = t[:m] - ts[:7].repeat(counts)
    djk, ak, vk, pk = ph.coef[:, rows].repeat(counts, axis=2)  # each sample's phase values
    djk *= dt  # dt j
    # pos = p + dt (v + dt (a/2 + dt j/6)); vel = v + dt (a + dt j/2); acc = a + dt j
    pos = np.divide(djk, 6, out=out[0][rows, :m])
    pos += ak / 2
    pos *= dt
    pos += vk
    pos *= dt
    pos += pk
    if len(out) == 3:
        vel = np.divide(djk, 2, out=out[1][rows, :m])
        vel += ak
        vel *= dt
        vel += vk
        np.add(ak, djk, out=out[2][rows, :m])
    for x, e in zip(out, ph.end, strict=False):  # out: (pos,) or (pos, vel, acc)
        x[rows, m:] = e[rows, None]


class RuckigTrajectory(JointTrajectory):
    """A Ruckig trajectory of ``traj.degrees_of_freedom`` DOF, as Ruckig computed it (a 6-DOF
    phase-synchronised joint move, or a 1-DOF profile of a path parameter).

    Evaluated vectorised from the jerk-constant phases of each DOF's profile (equal to
    ``Trajectory.at_time`` to rounding); anything but one section of brake-free profiles
    falls back to ``at_time`` per sample.
    """

    method = "ruckig"
    traj: ruckig.Trajectory
    limits: JointLimits  # the (possibly scaled) limits it was computed with

    def __init__(self, traj: ruckig.Trajectory, limits: JointLimits):
        self.traj = traj
        self.limits = limits
        self.duration = float(traj.duration)
        self._phases = _phase_tables(traj)

    def states(self, t):
        if self._phases is not None:
            return _eval_phases(self._phases, t)
        return super().states(t)

    def _eval(self, t):
        if self._phases is not None:
            return tuple(x.T for x in _eval_phases(self._phases, t))
        n = self.traj.degrees_of_freedom
        out = tuple(np.empty((len(t), n)) for _ in range(3))
        at = self.traj.at_time
        for i, ti in enumerate(t):
            out[0][i], out[1][i], out[2][i] = at(float(ti))
        return out

    def _eval_q(self, t):
        if self._phases is not None:
            return _eval_phases(self._phases, t, derivatives=False)[0].T
        return self._eval(t)[0]


class JointLineTrajectory(JointTrajectory):
    """``q = q0 + s(t) · dq``: exactly on the joint-space line, timed by a 1-DOF Ruckig
    profile ``s(t)`` from 0 to 1 (used where phase synchronisation cannot keep the line)."""

    method = "ruckig"
    s_of_t: RuckigTrajectory  # 1-DOF, s from 0 to 1 [-]
    q0: np.ndarray  # (6,) [rad]
    dq: np.ndarray  # (6,) [rad] q1 − q0

    def __init__(self, s_of_t: RuckigTrajectory, q0: np.ndarray, dq: np.ndarray):
        self.s_of_t = s_of_t
        self.q0 = np.asarray(q0, float)
        self.dq = np.asarray(dq, float)
        self.duration = s_of_t.duration

    def _eval(self, t):
        pos, vel, acc = self.s_of_t._eval(t)
        return self.q0 + pos * self.dq, vel * self.dq, acc * self.dq

    def _eval_q(self, t):
        return self.q0 + self.s_of_t._eval_q(t) * self.dq


class PathTrajectory(JointTrajectory):
    """A geometric path ``q(s)`` timed by ``s(t)`` and run ``time_scale`` times as fast:
    ``q(t) = path.q_of_s(s(time_scale · t))``, evaluated from the segment coefficients
    ``path.cubic`` (the derivatives too: ``qd = q'(s) ṡ``, ``qdd = q''(s) ṡ² + q'(s) s̈``).

    ``s_of_t``: TOPP-RA's ``s(t)`` (a :class:`PolynomialTrajectory`) or a 1-DOF
    :class:`RuckigTrajectory` of ``s`` from the path's start (0).
    """

    path: SplinePath
    s_of_t: PolynomialTrajectory | RuckigTrajectory
    method: str  # "toppra" | "ruckig": what computed s(t)
    grid_points: int  # [-] TOPP-RA grid points (0 for a Ruckig s(t))
    time_scale: float  # [-] k > 0: velocities ·k, accelerations ·k², duration / k

    def __init__(self, path: SplinePath, s_of_t, method: str, grid_points: int = 0,
                 time_scale: float = 1.0):
        self.path, self.s_of_t, self.method = path, s_of_t, method
        self.grid_points, self.time_scale = int(grid_points), float(time_scale)
        self.duration = s_of_t.duration / self.time_scale
        self._s_range = (path.breaks[0], path.breaks[-1])

    def scaled(self, k: float) -> PathTrajectory:
        """The same path run ``k`` times as fast (``k > 0``; exact, keeps the path)."""
        return PathTrajectory(self.path, self.s_of_t, self.method, self.grid_points,
                              self.time_scale * k)

    def _s(self, t: np.ndarray, derivatives: bool = True) -> tuple:
        """``s(k t)`` clipped to the path (and ``ṡ``, ``s̈`` of ``s_of_t``) at ``t`` (n,)."""
        k = self.time_scale
        tb = t if k == 1.0 else _clip(t * k, 0.0, self.s_of_t.duration)
        if derivatives:
            s, sd, sdd = self.s_of_t.states(tb)[:, 0]
            return _clip(s, *self._s_range), sd, sdd
        return (_clip(self.s_of_t._eval_q(tb)[:, 0], *self._s_range),)

    def states(self, t):
        s, sd, sdd = self._s(t)
        x = self.path.cubic.derivatives_by_row(s)  # (3, 6, n): q, q', q''
        k = self.time_scale
        if k != 1.0:
            sd, sdd = sd * k, sdd * k ** 2
        x[2] *= sd ** 2  # q'' ṡ² + q' s̈
        x[2] += x[1] * sdd
        x[1] *= sd
        return x

    def _eval(self, t):
        return tuple(x.T for x in self.states(t))

    def _eval_q(self, t):
        return self.path.cubic.positions(self._s(t, derivatives=False)[0])


def _clip(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``np.clip(x, lo, hi)`` (``lo ≤ hi``; NaN stays NaN) in place in a new array, without
    numpy's Python layers around the clip."""
    x = np.maximum(x, lo)
    return np.minimum(x, hi, out=x)


def ruckig_1dof(distance: float, v: float, a: float, j: float) -> ruckig.Trajectory:
    """Rest-to-rest 1-DOF profile from 0 to ``distance`` with limits v, a, j (units of the
    coordinate per s, s², s³)."""
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [float(distance)]
    inp.current_velocity = inp.current_acceleration = [0.0]
    inp.target_velocity = inp.target_acceleration = [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    traj = ruckig.Trajectory(1)
    try:
        result = ruckig.Ruckig(1).calculate(inp, traj)
    except ruckig.RuckigError as e:
        raise PlanningError(f"Ruckig failed on a 1-DOF profile: {e}") from e
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise PlanningError(f"Ruckig failed on a 1-DOF profile: {result}")
    return traj
