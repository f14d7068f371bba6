"""Universal Robots arms: the standard DH chain in closed form (one implementation for one
configuration and for batches), the closed-form inverse of every branch over arrays of poses, branch labels in closed
form, and the published DH tables of the e-Series and UR20/UR30.

Frames: B base (DH frame 0, the controller's Base), F flange (DH frame 6, UR tool0). Units: m, rad.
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
    batch_result,
    branch_code,
    cos_sin,
    joint_rows,
    pose_components,
    reference_angles,
    signed_axes,
    to_matrix4,
    wrap_pi,
)
from drake_masonry.spec.errors import InputError


@dataclass(frozen=True)
class DHParameters:
    """Standard Denavit–Hartenberg parameters of a UR-type arm.

    ``T_{i-1,i} = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)``, ``θ_i = sign_i · q_i + theta_offset_i``.
    Frame 0 is the controller's base frame B, frame 6 the flange F.
    """

    d: tuple[float, ...]  # [m], (6,)
    a: tuple[float, ...]  # [m], (6,)
    alpha: tuple[float, ...] = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)  # [rad]
    theta_offset: tuple[float, ...] = (0.0,) * 6  # [rad], (6,)
    sign: tuple[int, ...] = (1,) * 6  # ±1, (6,)


def _ur(d1: float, a2: float, a3: float, d4: float, d5: float, d6: float) -> DHParameters:
    return DHParameters(d=(d1, 0.0, 0.0, d4, d5, d6), a=(0.0, a2, a3, 0.0, 0.0, 0.0))


#: Standard DH tables [m] from Universal Robots' published "DH parameters for calculations of
#: kinematics and dynamics" (α = (π/2, 0, 0, π/2, -π/2, 0), offsets 0 for every model);
#: controller angles = DH angles.
UR_DH = {
    "ur3e": _ur(0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921),
    "ur5e": _ur(0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996),
    "ur10e": _ur(0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655),
    "ur16e": _ur(0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655),
    "ur20": _ur(0.2363, -0.862, -0.7287, 0.201, 0.1593, 0.1543),
    "ur30": _ur(0.2363, -0.637, -0.5037, 0.201, 0.1593, 0.1543),
}
UR10E_DH = UR_DH["ur10e"]

_PLUS_MINUS = np.array([1.0, -1.0])[:, None]  # (2, 1): a branch axis of two signs
_ZERO_PI = np.array([0.0, math.pi])[:, None]  # (2, 1): a branch axis of angle and angle + π


def check_ur_structure(dh: DHParameters) -> None:
    """:class:`InputError` unless ``dh`` has the UR structure the closed-form inverse needs."""
    ok = (np.allclose(dh.alpha, (math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0))
          and dh.a[0] == 0 and dh.a[3] == 0 and dh.a[4] == 0 and dh.a[5] == 0
          and dh.d[1] == 0 and dh.d[2] == 0 and all(s in (1, -1) for s in dh.sign))
    if not ok:
        raise InputError("UR kinematics need UR-type DH parameters (alpha = (π/2, 0, 0, π/2, "
                         "-π/2, 0), a1 = a4 = a5 = a6 = 0, d2 = d3 = 0, signs ±1)")


@dataclass(frozen=True)
class URKinematics(ArmKinematics):
    """A UR-type arm (standard DH, three parallel axes, offset wrist) with its limits.

    The chain (:meth:`fk_matrix`, :meth:`joint_frames`, :meth:`flange_rows`) is the DH product
    multiplied out for the UR structure, written once on floats for one configuration and on
    (n,) arrays for a batch.
    """

    params: DHParameters = field(default=UR10E_DH)

    def __post_init__(self):
        check_ur_structure(self.params)

    # -- the chain ---------------------------------------------------------------------------
    def _theta(self, Q: np.ndarray) -> np.ndarray:
        dh = self.params
        return np.asarray(dh.sign, float) * Q + np.asarray(dh.theta_offset, float)

    def _rows(self, Q):
        """DH angles of ``Q`` (6,) or (n, 6) [rad] row by row (see ``joint_rows``)."""
        return joint_rows(Q, self.params.sign, self.params.theta_offset)

    def _chain(self, t, record: bool):
        """Rotation rows, origin, and (if ``record``) joint axes and points of the flange.

        Closed form of the UR structure (α = (π/2, 0, 0, π/2, −π/2, 0), a1 = a4 = a5 = a6 = 0,
        d2 = d3 = 0): frame 1 has x1 = (c1, s1, 0), z1 = (s1, −c1, 0); axes 2–4 are z1, so
        frame 4 follows from θ234 = θ2 + θ3 + θ4 alone; frames 5 and 6 turn about z4 and z5.
        """
        dh = self.params
        t[2] = t[2] + t[1]  # θ23
        t[3] = t[3] + t[2]  # θ234
        (c1, c2, c23, c234, c5, c6), (s1, s2, s23, s234, s5, s6) = cos_sin(t)
        d1, a2, a3, d4, d5, d6 = dh.d[0], dh.a[1], dh.a[2], dh.d[3], dh.d[4], dh.d[5]
        r = a2 * c2 + a3 * c23  # reach of origin 3 along x1 in the arm plane
        p3 = (r * c1 + d4 * s1, r * s1 - d4 * c1, d1 + a2 * s2 + a3 * s23)  # origin 4
        z4 = (c1 * s234, s1 * s234, -c234)
        x4 = (c1 * c234, s1 * c234, s234)
        x5 = (c5 * x4[0] + s5 * s1, c5 * x4[1] - s5 * c1, c5 * x4[2])
        z5 = (c5 * s1 - s5 * x4[0], -c5 * c1 - s5 * x4[1], -s5 * x4[2])
        p5 = (p3[0] + d5 * z4[0], p3[1] + d5 * z4[1], p3[2] + d5 * z4[2])
        p = (p5[0] + d6 * z5[0], p5[1] + d6 * z5[1], p5[2] + d6 * z5[2])
        R = ((c6 * x5[0] - s6 * z4[0], -s6 * x5[0] - c6 * z4[0], z5[0]),  # (x6, y6, z6 = z5)
             (c6 * x5[1] - s6 * z4[1], -s6 * x5[1] - c6 * z4[1], z5[1]),
             (c6 * x5[2] - s6 * z4[2], -s6 * x5[2] - c6 * z4[2], z5[2]))
        if not record:
            return R, p, None, None
        z1 = (s1, -c1, 0.0)
        p2 = (a2 * c2 * c1, a2 * c2 * s1, d1 + a2 * s2)
        p3_ = (r * c1, r * s1, p3[2])
        axes = signed_axes(dh.sign, ((0.0, 0.0, 1.0), z1, z1, z1, z4, z5))
        points = [(0.0, 0.0, 0.0), (0.0, 0.0, d1), p2, p3_, p3, p5]
        return R, p, axes, points

    def fk_matrix(self, q) -> np.ndarray:
        R, p, _, _ = self._chain(self._rows(as_q(q)), record=False)
        return to_matrix4(R, p)

    def joint_frames(self, q):
        """Axis points are the DH origins 0…5 (origin i−1 lies on axis i)."""
        R, p, axes, points = self._chain(self._rows(as_q(q)), record=True)
        return to_matrix4(R, p), axes, points

    def flange_rows(self, Q):
        Q = np.atleast_2d(np.asarray(Q, float))
        R, p, *_ = self._chain(self._rows(Q), record=False)
        return R, p

    def fk_points(self, Q, p_FQ) -> np.ndarray:
        """With (x4, y4 = z1, z4) frame 4: ``p = origin 4 + A x4 + B y4 + C z4`` where ``(α, β)
        = Rz(θ6) (x, y)`` of ``p_FQ``, ``γ = d6 + z``, ``A = α c5 − γ s5``, ``B = α s5 + γ c5``,
        ``C = d5 − β``; split into the arm plane's radial ``u`` and lateral ``w`` parts."""
        dh = self.params
        t = self._rows(np.atleast_2d(np.asarray(Q, float)))
        t[2] += t[1]  # θ23
        t[3] += t[2]  # θ234
        (c1, c2, c23, c234, c5, c6), (s1, s2, s23, s234, s5, s6) = cos_sin(t)
        x, y, z = (float(v) for v in p_FQ)
        d1, a2, a3, d4, d5, d6 = dh.d[0], dh.a[1], dh.a[2], dh.d[3], dh.d[4], dh.d[5]
        alpha, gamma = c6 * x - s6 * y, d6 + z
        C = d5 - (s6 * x + c6 * y)
        A = alpha * c5 - gamma * s5
        u = a2 * c2 + a3 * c23 + A * c234 + C * s234
        w = d4 + alpha * s5 + gamma * c5
        out = np.empty((len(c1), 3))
        out[:, 0] = u * c1 + w * s1
        out[:, 1] = u * s1 - w * c1
        out[:, 2] = d1 + a2 * s2 + a3 * s23 + A * s234 - C * c234
        return out

    # -- branches ----------------------------------------------------------------------------
    def branch_codes(self, Q) -> np.ndarray:
        """Closed form: with h = −x1 (the arm's direction at q = 0), the wrist centre (DH origin 5)
        lies at ``h·p5 = −(a2 cθ2 + a3 cθ23 + d5 sθ234)`` (front when ≥ 0); the elbow's turn
        ``−a2 a3 sin θ3`` in the arm plane (up when ≤ 0 in front, ≥ 0 at the back)."""
        dh = self.params
        Q = np.asarray(Q, float)
        t = self._theta(Q)
        a2, a3, d5 = dh.a[1], dh.a[2], dh.d[4]
        t2, t23, t234 = t[..., 1], t[..., 1] + t[..., 2], t[..., 1] + t[..., 2] + t[..., 3]
        front = -(a2 * np.cos(t2) + a3 * np.cos(t23) + d5 * np.sin(t234)) >= 0.0
        return self._codes(front, -a2 * a3 * np.sin(t[..., 2]), np.sin(Q[..., 4]) < 0.0)

    @staticmethod
    def _codes(front, turn, flip):
        up = np.where(front, turn <= 0.0, turn >= 0.0)
        return branch_code(~front, ~up, flip)

    # -- the inverse -------------------------------------------------------------------------
    def _ik_batch(self, X_BF, q_ref=None) -> IKBatch:
        """Slots ``(θ1 root, sign of sin θ5, sign of θ3)``, 2 × 2 × 2, in that order. At the
        wrist singularity θ6 is q_ref's in the sin θ5 ≥ 0 slots and q_ref's + π in the others."""
        T = as_poses(X_BF)
        n = len(T)
        ref = reference_angles(q_ref, n)
        t6_ref = np.zeros(n) if ref is None else self._theta(ref)[:, 5]
        q = np.empty((6, 2, 2, 2, n))
        with np.errstate(invalid="ignore", divide="ignore"):
            ok, front, turn, flip = self._solve(pose_components(T), t6_ref, q)
        return batch_result(q, ok, self._codes(front[:, None, None], turn, flip[:, :, None]))

    def _to_q(self, j: int, theta_j: np.ndarray, out: np.ndarray) -> None:
        """Controller angle j in (-π, π] from DH angle(s) θ_j, written to ``out``."""
        dh = self.params
        if dh.theta_offset[j] != 0.0 or dh.sign[j] != 1:
            theta_j = (theta_j - dh.theta_offset[j]) * dh.sign[j]
        if theta_j.shape == out.shape:
            wrap_pi(theta_j, out=out)
        else:
            out[...] = wrap_pi(theta_j)

    def _solve(self, C: np.ndarray, t6_ref: np.ndarray, q: np.ndarray):
        """Fill ``q`` (6, 2, 2, 2, n) with the closed-form UR inverse of the poses whose
        components are ``C`` (3, 4, n); return validity (2, 2, 2, n), front flags (2, n) and
        the elbow's turn (2, 2, 2, n) and wrist flip flags (2, 2, n). Branch axes lead, poses
        run along the last axis; only atan2 and acos are evaluated (cosines and sines of the
        other angles follow algebraically; q_ref's θ6 needs cos/sin at the wrist singularity).

        Pairs of branches share work exactly: the two signs of sin θ5 give θ5 → −θ5,
        (c6, s6) → −(c6, s6), θ234 → θ234 + π; the two signs of θ3 give the inner angle of θ2
        with opposite sign (atan2 is odd in its first argument)."""
        dh = self.params
        d1, d4, d5, d6 = dh.d[0], dh.d[3], dh.d[4], dh.d[5]
        a2, a3 = dh.a[1], dh.a[2]
        p5 = C[:, 3] - d6 * C[:, 2]  # (3, n): wrist-2/wrist-3 axes intersection (DH origin 5)
        r = np.sqrt(p5[0] * p5[0] + p5[1] * p5[1])
        reach_ok = (r >= abs(d4)) & (r > 0.0)
        phi = np.arctan2(p5[1], p5[0])
        cpsi = np.clip(d4 / r, -1.0, 1.0)
        psi = np.arccos(cpsi)
        pm = _PLUS_MINUS  # the two slots of an axis (×1 and ×−1 are exact)
        theta1 = phi + pm * psi + math.pi / 2  # (2, n)
        # cos/sin of θ1 = φ ± ψ + π/2 from cos/sin of φ and ψ
        cphi, sphi, spsi = p5[0] / r, p5[1] / r, np.sqrt(1.0 - cpsi * cpsi)
        s1 = cphi * cpsi - pm * (sphi * spsi)
        c1 = -(sphi * cpsi + pm * (cphi * spsi))
        ca, sa = math.cos(dh.alpha[0]), math.sin(dh.alpha[0])
        # Frame 1 in B: x1 = (c1, s1, 0), y1 = (-s1 cα, c1 cα, sα), z1 = (s1 sα, -c1 sα, cα).
        frame1 = ((c1, s1, 0.0), (-s1 * ca, c1 * ca, sa), (s1 * sa, -c1 * sa, ca))
        columns = (C[:, 0], C[:, 1], C[:, 2], p5)  # n, o, a of R06 and p5, each (3, n)
        (xn, xo, xa, xp), (yn, yo, ya, yp), (zn, zo, zc5, _) = (
            [v[0] * w[0] + v[1] * w[1] + v[2] * w[2] for w in columns] for v in frame1)
        # z1 row of R06 = (s5 c6, -s5 s6, c5); the first slot takes s5 = +h
        c5 = np.clip(zc5, -1.0, 1.0)
        h = np.sqrt(zn * zn + zo * zo)  # |s5|, accurate near s5 = 0
        singular = h < WRIST_SINGULAR
        theta5 = np.arctan2(h, c5)
        theta6 = np.arctan2(-zo / h, zn / h)
        c6, s6 = zn / h, -zo / h
        if np.any(singular):
            theta6 = np.where(singular, t6_ref, theta6)
            c6 = np.where(singular, np.cos(t6_ref), c6)
            s6 = np.where(singular, np.sin(t6_ref), s6)
        sign = pm  # the two signs of s5: axis 1 of (2, 2, n)
        # Frame 4 from R46 = Rz(θ5) Rx(-π/2) Rz(θ6): x4 = c5 c6 n − c5 s6 o − s5 a,
        # z4 = −s6 n − c6 o, origin p5 − d5 z4; (x, y) = origin 4 in frame 1 minus origin 1.
        e2, e3 = sign * (s6 * d5)[:, None], sign * (c6 * d5)[:, None]  # (2, 2, n)
        x = xp[:, None] + e2 * xn[:, None] + e3 * xo[:, None]
        y = yp[:, None] + e2 * yn[:, None] + e3 * yo[:, None] - sa * d1
        theta234 = np.arctan2(c5 * c6 * yn - c5 * s6 * yo - h * ya,
                              c5 * c6 * xn - c5 * s6 * xo - h * xa)
        c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
        acos3, ok3 = acos_checked(c3)
        c3 = np.clip(c3, -1.0, 1.0)
        s3 = np.sqrt(1.0 - c3 * c3)  # sin of acos3
        inner = np.arctan2(a3 * s3, a2 + a3 * c3)
        theta2 = np.arctan2(y, x)[:, :, None] - pm * inner[:, :, None]
        theta3 = pm * acos3[:, :, None]  # (2, 2, 2, n)
        theta4 = (theta234[:, None] + _ZERO_PI)[:, :, None] - theta2
        theta4 -= theta3
        for j, theta_j in enumerate((theta1[:, None, None], theta2, theta3, theta4,
                                     (sign * theta5[:, None])[:, :, None],
                                     (theta6[:, None] + _ZERO_PI)[:, :, None])):
            self._to_q(j, theta_j, q[j])
        ok = np.broadcast_to((reach_ok & ok3)[:, :, None], theta3.shape)
        front = -(c1 * p5[0] + s1 * p5[1]) >= 0.0
        # sin q5 ∝ sign5 · sin(θ5 − offset5), sin θ5 ∝ ±h, cos θ5 ∝ c5
        off5 = dh.theta_offset[4]
        flip = dh.sign[4] * (sign * h[:, None] * math.cos(off5)
                             - c5[:, None] * math.sin(off5)) < 0.0
        return ok, front, -a2 * a3 * (pm * s3[:, :, None]), flip

    # -- workspace ---------------------------------------------------------------------------
    @property
    def p_B_shoulder(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.params.d[0]])

    @property
    def reach(self) -> float:
        """``sqrt((|a2| + |a3|)² + d4²) + sqrt(d5² + d6²)`` [m] = 1.3640 m for the UR10e
        (triangle bound, attained within 0.1 mm)."""
        p = self.params
        return float(math.hypot(abs(p.a[1]) + abs(p.a[2]), p.d[3]) + math.hypot(p.d[4], p.d[5]))
