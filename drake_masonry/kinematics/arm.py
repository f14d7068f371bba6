"""The arms drake_masonry knows: kinematics plus limits of each shipped model, and the arm of a
cell's ``robot:`` block (a shipped model, or an OPW arm from its ``opw`` parameter block).

Frames: B base, F flange. Units: m, rad; limits in rad, rad/s, rad/s², rad/s³ (tables below in
degrees, converted once).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from drake_masonry.kinematics.base import ArmKinematics
from drake_masonry.kinematics.common import DEG
from drake_masonry.kinematics.opw import IRB4600_OPW, KR120_R2700_OPW, OPWKinematics, OPWParameters
from drake_masonry.kinematics.ur import UR_DH, URKinematics
from drake_masonry.spec.errors import InputError

JOINT_NAMES = tuple(f"joint_{i}" for i in range(1, 7))


def _deg(values) -> np.ndarray:
    return np.asarray(values, dtype=float) * DEG


#: UR joint speeds [deg/s] (base, shoulder, elbow, wrist 1–3) from each arm's Universal Robots
#: technical specification sheet.
UR_SPEEDS_DEG = {
    "ur3e": (180, 180, 180, 360, 360, 360),
    "ur5e": (180, 180, 180, 180, 180, 180),
    "ur10e": (120, 120, 180, 180, 180, 180),
    "ur16e": (120, 120, 180, 180, 180, 180),
    "ur20": (120, 120, 150, 210, 210, 210),
    "ur30": (120, 120, 120, 210, 210, 210),
}


def make_ur(name: str) -> URKinematics:
    """A UR arm of :data:`~drake_masonry.kinematics.ur.UR_DH` with its datasheet limits.

    Position: ±360° per joint (technical specifications), the elbow limited to ±180° as in
    Universal Robots' ROS description (beyond that the forearm folds through the upper arm;
    UR3e wrist 3 "infinite" is modelled as ±360°). Acceleration: UR publishes no per-joint
    figure; 4 rad/s² (base, shoulder) and 6 rad/s² (elbow, wrists) are conservative planning
    defaults. Jerk: 10 × acceleration (default).
    """
    acc = np.array([4.0, 4.0, 6.0, 6.0, 6.0, 6.0])
    upper = _deg([360, 360, 180, 360, 360, 360])
    return URKinematics(name=name, joint_names=JOINT_NAMES, lower=-upper, upper=upper,
                        velocity_limits=_deg(UR_SPEEDS_DEG[name]), acceleration_limits=acc,
                        jerk_limits=10.0 * acc, params=UR_DH[name])


def make_opw(name: str, params: OPWParameters, lower_deg, upper_deg, speed_deg,
             acceleration=(3.0, 3.0, 3.0, 6.0, 6.0, 6.0)) -> OPWKinematics:
    """An OPW arm from its parameters, position limits [deg], speeds [deg/s] and accelerations
    [rad/s²] (default 3 rad/s² for axes 1–3 and 6 rad/s² for the wrist: industrial arms publish
    no figure). Jerk: 10 × acceleration."""
    acc = np.asarray(acceleration, float)
    return OPWKinematics(name=name, joint_names=JOINT_NAMES, lower=_deg(lower_deg),
                         upper=_deg(upper_deg), velocity_limits=_deg(speed_deg),
                         acceleration_limits=acc, jerk_limits=10.0 * acc, params=params)


def _make_irb4600() -> OPWKinematics:
    # ABB IRB 4600 product specification (3HAC032885-001), 4600-40/2.55: axis ranges and speeds.
    return make_opw("irb4600", IRB4600_OPW, [-180, -90, -180, -400, -125, -400],
                    [180, 150, 75, 400, 120, 400], [175, 175, 175, 250, 250, 360])


def _make_kr120_r2700() -> OPWKinematics:
    # KUKA KR QUANTEC data sheet, KR 120 R2700-2: axis ranges (A2 -140°…-5°, A3 -120°…+168°) and
    # speeds with rated payload.
    return make_opw("kr120_r2700", KR120_R2700_OPW, [-185, -140, -120, -350, -125, -350],
                    [185, -5, 168, 350, 125, 350], [136, 130, 120, 292, 258, 284])


#: Shipped arm model name → factory (each call builds a fresh object).
ARMS: dict[str, Callable[[], ArmKinematics]] = {
    **{name: (lambda n=name: make_ur(n)) for name in UR_DH},
    "irb4600": _make_irb4600,
    "kr120_r2700": _make_kr120_r2700,
}


def arm_kinematics(name: str) -> ArmKinematics:
    """Kinematics of a shipped arm (a key of :data:`ARMS`; same limits as its URDF)."""
    try:
        return ARMS[name]()
    except KeyError:
        raise InputError(f"unknown arm {name!r}; known: {', '.join(sorted(ARMS))}") from None


def robot_arm(robot) -> ArmKinematics:
    """The arm of a cell's ``robot:`` block (:class:`~drake_masonry.spec.cell.RobotSpec`): the
    shipped model named by ``robot.model``, or with ``model: opw`` the OPW arm of ``robot.opw``
    (angles there in degrees; default accelerations as :func:`make_opw`)."""
    if robot.model != "opw":
        return arm_kinematics(robot.model)
    o = robot.opw
    params = OPWParameters(a1=o.a1, a2=o.a2, b=o.b, c1=o.c1, c2=o.c2, c3=o.c3, c4=o.c4,
                           offsets=tuple(float(x) for x in np.deg2rad(o.offsets_deg)),
                           sign_corrections=tuple(o.sign_corrections))
    return make_opw(o.name, params, o.lower_deg, o.upper_deg, o.velocity_deg)
