"""OPW arms (ortho-parallel base, spherical wrist; e.g. ABB IRB 4600): forward kinematics,
the closed-form inverse (all 8 branches) and batched FK.

Frames: B base, F flange. Units: m, rad.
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
    rot_batch,
    rot_y,
    rot_z,
    safe_acos,
    wrap_pi,
)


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


#: ABB IRB 4600-40/2.55. ABB axis 3 is zero with the upper arm horizontal, the OPW model's θ3 is
#: zero with it vertical: θ3 = q3 + π/2 (``offsets[2] = -π/2``, as opw_kinematics' ABB IRB 2400
#: set). All axis directions agree with ABB's (sign corrections +1): 1 about +z, 2 and 3 about +y
#: (q2 > 0 tilts the lower arm forward, q3 > 0 tilts the upper arm down), 4 about the forearm,
#: 5 about +y, 6 about the flange normal — as in ROS-Industrial ``abb_irb4600_support``.
IRB4600_OPW = OPWParameters(
    a1=0.175, a2=-0.175, b=0.0, c1=0.495, c2=1.095, c3=1.271, c4=0.135,
    offsets=(0.0, 0.0, -math.pi / 2, 0.0, 0.0, 0.0),
    sign_corrections=(1, 1, 1, 1, 1, 1),
)


def _opw_theta(q: np.ndarray, opw: OPWParameters) -> np.ndarray:
    return np.asarray(opw.sign_corrections, float) * q - np.asarray(opw.offsets, float)


def _opw_q(theta: np.ndarray, opw: OPWParameters) -> np.ndarray:
    return (np.asarray(theta, float) + np.asarray(opw.offsets, float)) * np.asarray(
        opw.sign_corrections, float)


def opw_chain(q, opw: OPWParameters):
    """Model angles, R_0c (arm), R_0e (flange), wrist centre c, flange origin u, all in B."""
    t = _opw_theta(as_q(q), opw)
    psi3 = math.atan2(opw.a2, opw.c3)
    k = math.hypot(opw.a2, opw.c3)
    cx1 = opw.c2 * math.sin(t[1]) + k * math.sin(t[1] + t[2] + psi3) + opw.a1
    cz1 = opw.c2 * math.cos(t[1]) + k * math.cos(t[1] + t[2] + psi3)
    c = rot_z(t[0]) @ np.array([cx1, opw.b, cz1]) + np.array([0.0, 0.0, opw.c1])
    R_0c = rot_z(t[0]) @ rot_y(t[1] + t[2])
    R_0e = R_0c @ rot_z(t[3]) @ rot_y(t[4]) @ rot_z(t[5])
    u = c + opw.c4 * R_0e[:, 2]
    return t, R_0c, R_0e, c, u


def opw_fk(q, opw: OPWParameters = IRB4600_OPW) -> RigidTransform:
    """Flange pose ``X_BF`` of an OPW arm at controller angles ``q`` [rad], (6,). Pure numpy."""
    _, _, R_0e, _, u = opw_chain(q, opw)
    return homogeneous(R_0e, u)


def opw_fk_batch(Q: np.ndarray, opw: OPWParameters = IRB4600_OPW) -> np.ndarray:
    """Flange poses ``X_BF`` as (n, 4, 4) for controller angles ``Q`` (n, 6) [rad] (vectorised)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    t = Q * np.asarray(opw.sign_corrections, float) - np.asarray(opw.offsets, float)
    psi3 = math.atan2(opw.a2, opw.c3)
    k = math.hypot(opw.a2, opw.c3)
    cx1 = opw.c2 * np.sin(t[:, 1]) + k * np.sin(t[:, 1] + t[:, 2] + psi3) + opw.a1
    cz1 = opw.c2 * np.cos(t[:, 1]) + k * np.cos(t[:, 1] + t[:, 2] + psi3)
    Rz1 = rot_batch("z", t[:, 0])
    local = np.stack([cx1, np.full_like(cx1, opw.b), cz1], axis=1)
    c = np.einsum("nij,nj->ni", Rz1, local) + np.array([0.0, 0.0, opw.c1])
    R_0c = Rz1 @ rot_batch("y", t[:, 1] + t[:, 2])
    R_0e = R_0c @ rot_batch("z", t[:, 3]) @ rot_batch("y", t[:, 4]) @ rot_batch("z", t[:, 5])
    u = c + opw.c4 * R_0e[:, :, 2]
    T = np.zeros((len(Q), 4, 4))
    T[:, :3, :3] = R_0e
    T[:, :3, 3] = u
    T[:, 3, 3] = 1.0
    return T


def opw_ik_raw(X_BF: RigidTransform, opw: OPWParameters, q_ref=None) -> list[np.ndarray]:
    """Controller angles (each wrapped into (-π, π]) of every analytic OPW solution, up to 8."""
    check_pose(X_BF)
    T = X_BF.GetAsMatrix4()
    R, p = T[:3, :3], T[:3, 3]
    a1, a2, b, c1, c2, c3, c4 = opw.a1, opw.a2, opw.b, opw.c1, opw.c2, opw.c3, opw.c4
    c = p - c4 * R[:, 2]  # wrist centre
    rho2 = c[0] ** 2 + c[1] ** 2 - b * b
    if rho2 < 0.0:
        return []
    nx1 = math.sqrt(rho2) - a1
    base_angle = math.atan2(c[1], c[0])
    lateral = math.atan2(b, nx1 + a1)
    dz = c[2] - c1
    kappa2 = a2 * a2 + c3 * c3
    psi3 = math.atan2(a2, c3)
    theta_ref = None if q_ref is None else _opw_theta(as_q(q_ref), opw)
    out = []
    # Shoulder front (reach nx1) and back (reach nx1 + 2 a1, axis 1 turned by π).
    for theta1, reach, sgn in ((base_angle - lateral, nx1, 1.0),
                               (base_angle + lateral - math.pi, nx1 + 2.0 * a1, -1.0)):
        s2 = math.hypot(reach, dz)
        if s2 == 0.0:
            continue
        acos2 = safe_acos((s2 * s2 + c2 * c2 - kappa2) / (2.0 * s2 * c2))
        acos3 = safe_acos((s2 * s2 - c2 * c2 - kappa2) / (2.0 * c2 * math.sqrt(kappa2)))
        if acos2 is None or acos3 is None:
            continue
        aim = math.atan2(reach, dz)
        for theta2, theta3 in ((sgn * aim - acos2, acos3 - psi3),
                               (sgn * aim + acos2, -acos3 - psi3)):
            R_0c = rot_z(theta1) @ rot_y(theta2 + theta3)
            R_ce = R_0c.T @ R  # = Rz(θ4) Ry(θ5) Rz(θ6)
            m = max(-1.0, min(1.0, float(R_ce[2, 2])))
            for s5_sign in (1.0, -1.0):
                s5 = s5_sign * math.hypot(R_ce[0, 2], R_ce[1, 2])  # accurate near s5 = 0
                theta5 = math.atan2(s5, m)
                if abs(s5) < WRIST_SINGULAR:
                    theta4 = 0.0 if theta_ref is None else float(theta_ref[3])
                    if m > 0.0:  # Rz(θ4 + θ6)
                        theta6 = math.atan2(R_ce[1, 0], R_ce[0, 0]) - theta4
                    else:  # Rz(θ4 - θ6) Ry(π)
                        theta6 = theta4 - math.atan2(-R_ce[0, 1], R_ce[1, 1])
                else:
                    theta4 = math.atan2(R_ce[1, 2] / s5, R_ce[0, 2] / s5)
                    theta6 = math.atan2(R_ce[2, 1] / s5, -R_ce[2, 0] / s5)
                theta = np.array([theta1, theta2, theta3, theta4, theta5, theta6])
                out.append(wrap_pi(_opw_q(theta, opw)))
    return out


def opw_ik(X_BF: RigidTransform, opw: OPWParameters = IRB4600_OPW, q_ref=None) -> list[IKSolution]:
    """All analytic IK solutions of an OPW arm for flange pose ``X_BF`` (up to 8), with branches.

    Angles are wrapped into (-π, π] [rad] and **not** checked against joint limits (see
    :meth:`ArmKinematics.ik_all`). At the wrist singularity θ4 is taken from ``q_ref`` (or 0).
    Branches out of reach (e.g. ``back`` when the lower arm cannot lean over) are omitted.
    """
    return [IKSolution(q, opw_branch(q, opw)) for q in opw_ik_raw(X_BF, opw, q_ref)]


def opw_arm_points(q, opw: OPWParameters):
    t, _, _, c, _ = opw_chain(q, opw)
    Rz1 = rot_z(t[0])
    h = Rz1[:, 0]  # OPW arms point along +x1 at q = 0
    shoulder = Rz1 @ np.array([opw.a1, opw.b, opw.c1])
    elbow = Rz1 @ np.array([opw.a1 + opw.c2 * math.sin(t[1]), opw.b,
                            opw.c1 + opw.c2 * math.cos(t[1])])
    return h, shoulder, elbow, c, c


def opw_branch(q, opw: OPWParameters) -> str:
    q = as_q(q)
    return branch_label(*opw_arm_points(q, opw), q5=float(q[4]))


def opw_axes(q, opw: OPWParameters):
    t, R_0c, R_0e, c, u = opw_chain(q, opw)
    Rz1 = rot_z(t[0])
    y1 = Rz1[:, 1]
    _, shoulder, elbow, _, _ = opw_arm_points(q, opw)
    R_04 = R_0c @ rot_z(t[3])
    axes = np.array([[0.0, 0.0, 1.0], y1, y1, R_0c[:, 2], R_04[:, 1], R_0e[:, 2]])
    axes *= np.asarray(opw.sign_corrections, float)[:, None]
    points = np.array([np.zeros(3), shoulder, elbow, c, c, c])
    return axes, points, u
