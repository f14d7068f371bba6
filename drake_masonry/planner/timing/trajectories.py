"""Trajectory types produced by the timing functions: joint position, velocity and
acceleration as functions of time.

Units: s, rad, rad/s, rad/s².
"""

from __future__ import annotations

import abc

import numpy as np
import ruckig
from pydrake.trajectories import PiecewisePolynomial

from drake_masonry.planner.timing.limits import NDOF, JointLimits
from drake_masonry.spec.errors import PlanningError


class JointTrajectory(abc.ABC):
    """A rest-to-rest joint trajectory on ``[0, duration]`` [s], constant outside.

    ``q(t)``, ``qd(t)``, ``qdd(t)`` take a scalar or ``(n,)`` times [s] and return ``(6,)`` or
    ``(n, 6)`` float [rad], [rad/s], [rad/s²].
    """

    duration: float = 0.0

    @abc.abstractmethod
    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, qdd)`` at sorted times ``t`` (n,) [s] within ``[0, duration]``."""

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, qdd)`` at times ``t`` [s] in one pass (shapes as for :meth:`q`)."""
        ta = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd = self._eval(np.clip(ta, 0.0, self.duration))
        outside = (ta < 0.0) | (ta > self.duration)  # at rest outside [0, duration]
        qd[outside] = 0.0
        qdd[outside] = 0.0
        if np.ndim(t) == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def _call(self, t, i):
        return self.evaluate(t)[i]

    def q(self, t):
        return self._call(t, 0)

    def qd(self, t):
        return self._call(t, 1)

    def qdd(self, t):
        return self._call(t, 2)

    def __call__(self, t):
        return self.q(t)


class StaticTrajectory(JointTrajectory):
    """Standing still at ``q`` for ``duration`` [s]."""

    def __init__(self, q: np.ndarray, duration: float):
        self.q_hold = np.asarray(q, dtype=float).reshape(NDOF)
        self.duration = float(duration)

    def _eval(self, t):
        z = np.zeros((len(t), NDOF))
        return np.tile(self.q_hold, (len(t), 1)), z, z.copy()


class RuckigTrajectory(JointTrajectory):
    """A Ruckig trajectory. ``q0`` / ``dq``: if given, the Ruckig trajectory is 1-DOF in the
    path parameter ``s ∈ [0, 1]`` and ``q = q0 + s · dq`` (exactly linear)."""

    def __init__(self, traj: ruckig.Trajectory, limits: JointLimits, q0=None, dq=None):
        self.traj = traj
        self.limits = limits  # the (possibly scaled) limits it was computed with
        self.duration = float(traj.duration)
        self.q0 = None if q0 is None else np.asarray(q0, float)
        self.dq = None if dq is None else np.asarray(dq, float)

    def _eval(self, t):
        pos, vel, acc = self._eval_profiles(t)
        if self.dq is None:
            return pos, vel, acc
        return self.q0 + pos * self.dq, vel * self.dq, acc * self.dq

    def _eval_profiles(self, t):
        """Evaluate the jerk-constant phases of each DOF's profile, vectorised over ``t``.

        Rest-to-rest profiles of one section have no brake pre-trajectory: seven phases of
        constant jerk ``j_k`` from the phase-start states ``(p_k, v_k, a_k)`` (Ruckig's own
        representation, identical to ``Trajectory.at_time``). Anything else falls back to
        calling ``at_time`` per sample.
        """
        n = self.traj.degrees_of_freedom
        profiles = self.traj.profiles
        if len(profiles) != 1 or any(pr.brake.duration > 0.0 for pr in profiles[0]):
            pos, vel, acc = (np.empty((len(t), n)) for _ in range(3))
            at = self.traj.at_time
            for i, ti in enumerate(t):
                pos[i], vel[i], acc[i] = at(float(ti))
            return pos, vel, acc
        if not hasattr(self, "_phase_tables"):
            tables = []
            for pr in profiles[0]:
                ts = np.concatenate(([0.0], np.cumsum(pr.t)))
                tables.append((ts, np.asarray(pr.j), np.asarray(pr.a[:7]),
                               np.asarray(pr.v[:7]), np.asarray(pr.p[:7]),
                               (pr.p[7], pr.v[7], pr.a[7])))
            self._phase_tables = tables
        pos, vel, acc = (np.empty((len(t), n)) for _ in range(3))
        if len(t) > 1 and t[0] <= t[-1] and bool((t[1:] >= t[:-1]).all()):
            # sorted samples (the verification grids): each phase is a contiguous run, so
            # the phase values are repeated instead of gathered
            for d, (ts, j, a, v, p, end) in enumerate(self._phase_tables):
                # phase k holds ts[k] ≤ t < ts[k+1] (k = 0..6; phase 0 also t < 0), then
                # t ≥ ts[7]: the end state
                bounds = np.searchsorted(t, ts[1:], side="left")  # (7,)
                counts = np.diff(np.concatenate(([0], bounds)))
                m = int(bounds[-1])  # samples before the end time
                tt = t[:m]
                dt = tt - np.repeat(ts[:7], counts)
                jk, ak = np.repeat(j, counts), np.repeat(a, counts)
                vk, pk = np.repeat(v, counts), np.repeat(p, counts)
                pos[:m, d] = pk + dt * (vk + dt * (ak / 2 + dt * jk / 6))
                vel[:m, d] = vk + dt * (ak + dt * jk / 2)
                acc[:m, d] = ak + dt * jk
                pos[m:, d], vel[m:, d], acc[m:, d] = end
            return pos, vel, acc
        for d, (ts, j, a, v, p, end) in enumerate(self._phase_tables):
            k = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, 6)
            dt = t - ts[k]
            jk, ak, vk, pk = j[k], a[k], v[k], p[k]
            pos[:, d] = pk + dt * (vk + dt * (ak / 2 + dt * jk / 6))
            vel[:, d] = vk + dt * (ak + dt * jk / 2)
            acc[:, d] = ak + dt * jk
            done = t >= ts[-1]
            pos[done, d], vel[done, d], acc[done, d] = end
        return pos, vel, acc


class PathTrajectory(JointTrajectory):
    """A geometric path ``q(s)`` (a Drake trajectory over ``s``) timed by ``s(t)``.

    ``s_of_t``: a Drake ``PiecewisePolynomial`` of ``s`` over ``t`` (TOPP-RA's result), or
    a 1-DOF :class:`RuckigTrajectory` of ``s`` starting at the path's start (0).
    """

    def __init__(self, path, s_of_t, duration: float):
        self.path = path
        self.dpath = path.MakeDerivative(1)
        self.ddpath = path.MakeDerivative(2)
        self.s_of_t = s_of_t
        self.duration = float(duration)
        self.s0, self.s1 = path.start_time(), path.end_time()
        if isinstance(s_of_t, PiecewisePolynomial):
            self._ds, self._dds = s_of_t.MakeDerivative(1), s_of_t.MakeDerivative(2)

    def _s(self, t):
        if isinstance(self.s_of_t, PiecewisePolynomial):
            t0 = self.s_of_t.start_time()
            s = self.s_of_t.vector_values(t + t0)[0]
            sd = self._ds.vector_values(t + t0)[0]
            sdd = self._dds.vector_values(t + t0)[0]
        else:
            s, sd, sdd = (a[:, 0] for a in self.s_of_t._eval(t))
        return np.clip(s, self.s0, self.s1), sd, sdd

    def _eval(self, t):
        s, sd, sdd = self._s(t)
        q = self.path.vector_values(s).T
        dq = self.dpath.vector_values(s).T
        ddq = self.ddpath.vector_values(s).T
        return q, dq * sd[:, None], ddq * (sd ** 2)[:, None] + dq * sdd[:, None]


class TimeScaledTrajectory(JointTrajectory):
    """``q(t) = base.q(k t)`` with ``0 < k``: velocities ·k, accelerations ·k², duration /k."""

    def __init__(self, base: JointTrajectory, k: float):
        if isinstance(base, TimeScaledTrajectory):
            base, k = base.base, base.k * k
        self.base, self.k = base, float(k)
        self.duration = base.duration / self.k
        for name in ("path_deviation_q", "path_deviation_tcp", "grid_points"):
            if hasattr(base, name):
                setattr(self, name, getattr(base, name))

    def _eval(self, t):
        q, qd, qdd = self.base._eval(np.clip(t * self.k, 0.0, self.base.duration))
        return q, qd * self.k, qdd * self.k ** 2


def ruckig_1dof(distance: float, v: float, a: float, j: float) -> ruckig.Trajectory:
    """Rest-to-rest 1-DOF profile from 0 to ``distance`` with limits v, a, j."""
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
