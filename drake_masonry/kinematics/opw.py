"""OPW arms (ortho-parallel base, spherical wrist; e.g. ABB IRB 4600, KUKA KR QUANTEC): the
chain (one implementation for one configuration and for batches), the closed-form inverse of
every branch over arrays of poses (Brandstötter et al. 2014) and branch labels in closed form.

Frames: B base (the controller's base frame), F flange (tool0). Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drake_masonry.kinematics.base import ArmKinematics
from drake_masonry.kinematics.common import (
    WRIST_SINGULAR,
    IKBatch,
    acos_checked,
    as_poses,
    as_q,
    branch_code,
    column,
    cos_sin,
    joint_rows,
    reference_angles,
    signed_axes,
    to_matrix4,
    wrap_pi,
)
from drake_masonry.spec.errors import InputError


@dataclass(frozen=True)
class OPWParameters:
    """OPW parameters (Brandstötter et al. 2014) with ``opw_kinematics``-style joint corrections.

    Model angles ``θ_i = sign_corrections_i · q_i − offsets_i``. In the model's zero pose the arm
    points straight up, the wrist centre at ``(a1 + a2, b, c1 + c2 + c3)`` and the flange frame
    aligned with the base frame.
    """

    a1: float  # [m] axis-1 to axis-2 offset along x
    a2: float  # [m] axis-3 to forearm-axis offset (perpendicular to c3)
    b: float  # [m] lateral offset along y
    c1: float  # [m] base to axis 2 height
    c2: float  # [m] axis 2 to axis 3 (lower arm)
    c3: float  # [m] axis 3 to wrist centre along the forearm
    c4: float  # [m] wrist centre to flange
    offsets: tuple[float, ...] = (0.0,) * 6  # [rad], (6,)
    sign_corrections: tuple[int, ...] = (1,) * 6  # ±1, (6,)


#: ABB IRB 4600-40/2.55 (ABB product specification dimensions). ABB axis 3 is zero with the upper
#: arm horizontal, the OPW model's θ3 is zero with it vertical: θ3 = q3 + π/2 (``offsets[2] =
#: -π/2``, as opw_kinematics' ABB IRB 2400 set). All axis directions agree with ABB's (sign
#: corrections +1): 1 about +z, 2 and 3 about +y (q2 > 0 tilts the lower arm forward, q3 > 0
#: tilts the upper arm down), 4 about the forearm, 5 about +y, 6 about the flange normal — as in
#: ROS-Industrial ``abb_irb4600_support``.
IRB4600_OPW = OPWParameters(
    a1=0.175, a2=-0.175, b=0.0, c1=0.495, c2=1.095, c3=1.271, c4=0.135,
    offsets=(0.0, 0.0, -math.pi / 2, 0.0, 0.0, 0.0),
    sign_corrections=(1, 1, 1, 1, 1, 1),
)

#: KUKA KR 120 R2700-2 (KR QUANTEC) from KUKA's dimension drawing: axis 2 675 mm above the
#: floor and 350 mm in front of axis 1, lower arm 1150 mm, axis 4 41 mm above axis 3, axis 3 to
#: the wrist 1200 mm, wrist to flange 215 mm (reach to the wrist point 2701 mm, as published).
#: KUKA angles: A2 = -90° with the lower arm vertical (θ2 = q2 + π/2), A3 = 0 with the forearm
#: in line with the lower arm; A1, A4, A6 turn about -z / the negative tool axis (sign -1), as
#: opw_kinematics' KUKA sets.
KR120_R2700_OPW = OPWParameters(
    a1=0.350, a2=-0.041, b=0.0, c1=0.675, c2=1.150, c3=1.200, c4=0.215,
    offsets=(0.0, -math.pi / 2, 0.0, 0.0, 0.0, 0.0),
    sign_corrections=(-1, 1, 1, -1, 1, -1),
)


def check_opw_structure(opw: OPWParameters) -> None:
    """:class:`InputError` unless ``opw`` is usable by the closed-form inverse."""
    if not (opw.c2 > 0 and opw.c3 > 0 and opw.c4 >= 0 and len(opw.offsets) == 6
            and len(opw.sign_corrections) == 6
            and all(s in (1, -1) for s in opw.sign_corrections)):
        raise InputError("OPW kinematics need c2 > 0, c3 > 0, c4 >= 0, 6 offsets and 6 sign "
                         "corrections of ±1")


@dataclass(frozen=True)
class OPWKinematics(ArmKinematics):
    """An OPW arm (axes 2 ∥ 3 ⟂ 1, spherical wrist) with its limits.

    The chain: wrist centre ``c = Rz(θ1)·(a1 + c2 sθ2 + k sin(θ2 + θ3 + ψ3), b, c2 cθ2 +
    k cos(θ2 + θ3 + ψ3)) + (0, 0, c1)`` with ``k = sqrt(a2² + c3²)``, ``ψ3 = atan2(a2, c3)``;
    ``R_BF = Rz(θ1) Ry(θ2 + θ3) Rz(θ4) Ry(θ5) Rz(θ6)``; flange ``c + c4 z_F``.
    """

    params: OPWParameters = field(default=IRB4600_OPW)

    def __post_init__(self):
        check_opw_structure(self.params)

    # -- the chain ---------------------------------------------------------------------------
    def _theta(self, Q: np.ndarray) -> np.ndarray:
        p = self.params
        return np.asarray(p.sign_corrections, float) * Q - np.asarray(p.offsets, float)

    def _rows(self, Q):
        """Model angles of ``Q`` (6,) or (n, 6) [rad] row by row (see ``joint_rows``)."""
        p = self.params
        return joint_rows(Q, p.sign_corrections, tuple(-x for x in p.offsets))

    def _chain(self, theta):
        """Flange rotation rows R_BF and origin u, the axes of joints 4 and 5 (z of R_0c, y of
        R_04), shoulder, elbow and wrist centre c, all in B (floats for one configuration,
        arrays for a batch). ``R_BF = Rz(θ1) Ry(β) W`` with β = θ2 + θ3 and W = Rz(θ4) Ry(θ5)
        Rz(θ6) the ZYZ wrist, multiplied out."""
        p = self.params
        ct, st = cos_sin(theta)
        c1, s1, c4, s4, c5, s5, c6, s6 = ct[0], st[0], ct[3], st[3], ct[4], st[4], ct[5], st[5]
        k = math.hypot(p.a2, p.c3)
        cpsi, spsi = p.c3 / k, p.a2 / k  # ψ3 = atan2(a2, c3)
        cb = ct[1] * ct[2] - st[1] * st[2]
        sb = st[1] * ct[2] + ct[1] * st[2]
        cu, su = cb * cpsi - sb * spsi, sb * cpsi + cb * spsi  # of θ2 + θ3 + ψ3
        c5c6, c5s6 = c5 * c6, c5 * s6
        W = ((c4 * c5c6 - s4 * s6, -c4 * c5s6 - s4 * c6, c4 * s5),
             (s4 * c5c6 + c4 * s6, c4 * c6 - s4 * c5s6, s4 * s5),
             (-s5 * c6, s5 * s6, c5))
        M0 = tuple(cb * W[0][j] + sb * W[2][j] for j in range(3))  # rows of Ry(β) W
        M2 = tuple(cb * W[2][j] - sb * W[0][j] for j in range(3))
        R = (tuple(c1 * M0[j] - s1 * W[1][j] for j in range(3)),
             tuple(s1 * M0[j] + c1 * W[1][j] for j in range(3)), M2)

        def in_B(x, z):  # Rz(θ1) (x, b, z)
            return (c1 * x - s1 * p.b, s1 * x + c1 * p.b, z)

        shoulder = in_B(p.a1, p.c1)
        elbow = in_B(p.a1 + p.c2 * st[1], p.c1 + p.c2 * ct[1])
        c = in_B(p.a1 + p.c2 * st[1] + k * su, p.c1 + p.c2 * ct[1] + k * cu)
        u = (c[0] + p.c4 * R[0][2], c[1] + p.c4 * R[1][2], c[2] + p.c4 * R[2][2])
        z4 = (c1 * sb, s1 * sb, cb)
        y5 = (-c1 * cb * s4 - s1 * c4, c1 * c4 - s1 * cb * s4, sb * s4)
        return R, u, z4, y5, shoulder, elbow, c

    def fk_matrix(self, q) -> np.ndarray:
        R, u, *_ = self._chain(self._rows(as_q(q)))
        return to_matrix4(R, u)

    def joint_frames(self, q):
        """Axis points: base origin, shoulder (axis 2), elbow (axis 3), wrist centre (4–6)."""
        theta = self._rows(as_q(q))
        R, u, z4, y5, shoulder, elbow, c = self._chain(theta)
        y1 = (-math.sin(theta[0]), math.cos(theta[0]), 0.0)
        axes = signed_axes(self.params.sign_corrections,
                           ((0.0, 0.0, 1.0), y1, y1, z4, y5, column(R, 2)))
        points = ((0.0, 0.0, 0.0), shoulder, elbow, c, c, c)
        return to_matrix4(R, u), axes, points

    def flange_rows(self, Q):
        Q = np.atleast_2d(np.asarray(Q, float))
        R, p, *_ = self._chain(self._rows(Q))
        return R, p

    def fk_points(self, Q, p_FQ) -> np.ndarray:
        """``p = Rz(θ1) (c_arm + Ry(β) Rz(θ4) Ry(θ5) Rz(θ6) (x, y, z + c4))`` with ``c_arm`` the
        wrist centre in the arm plane (before the turn about axis 1)."""
        p = self.params
        ct, st = cos_sin(self._rows(np.atleast_2d(np.asarray(Q, float))))
        x, y, z = (float(v) for v in p_FQ)
        z += p.c4
        k = math.hypot(p.a2, p.c3)
        cpsi, spsi = p.c3 / k, p.a2 / k
        cb = ct[1] * ct[2] - st[1] * st[2]
        sb = st[1] * ct[2] + ct[1] * st[2]
        v6x, v6y = ct[5] * x - st[5] * y, st[5] * x + ct[5] * y  # Rz(θ6)
        v5x, v5z = ct[4] * v6x + st[4] * z, ct[4] * z - st[4] * v6x  # Ry(θ5)
        v4x, v4y = ct[3] * v5x - st[3] * v6y, st[3] * v5x + ct[3] * v6y  # Rz(θ4)
        cu, su = cb * cpsi - sb * spsi, sb * cpsi + cb * spsi  # of θ2 + θ3 + ψ3
        ax = p.a1 + p.c2 * st[1] + k * su + cb * v4x + sb * v5z  # arm plane, + Ry(β)
        ay = p.b + v4y
        out = np.empty((len(cb), 3))
        out[:, 0] = ct[0] * ax - st[0] * ay
        out[:, 1] = st[0] * ax + ct[0] * ay
        out[:, 2] = p.c1 + p.c2 * ct[1] + k * cu + cb * v5z - sb * v4x
        return out

    # -- branches ----------------------------------------------------------------------------
    def branch_codes(self, Q) -> np.ndarray:
        """Closed form: along h = x1 the wrist centre lies at ``a1 + c2 sθ2 + k sin(θ2 + θ3 +
        ψ3)`` (front when ≥ 0); the elbow's turn in the arm plane is ``−c2 k sin(θ3 + ψ3)`` (up
        when ≤ 0 in front, ≥ 0 at the back)."""
        p = self.params
        Q = np.asarray(Q, float)
        t = self._theta(Q)
        psi3, k = math.atan2(p.a2, p.c3), math.hypot(p.a2, p.c3)
        front = p.a1 + p.c2 * np.sin(t[..., 1]) + k * np.sin(t[..., 1] + t[..., 2] + psi3) >= 0.0
        return self._codes(front, -p.c2 * k * np.sin(t[..., 2] + psi3),
                           np.sin(Q[..., 4]) < 0.0)

    @staticmethod
    def _codes(front, turn, flip):
        up = np.where(front, turn <= 0.0, turn >= 0.0)
        return branch_code(~front, ~up, flip)

    # -- the inverse -------------------------------------------------------------------------
    def _ik_batch(self, X_BF, q_ref=None) -> IKBatch:
        """Slots ``(shoulder front/back, elbow pair, sign of sin θ5)``, 2 × 2 × 2, in that order."""
        T = as_poses(X_BF)
        n = len(T)
        ref = reference_angles(q_ref, n)
        t4_ref = 0.0 if ref is None else self._theta(ref)[:, 3, None, None, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            theta, ok, front, turn = self._solve(T, t4_ref)
        p = self.params
        q = theta + np.asarray(p.offsets)
        q *= np.asarray(p.sign_corrections)
        q = wrap_pi(q)
        valid = ok.reshape(n, 8)
        q = np.where(valid[..., None], q.reshape(n, 8, 6), np.nan)
        codes = self._codes(np.broadcast_to(front[:, :, None, None], ok.shape).reshape(n, 8),
                            np.broadcast_to(turn[..., None], ok.shape).reshape(n, 8),
                            np.sin(q[..., 4]) < 0.0)
        return IKBatch(q, valid, codes)

    def _solve(self, T: np.ndarray, t4_ref):
        """Angles θ (n, 2, 2, 2, 6), validity (n, 2, 2, 2), front flags (n, 2) and the elbow's
        turn (n, 2, 2) of the closed-form OPW inverse."""
        p = self.params
        a1, a2, b, c1, c2, c3 = p.a1, p.a2, p.b, p.c1, p.c2, p.c3
        R, pos = T[:, :3, :3], T[:, :3, 3]
        c = pos - p.c4 * R[:, :, 2]  # wrist centre
        rho2 = c[:, 0] ** 2 + c[:, 1] ** 2 - b * b
        nx1 = np.sqrt(rho2) - a1
        base = np.arctan2(c[:, 1], c[:, 0])
        lateral = np.arctan2(b, nx1 + a1)
        dz = (c[:, 2] - c1)[:, None]
        kappa2 = a2 * a2 + c3 * c3
        psi3 = math.atan2(a2, c3)
        # Shoulder front (reach nx1) and back (reach nx1 + 2 a1, axis 1 turned by π).
        theta1 = np.stack([base - lateral, base + lateral - math.pi], axis=1)  # (n, 2)
        reach = np.stack([nx1, nx1 + 2.0 * a1], axis=1)
        sgn = np.array([1.0, -1.0])
        s2 = np.sqrt(reach * reach + dz * dz)
        acos2, ok2 = acos_checked((s2 * s2 + c2 * c2 - kappa2) / (2.0 * s2 * c2))
        acos3, ok3 = acos_checked((s2 * s2 - c2 * c2 - kappa2) / (2.0 * c2 * math.sqrt(kappa2)))
        ok = (rho2 >= 0.0)[:, None] & (s2 > 0.0) & ok2 & ok3
        aim = sgn * np.arctan2(reach, dz)
        theta2 = np.stack([aim - acos2, aim + acos2], axis=-1)  # (n, 2, 2)
        theta3 = np.stack([acos3 - psi3, -acos3 - psi3], axis=-1)
        theta4, theta5, theta6 = self._wrist(R, theta1, theta2 + theta3, t4_ref)
        shape = theta4.shape  # (n, 2, 2, 2)
        theta = np.stack([np.broadcast_to(theta1[:, :, None, None], shape),
                          np.broadcast_to(theta2[..., None], shape),
                          np.broadcast_to(theta3[..., None], shape), theta4, theta5, theta6],
                         axis=-1)
        ok = np.broadcast_to(ok[:, :, None, None], shape)
        front = np.cos(theta1) * c[:, None, 0] + np.sin(theta1) * c[:, None, 1] >= 0.0
        s3 = np.sqrt(np.maximum(0.0, 1.0 - np.clip(
            (s2 * s2 - c2 * c2 - kappa2) / (2.0 * c2 * math.sqrt(kappa2)), -1.0, 1.0) ** 2))
        turn = -c2 * math.sqrt(kappa2) * np.stack([s3, -s3], axis=-1)  # sin(θ3 + ψ3) = ±s3
        return theta, ok, front, turn

    @staticmethod
    def _wrist(R: np.ndarray, theta1: np.ndarray, beta: np.ndarray, t4_ref):
        """θ4, θ5, θ6 (n, 2, 2, 2) from ``R_ce = (Rz(θ1) Ry(β))ᵀ R = Rz(θ4) Ry(θ5) Rz(θ6)``."""
        c1, s1 = np.cos(theta1)[..., None], np.sin(theta1)[..., None]
        cb, sb = np.cos(beta), np.sin(beta)
        zero = np.zeros_like(cb)
        e = ((c1 * cb, s1 * cb, -sb), (zero - s1, zero + c1, zero),
             (c1 * sb, s1 * sb, cb))  # columns of R_0c, each (n, 2, 2)

        def entry(i, j):  # R_ce[i, j] = e_i · R[:, j]
            return sum(e[i][k] * R[:, None, None, k, j] for k in range(3))

        m = np.clip(entry(2, 2), -1.0, 1.0)[..., None]
        r02, r12 = entry(0, 2)[..., None], entry(1, 2)[..., None]
        h = np.sqrt(r02 * r02 + r12 * r12)
        s5 = np.concatenate([h, -h], axis=-1)  # (n, 2, 2, 2), accurate near s5 = 0
        theta5 = np.arctan2(s5, m)
        singular = np.abs(s5) < WRIST_SINGULAR
        theta4 = np.where(singular, t4_ref, np.arctan2(r12 / s5, r02 / s5))
        t6_singular = np.where(m > 0.0,
                               np.arctan2(entry(1, 0), entry(0, 0))[..., None] - theta4,
                               theta4 - np.arctan2(-entry(0, 1), entry(1, 1))[..., None])
        theta6 = np.where(singular, t6_singular,
                          np.arctan2(entry(2, 1)[..., None] / s5, -entry(2, 0)[..., None] / s5))
        return theta4, theta5, theta6

    # -- workspace ---------------------------------------------------------------------------
    @property
    def p_B_shoulder(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.params.c1])

    @property
    def reach(self) -> float:
        """``sqrt((a1 + c2 + sqrt(a2² + c3²) + c4)² + b²)`` [m], attained with the arm stretched
        horizontally: 2.688 m for the IRB 4600 (ABB's 2.55 m is measured to the wrist centre,
        i.e. without c4)."""
        p = self.params
        return float(math.hypot(p.a1 + p.c2 + math.hypot(p.a2, p.c3) + p.c4, p.b))
