"""The arm kinematics object used by every stage and the shipped arm models.

Frames: B base, F flange. Units: m, rad; limits in rad, rad/s, rad/s², rad/s³.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.kinematics.common import DEG, TWO_PI, IKSolution, as_q, wrap_to_limits
from drake_masonry.kinematics.opw import (
    IRB4600_OPW,
    OPWParameters,
    opw_axes,
    opw_branch,
    opw_chain,
    opw_fk,
    opw_fk_batch,
    opw_ik,
)
from drake_masonry.kinematics.ur import (
    UR10E_DH,
    DHParameters,
    ur_axes,
    ur_branch,
    ur_fk,
    ur_fk_batch,
    ur_fk_jacobian,
    ur_ik,
)
from drake_masonry.spec.errors import InputError


@dataclass(frozen=True)
class ArmKinematics:
    """Kinematics and limits of one arm; ``q`` always in controller angles [rad], shape (6,).

    Limits are per joint, shape (6,): position ``lower``/``upper`` [rad], ``velocity_limits``
    [rad/s], ``acceleration_limits`` [rad/s²], ``jerk_limits`` [rad/s³].
    """

    name: str
    params: DHParameters | OPWParameters
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    jerk_limits: np.ndarray
    _is_ur: bool = field(default=False, repr=False)

    # -- kinematics --------------------------------------------------------------------------
    def fk(self, q) -> RigidTransform:
        """Flange pose ``X_BF``."""
        return ur_fk(q, self.params) if self._is_ur else opw_fk(q, self.params)

    def fk_batch(self, Q) -> np.ndarray:
        """Flange poses ``X_BF`` as (n, 4, 4) for ``Q`` (n, 6) [rad] (vectorised, same chain)."""
        return ur_fk_batch(Q, self.params) if self._is_ur else opw_fk_batch(Q, self.params)

    def fk_jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        """``(X_BF as 4×4, J 6×6)`` from one evaluation of the chain (for Newton steps)."""
        if self._is_ur:
            return ur_fk_jacobian(as_q(q), self.params)
        else:
            axes, points, p_BF = opw_axes(q, self.params)
            _, _, R_0e, _, u = opw_chain(q, self.params)
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R_0e, u
        J = np.empty((6, 6))
        J[:3] = axes.T
        J[3:] = np.cross(axes, p_BF - points).T
        return T, J

    def ik_raw(self, X_BF: RigidTransform, q_ref=None) -> list[IKSolution]:
        """Every analytic solution, angles in (-π, π], joint limits ignored."""
        if self._is_ur:
            return ur_ik(X_BF, self.params, q_ref)
        return opw_ik(X_BF, self.params, q_ref)

    def ik_all(self, X_BF: RigidTransform, q_ref=None) -> list[IKSolution]:
        """Every analytic solution within the joint limits, for flange pose ``X_BF``.

        Each angle is shifted by multiples of 2π to the representative inside the limits that
        is closest to ``q_ref`` (default: closest to 0); solutions that fit no representative are
        dropped. With ``q_ref`` the list is sorted by ``‖q − q_ref‖``.
        """
        out = []
        for sol in self.ik_raw(X_BF, q_ref):
            q = self.wrap_to_limits(sol.q, q_ref)
            if q is not None:
                out.append(IKSolution(q, sol.branch))
        if q_ref is not None:
            ref = as_q(q_ref)
            out.sort(key=lambda s: float(np.linalg.norm(s.q - ref)))
        return out

    def branch_of(self, q) -> str:
        """Branch label ``"<shoulder>/<elbow>/<wrist>"`` of configuration ``q``."""
        return ur_branch(q, self.params) if self._is_ur else opw_branch(q, self.params)

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian ``J`` (6, 6): ``[ω_BF_B; v_BFo_B] = J q̇`` ([rad/s; m/s] per rad/s)."""
        axes, points, p_BF = ur_axes(q, self.params) if self._is_ur else opw_axes(q, self.params)
        J = np.empty((6, 6))
        J[:3] = axes.T
        J[3:] = np.cross(axes, p_BF - points).T
        return J

    def manipulability(self, q) -> float:
        """Yoshikawa measure ``sqrt(det(J Jᵀ))`` of :meth:`jacobian` (0 at a singularity).

        Computed as the product of J's singular values (same value, accurate near 0). J mixes
        [rad/s] and [m/s] rows, so the value depends on the flange point, not just the pose.
        """
        return float(np.prod(np.linalg.svd(self.jacobian(q), compute_uv=False)))

    # -- workspace ---------------------------------------------------------------------------
    @property
    def p_B_shoulder(self) -> np.ndarray:
        """Point [m] (3,) on axis 1 at the height of axis 2 (independent of q1)."""
        p = self.params
        return np.array([0.0, 0.0, p.d[0] if self._is_ur else p.c1])

    @property
    def reach(self) -> float:
        """Bound [m] on the distance from :attr:`p_B_shoulder` to the flange origin (no limits).

        UR: ``sqrt((|a2| + |a3|)² + d4²) + sqrt(d5² + d6²)`` = 1.3640 m for the UR10e (triangle
        bound, attained within 0.1 mm). OPW: ``sqrt((a1 + c2 + sqrt(a2² + c3²) + c4)² + b²)``,
        attained with the arm stretched horizontally, 2.688 m for the IRB 4600 (ABB's 2.55 m
        is measured to the wrist centre, i.e. without c4).
        """
        p = self.params
        if self._is_ur:
            return float(math.hypot(abs(p.a[1]) + abs(p.a[2]), p.d[3])
                         + math.hypot(p.d[4], p.d[5]))
        return float(math.hypot(p.a1 + p.c2 + math.hypot(p.a2, p.c3) + p.c4, p.b))

    # -- limits ------------------------------------------------------------------------------
    def wrap_to_limits(self, q, q_ref=None) -> np.ndarray | None:
        """See :func:`wrap_to_limits` (with this arm's position limits)."""
        return wrap_to_limits(as_q(q), self.lower, self.upper, q_ref)

    def within_limits(self, q, tol: float = 0.0) -> bool:
        """True if ``lower − tol ≤ q ≤ upper + tol`` for every joint (``tol`` [rad])."""
        q = as_q(q)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    def joint_limit_margins(self, q) -> np.ndarray:
        """Per joint distance to the nearer position limit [rad], (6,); negative outside."""
        q = as_q(q)
        return np.minimum(q - self.lower, self.upper - q)

    def joint_limit_margin(self, q) -> float:
        """Smallest distance of any joint to its nearer position limit [rad]; negative outside."""
        return float(np.min(self.joint_limit_margins(q)))


def _limits(deg_values) -> np.ndarray:
    return np.asarray(deg_values, dtype=float) * DEG


def _make_ur10e() -> ArmKinematics:
    # Acceleration: UR publishes no per-joint figure; 4 rad/s² (base, shoulder) and 6 rad/s²
    # (elbow, wrists) are conservative planning defaults. Jerk: 10 × acceleration (default).
    acc = np.array([4.0, 4.0, 6.0, 6.0, 6.0, 6.0])
    upper = np.array([TWO_PI, TWO_PI, math.pi, TWO_PI, TWO_PI, TWO_PI])
    return ArmKinematics(
        name="ur10e", params=UR10E_DH, joint_names=tuple(f"joint_{i}" for i in range(1, 7)),
        lower=-upper, upper=upper,
        velocity_limits=_limits([120, 120, 180, 180, 180, 180]),
        acceleration_limits=acc, jerk_limits=10.0 * acc, _is_ur=True)


def _make_irb4600() -> ArmKinematics:
    # Acceleration: not published by ABB; 3 rad/s² (axes 1–3) and 6 rad/s² (wrist) as planning
    # defaults. Jerk: 10 × acceleration (default).
    acc = np.array([3.0, 3.0, 3.0, 6.0, 6.0, 6.0])
    return ArmKinematics(
        name="irb4600", params=IRB4600_OPW, joint_names=tuple(f"joint_{i}" for i in range(1, 7)),
        lower=_limits([-180, -90, -180, -400, -125, -400]),
        upper=_limits([180, 150, 75, 400, 120, 400]),
        velocity_limits=_limits([175, 175, 175, 250, 250, 360]),
        acceleration_limits=acc, jerk_limits=10.0 * acc)


ARMS = {"ur10e": _make_ur10e, "irb4600": _make_irb4600}


def arm_kinematics(name: str) -> ArmKinematics:
    """Kinematics of a shipped arm: ``"ur10e"`` or ``"irb4600"`` (same limits as the URDFs)."""
    try:
        return ARMS[name]()
    except KeyError:
        raise InputError(f"unknown arm {name!r}; known: {', '.join(sorted(ARMS))}") from None
