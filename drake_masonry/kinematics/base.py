"""What every solver family provides: :class:`ArmKinematics` (FK, every IK branch, Jacobian,
branch labels, limits), implemented by :class:`~drake_masonry.kinematics.ur.URKinematics` and
:class:`~drake_masonry.kinematics.opw.OPWKinematics`.

Frames: B base (the controller's base frame), F flange. Units: m, rad; limits in rad, rad/s,
rad/s², rad/s³.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.kinematics.common import (
    BRANCHES,
    IKBatch,
    IKSolution,
    as_poses,
    as_q,
    jacobian,
    reference_angles,
    to_matrix4,
    wrap_to_limits,
    wrap_to_limits_batch,
)


@dataclass(frozen=True)
class ArmKinematics(ABC):
    """Kinematics and limits of one 6-axis arm; ``q`` always in controller angles [rad], (6,).

    Limits are per joint, shape (6,): position ``lower``/``upper`` [rad], ``velocity_limits``
    [rad/s], ``acceleration_limits`` [rad/s²], ``jerk_limits`` [rad/s³]. ``joint_names`` are the
    URDF joint names (``joint_1`` … ``joint_6``). A family implements the chain
    (:meth:`fk_matrix`, :meth:`flange_rows`, :meth:`fk_points`, :meth:`joint_frames`), the batched inverse
    (:meth:`ik_batch`) and :meth:`branch_codes`; everything else is shared.
    """

    name: str
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray
    jerk_limits: np.ndarray

    # -- the family's chain and inverse ------------------------------------------------------
    @abstractmethod
    def flange_rows(self, Q) -> tuple[tuple, tuple]:
        """Flange poses for ``Q`` (n, 6) [rad] as ``(R_BF, p_BF)``: rotation rows (3 tuples of
        3 (n,) arrays) and origin (3 (n,) arrays [m]), the chain's own output (no (n, 4, 4)
        array is assembled)."""

    @abstractmethod
    def fk_points(self, Q, p_FQ) -> np.ndarray:
        """Positions ``p_BQ`` (n, 3) [m] of the point ``p_FQ`` (3,) [m] fixed in F, for ``Q``
        (n, 6) [rad]: the chain folded onto the one point (no flange rotation is formed)."""

    @abstractmethod
    def fk_matrix(self, q) -> np.ndarray:
        """Flange pose ``X_BF`` as a 4×4 matrix at ``q`` [rad], (6,)."""

    @abstractmethod
    def joint_frames(self, q) -> tuple[np.ndarray, list, list]:
        """``(X_BF as 4×4, axes, points)`` from one pass of the chain: per joint its unit axis
        (signed like q) and a point on it [m], six 3-tuples each, in B."""

    #: poses solved at once by :meth:`ik_batch` (a larger batch is solved in parts of this
    #: many: the same solutions, with temporaries that stay in the cache — 300,000 OPW poses
    #: in one batch took 6.3 CPU s, in parts of 20,000 0.64 s)
    IK_CHUNK = 16384

    def ik_batch(self, X_BF, q_ref=None) -> IKBatch:
        """Every analytic solution of each flange pose ``X_BF`` ((n, 4, 4), a RigidTransform
        or a list of them), joint limits ignored, in eight fixed branch slots.

        At the wrist singularity the free angle is taken from ``q_ref`` ((6,) or (n, 6) [rad];
        default 0). Branch codes come from the construction, not from an FK of each solution.
        Solved in parts of :attr:`IK_CHUNK` poses (each pose's solutions are its own).
        """
        T = as_poses(X_BF)
        n, step = len(T), self.IK_CHUNK
        if n <= step:
            return self._ik_batch(T, q_ref)
        ref = reference_angles(q_ref, n)
        parts = [self._ik_batch(T[a:a + step], None if ref is None else ref[a:a + step])
                 for a in range(0, n, step)]
        return IKBatch(*(np.concatenate([getattr(p, f) for p in parts])
                         for f in ("q", "valid", "branch")))

    @abstractmethod
    def _ik_batch(self, T: np.ndarray, q_ref=None) -> IKBatch:
        """:meth:`ik_batch` of the poses ``T`` (n, 4, 4) in one batch."""

    @abstractmethod
    def branch_codes(self, Q) -> np.ndarray:
        """Branch codes (index into :data:`~drake_masonry.kinematics.common.BRANCHES`) of
        configurations ``Q`` (..., 6) [rad], in closed form."""

    @property
    @abstractmethod
    def p_B_shoulder(self) -> np.ndarray:
        """Point [m] (3,) on axis 1 at the height of axis 2 (independent of q1)."""

    @property
    @abstractmethod
    def reach(self) -> float:
        """Bound [m] on the distance from :attr:`p_B_shoulder` to the flange origin (no limits)."""

    # -- shared ------------------------------------------------------------------------------
    def fk_batch(self, Q) -> np.ndarray:
        """Flange poses ``X_BF`` as (n, 4, 4) for ``Q`` (n, 6) [rad]."""
        return to_matrix4(*self.flange_rows(Q))

    def fk(self, q) -> RigidTransform:
        """Flange pose ``X_BF`` at ``q`` [rad], (6,)."""
        T = self.fk_matrix(q)
        return RigidTransform(RotationMatrix(T[:3, :3]), T[:3, 3])

    def fk_jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        """``(X_BF as 4×4, J 6×6)`` from one pass of the chain (for Newton steps)."""
        T, axes, points = self.joint_frames(q)
        return T, jacobian(axes, points, (T[0, 3], T[1, 3], T[2, 3]))

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian ``J`` (6, 6): ``[ω_BF_B; v_BFo_B] = J q̇`` ([rad/s; m/s] per rad/s)."""
        return self.fk_jacobian(q)[1]

    def manipulability(self, q) -> float:
        """Yoshikawa measure ``sqrt(det(J Jᵀ))`` of :meth:`jacobian` (0 at a singularity).

        Computed as the product of J's singular values (same value, accurate near 0). J mixes
        [rad/s] and [m/s] rows, so the value depends on the flange point, not just the pose.
        """
        return float(np.prod(np.linalg.svd(self.jacobian(q), compute_uv=False)))

    def ik_raw(self, X_BF: RigidTransform, q_ref=None) -> list[IKSolution]:
        """Every analytic solution (up to 8, one per branch), angles in (-π, π], limits ignored.

        An unreachable pose gives an empty list. At the wrist singularity the free angle comes
        from ``q_ref`` (default 0).
        """
        ref = None if q_ref is None else as_q(q_ref)
        return self.ik_batch(as_poses(X_BF), ref).solutions(0)

    def ik_all(self, X_BF: RigidTransform, q_ref=None) -> list[IKSolution]:
        """Every analytic solution within the joint limits, for flange pose ``X_BF``.

        Each angle is shifted by multiples of 2π to the representative inside the limits that
        is closest to ``q_ref`` (default: closest to 0); solutions that fit no representative are
        dropped. With ``q_ref`` the list is sorted by ``‖q − q_ref‖``.
        """
        ref = None if q_ref is None else as_q(q_ref)
        batch = self.ik_batch(as_poses(X_BF), ref)
        slots = np.flatnonzero(batch.valid[0])
        Q, ok = wrap_to_limits_batch(batch.q[0, slots], self.lower, self.upper, ref)
        out = [IKSolution(Q[i], BRANCHES[batch.branch[0, k]])
               for i, k in enumerate(slots) if ok[i]]
        if ref is not None:
            out.sort(key=lambda s: float(np.linalg.norm(s.q - ref)))
        return out

    def branch_of(self, q) -> str:
        """Branch label ``"<front|back>/<up|down>/<noflip|flip>"`` of configuration ``q``.

        Shoulder ``front`` when the wrist centre lies on the front side of axis 1 (the side
        link 1 points to: UR −x1, OPW +x1), elbow ``up`` when the elbow bends upwards as seen
        from that side, wrist ``noflip`` when sin q5 ≥ 0. The same rule as a geometric test on
        the shoulder, elbow and wrist points, in closed form.
        """
        return BRANCHES[int(self.branch_codes(as_q(q)))]

    # -- limits ------------------------------------------------------------------------------
    def wrap_to_limits(self, q, q_ref=None) -> np.ndarray | None:
        """See :func:`~drake_masonry.kinematics.common.wrap_to_limits` (this arm's limits)."""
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

