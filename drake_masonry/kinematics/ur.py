"""Universal Robots arms: standard DH forward kinematics, the closed-form inverse (all 8
branches), batched FK and the analytic Jacobian.

Frames: B base (DH frame 0, the controller's Base), F flange. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.kinematics.common import (
    WRIST_SINGULAR,
    IKSolution,
    as_q,
    branch_label,
    check_pose,
    homogeneous,
    safe_acos,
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
    alpha: tuple[float, ...]  # [rad], (6,)
    theta_offset: tuple[float, ...] = (0.0,) * 6  # [rad], (6,)
    sign: tuple[int, ...] = (1,) * 6  # ±1, (6,)


#: UR10e, standard DH from Universal Robots' published table; controller angles = DH angles.
UR10E_DH = DHParameters(
    d=(0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655),
    a=(0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0),
    alpha=(math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0),
)


def _dh_matrix(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """4×4 ``Rz(θ) Tz(d) Tx(a) Rx(α)``."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def _ur_theta(q: np.ndarray, dh: DHParameters) -> np.ndarray:
    return np.asarray(dh.sign, float) * q + np.asarray(dh.theta_offset, float)


def _ur_q(theta: np.ndarray, dh: DHParameters) -> np.ndarray:
    offset = np.asarray(dh.theta_offset, float)
    return (np.asarray(theta, float) - offset) * np.asarray(dh.sign, float)


def _ur_frames(q, dh: DHParameters) -> list[np.ndarray]:
    """4×4 poses of DH frames 0..6 in B, shape 7 × (4, 4)."""
    theta = _ur_theta(as_q(q), dh)
    T = np.eye(4)
    frames = [T]
    for i in range(6):
        T = T @ _dh_matrix(theta[i], dh.d[i], dh.a[i], dh.alpha[i])
        frames.append(T)
    return frames


def ur_fk(q, dh: DHParameters = UR10E_DH) -> RigidTransform:
    """Flange pose ``X_BF`` of a UR arm at controller angles ``q`` [rad], (6,). Pure numpy."""
    T = _ur_frames(q, dh)[-1]
    return homogeneous(T[:3, :3], T[:3, 3])


def _check_ur_structure(dh: DHParameters) -> None:
    ok = (np.allclose(dh.alpha, (math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0))
          and dh.a[0] == 0 and dh.a[3] == 0 and dh.a[4] == 0 and dh.a[5] == 0
          and dh.d[1] == 0 and dh.d[2] == 0)
    if not ok:
        raise InputError("ur_ik needs UR-type DH parameters (alpha = (π/2, 0, 0, π/2, -π/2, 0), "
                         "a1 = a4 = a5 = a6 = 0, d2 = d3 = 0)")


def ur_ik_raw(X_BF: RigidTransform, dh: DHParameters, q_ref=None) -> list[np.ndarray]:
    """Controller angles (each wrapped into (-π, π]) of every analytic UR solution, up to 8."""
    check_pose(X_BF)
    _check_ur_structure(dh)
    d1, _, _, d4, d5, d6 = dh.d
    a2, a3 = dh.a[1], dh.a[2]
    T06 = X_BF.GetAsMatrix4()
    R06, p = T06[:3, :3], T06[:3, 3]
    p5 = p - d6 * R06[:, 2]  # wrist-2/wrist-3 axes intersection (DH origin 5)
    r_xy = math.hypot(p5[0], p5[1])
    if r_xy < abs(d4) or r_xy == 0.0:
        return []
    phi = math.atan2(p5[1], p5[0])
    psi = safe_acos(d4 / r_xy)
    theta_ref = None if q_ref is None else _ur_theta(as_q(q_ref), dh)
    out = []
    for theta1 in (phi + psi + math.pi / 2, phi - psi + math.pi / 2):
        T01 = _dh_matrix(theta1, d1, 0.0, dh.alpha[0])
        z1 = T01[:3, 2]
        row = z1 @ R06  # = (s5 c6, -s5 s6, c5): the z1 row of R_16
        c5 = max(-1.0, min(1.0, float(row[2])))
        for s5_sign in (1.0, -1.0):
            s5 = s5_sign * math.hypot(row[0], row[1])  # accurate near s5 = 0
            theta5 = math.atan2(s5, c5)
            if abs(s5) < WRIST_SINGULAR:
                theta6 = 0.0 if theta_ref is None else float(theta_ref[5])
            else:
                theta6 = math.atan2(-row[1] / s5, row[0] / s5)
            T46 = (_dh_matrix(theta5, d5, 0.0, dh.alpha[4])
                   @ _dh_matrix(theta6, d6, 0.0, dh.alpha[5]))
            T14 = np.linalg.inv(T01) @ T06 @ np.linalg.inv(T46)
            x, y = T14[0, 3], T14[1, 3]
            theta234 = math.atan2(T14[1, 0], T14[0, 0])
            c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
            acos3 = safe_acos(c3)
            if acos3 is None:
                continue
            for theta3 in (acos3, -acos3):
                theta2 = math.atan2(y, x) - math.atan2(a3 * math.sin(theta3),
                                                       a2 + a3 * math.cos(theta3))
                theta4 = theta234 - theta2 - theta3
                theta = np.array([theta1, theta2, theta3, theta4, theta5, theta6])
                out.append(wrap_pi(_ur_q(theta, dh)))
    return out


def ur_ik(X_BF: RigidTransform, dh: DHParameters = UR10E_DH, q_ref=None) -> list[IKSolution]:
    """All analytic IK solutions of a UR arm for flange pose ``X_BF`` (up to 8), with branches.

    Angles are wrapped into (-π, π] [rad] and **not** checked against joint limits (see
    :meth:`ArmKinematics.ik_all`). At the wrist singularity (sin θ5 = 0) θ6 is taken from
    ``q_ref`` (or 0). An unreachable pose gives an empty list.
    """
    return [IKSolution(q, ur_branch(q, dh)) for q in ur_ik_raw(X_BF, dh, q_ref)]


def ur_arm_points(q, dh: DHParameters):
    frames = _ur_frames(q, dh)
    x1 = frames[1][:3, 0]
    h = -np.array([x1[0], x1[1], 0.0])  # UR arm points along -x1 at q = 0
    h /= np.linalg.norm(h)
    shoulder, elbow, wrist = frames[1][:3, 3], frames[2][:3, 3], frames[3][:3, 3]
    wrist_centre = frames[5][:3, 3]
    return h, shoulder, elbow, wrist, wrist_centre


def ur_branch(q, dh: DHParameters) -> str:
    q = as_q(q)
    return branch_label(*ur_arm_points(q, dh), q5=float(q[4]))


def ur_axes(q, dh: DHParameters):
    frames = _ur_frames(q, dh)
    axes = np.array([frames[i][:3, 2] for i in range(6)]) * np.asarray(dh.sign, float)[:, None]
    points = np.array([frames[i][:3, 3] for i in range(6)])
    return axes, points, frames[6][:3, 3]




def ur_fk_batch(Q: np.ndarray, dh: DHParameters = UR10E_DH) -> np.ndarray:
    """Flange poses ``X_BF`` as (n, 4, 4) for controller angles ``Q`` (n, 6) [rad] (vectorised).

    Same chain as :func:`ur_fk` (``Rz(θ) Tz(d) Tx(a) Rx(α)`` per joint), evaluated column by
    column on (3, n) arrays: with ``u = c₀ cθ + c₁ sθ`` and ``w = c₁ cθ − c₀ sθ`` the new
    columns are ``(u, w cα + c₂ sα, c₂ cα − w sα, a u + d c₂ + c₃)``.
    """
    Q = np.atleast_2d(np.asarray(Q, float))
    theta = Q * np.asarray(dh.sign, float) + np.asarray(dh.theta_offset, float)
    n = len(Q)
    ct, st = np.cos(theta).T, np.sin(theta).T  # (6, n)
    c0 = np.zeros((3, n))
    c1 = np.zeros((3, n))
    c2 = np.zeros((3, n))
    c3 = np.zeros((3, n))
    c0[0], c1[1], c2[2] = 1.0, 1.0, 1.0
    for i in range(6):
        ca, sa = math.cos(dh.alpha[i]), math.sin(dh.alpha[i])
        u = c0 * ct[i] + c1 * st[i]
        w = c1 * ct[i] - c0 * st[i]
        if dh.a[i] != 0.0:
            c3 = c3 + dh.a[i] * u
        if dh.d[i] != 0.0:
            c3 = c3 + dh.d[i] * c2
        if dh.alpha[i] == 0.0:  # cα = 1, sα = 0 exactly
            c0, c1 = u, w
        else:
            c0, c1, c2 = u, w * ca + c2 * sa, c2 * ca - w * sa
    T = np.zeros((n, 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = c0.T, c1.T, c2.T, c3.T
    T[:, 3, 3] = 1.0
    return T


def ur_fk_jacobian(q: np.ndarray, dh: DHParameters) -> tuple[np.ndarray, np.ndarray]:
    """``(X_BF 4×4, J 6×6)`` of a UR arm in scalar arithmetic (same chain and Jacobian as
    :func:`_ur_frames` / :func:`ur_axes`; ≈ 4× faster for one configuration).

    Per joint, with ``u = c₀ cθ + c₁ sθ`` and ``w = c₁ cθ − c₀ sθ`` (columns of the current
    DH frame in B), the next frame's columns are ``(u, w cα + c₂ sα, c₂ cα − w sα,
    a u + d c₂ + c₃)``."""
    sign = dh.sign
    theta = (q * np.asarray(sign, float) + np.asarray(dh.theta_offset, float)).tolist()
    x0, y0, z0 = 1.0, 0.0, 0.0  # column 0 (x axis)
    x1, y1, z1 = 0.0, 1.0, 0.0  # column 1
    x2, y2, z2 = 0.0, 0.0, 1.0  # column 2 (z axis = joint axis up to the sign)
    x3, y3, z3 = 0.0, 0.0, 0.0  # origin
    axes, points = [], []
    for i in range(6):
        s = sign[i]
        axes.append((x2 * s, y2 * s, z2 * s))
        points.append((x3, y3, z3))
        ct, st = math.cos(theta[i]), math.sin(theta[i])
        ca, sa = math.cos(dh.alpha[i]), math.sin(dh.alpha[i])
        a, d = dh.a[i], dh.d[i]
        ux, uy, uz = x0 * ct + x1 * st, y0 * ct + y1 * st, z0 * ct + z1 * st
        wx, wy, wz = x1 * ct - x0 * st, y1 * ct - y0 * st, z1 * ct - z0 * st
        x3, y3, z3 = a * ux + d * x2 + x3, a * uy + d * y2 + y3, a * uz + d * z2 + z3
        x0, y0, z0 = ux, uy, uz
        x1, y1, z1, x2, y2, z2 = (wx * ca + x2 * sa, wy * ca + y2 * sa, wz * ca + z2 * sa,
                                  x2 * ca - wx * sa, y2 * ca - wy * sa, z2 * ca - wz * sa)
    rows = []
    for i in range(6):
        ax, ay, az = axes[i]
        px, py, pz = points[i]
        dx, dy, dz = x3 - px, y3 - py, z3 - pz
        rows.append((ax, ay, az, ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx))
    J = np.array(rows).T
    T = np.array([[x0, x1, x2, x3], [y0, y1, y2, y3], [z0, z1, z2, z3], [0.0, 0.0, 0.0, 1.0]])
    return T, J
