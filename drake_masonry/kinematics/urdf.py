"""Drake URDFs of arms written from their kinematics: joints from the analytic chain at q = 0,
primitive collision cylinders around each link, inertias from the shapes at uniform density.

Frames: ``base_link`` = the controller's base frame B; ``link_i`` sits on joint i's axis with
B's orientation at q = 0; ``flange`` = F (tool0). Joint angles ``joint_1`` … ``joint_6`` are the
controller's (same zero, same direction). Units: m, kg, kg m², rad, rad/s.

``write_models(models_dir)`` regenerates the generated arm models (URDF + ``*.dmd.yaml``);
the UR10e and IRB 4600 files in ``models/`` are hand-tuned and not written by it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.base import ArmKinematics
from drake_masonry.kinematics.opw import OPWKinematics
from drake_masonry.kinematics.ur import URKinematics

#: Generated arm models → (total arm mass [kg] from the manufacturer's data sheet, colour).
GENERATED = {
    "ur3e": (11.2, "0.45 0.62 0.80 1"),
    "ur5e": (20.6, "0.45 0.62 0.80 1"),
    "ur16e": (33.5, "0.45 0.62 0.80 1"),
    "ur20": (64.0, "0.45 0.62 0.80 1"),
    "ur30": (63.5, "0.45 0.62 0.80 1"),
    "kr120_r2700": (1049.0, "0.96 0.47 0.07 1"),
}


@dataclass(frozen=True)
class Cylinder:
    """A collision cylinder from ``p_a`` to ``p_b`` [m] (in B at q = 0) of ``radius`` [m]."""

    p_a: np.ndarray
    p_b: np.ndarray
    radius: float

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p_b - self.p_a))

    def rotation(self) -> np.ndarray:
        """R_BC: the cylinder's z along its axis."""
        z = (self.p_b - self.p_a) / self.length
        x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        return np.column_stack([x, np.cross(z, x), z])


def _segment(p, axis, length: float, radius: float) -> Cylinder:
    """A cylinder of ``length`` centred at ``p`` along ``axis``."""
    p, axis = np.asarray(p, float), np.asarray(axis, float)
    half = 0.5 * length * axis / np.linalg.norm(axis)
    return Cylinder(p - half, p + half, radius)


def _zero_chain(arm: ArmKinematics):
    """Joint axes (6, 3), points on them (6, 3) and the flange pose (4, 4) at q = 0, in B."""
    X_BF, axes, points = arm.joint_frames(np.zeros(6))
    return np.array(axes), np.array(points), X_BF


def _ur_shapes(arm: URKinematics, axes, points, p_F):
    """Per link (base, 1…6) the cylinders of a UR arm, sized like the UR10e's (× d5 / 0.11985):
    each link a body from its DH origin to the next and a housing on the next joint's axis."""
    k = arm.params.d[4] / 0.11985
    origin = [points[i] for i in range(6)] + [p_F]  # DH origins 0…6 at q = 0
    origin[0] = np.array([0.0, 0.0, 0.09 * k])  # the shoulder column starts clear of the base
    body = [0.075, 0.055, 0.045, 0.045, 0.045, 0.04]  # radii [m] at UR10e size
    housing = [(0.075, 0.18), (0.065, 0.15), (0.045, 0.10), (0.045, 0.09),
               (0.045, 0.09)]  # (radius, length) [m] at UR10e size
    links = [[Cylinder(np.zeros(3), np.array([0.0, 0.0, 0.08 * k]), 0.09 * k)]]
    for i in range(6):
        shapes = []
        if np.linalg.norm(origin[i + 1] - origin[i]) > 1e-9:
            shapes.append(Cylinder(origin[i], origin[i + 1], body[i] * k))
        if i < 5:
            r, length = housing[i]
            shapes.append(_segment(origin[i + 1], axes[i + 1], length * k, r * k))
        links.append(shapes)
    return links


def _opw_shapes(arm: OPWKinematics, axes, points, p_F):
    """Per link (base, 1…6) the cylinders of an OPW arm, sized like the IRB 4600's (× c2 / 1.095).

    The forearm cylinder stops short of the elbow and wrist housings so that non-adjacent links
    keep clear when the arm folds to 90°."""
    p = arm.params
    k = p.c2 / 1.095
    shoulder, elbow, c = points[1], points[2], points[3]
    p4 = c - axes[3] * float(np.dot(c - elbow, axes[3]))  # axis 4 point next to the elbow
    fore = (c - p4) / np.linalg.norm(c - p4)  # along the forearm, towards the wrist
    column_top = np.array([0.0, 0.0, shoulder[2]])
    flange_dir = (p_F - c) / max(np.linalg.norm(p_F - c), 1e-9)
    return [
        [Cylinder(np.zeros(3), np.array([0.0, 0.0, 0.2 * k]), 0.3 * k)],
        [Cylinder(np.array([0.0, 0.0, 0.2 * k]), column_top, 0.22 * k),
         Cylinder(column_top, shoulder, 0.18 * k), _segment(shoulder, axes[1], 0.45 * k, 0.2 * k)],
        [Cylinder(shoulder, elbow, 0.14 * k), _segment(elbow, axes[2], 0.40 * k, 0.18 * k)],
        [Cylinder(elbow, p4 + fore * 0.18 * k, 0.16 * k)],
        [Cylinder(p4 + fore * 0.35 * k, c - fore * 0.25 * k, 0.12 * k)],
        [_segment(c, axes[4], 0.26 * k, 0.11 * k)],
        [Cylinder(c + flange_dir * 0.12 * k, p_F, 0.08 * k)],
    ]


def _num(x: float) -> str:
    x = 0.0 if abs(x) < 1e-12 else float(x)
    return f"{x:.12g}"


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _rpy(R: np.ndarray) -> str:
    """Roll-pitch-yaw [rad]; an angle within 1e-12 of ±π is written as +π (its sign would only
    follow the round-off of the chain)."""
    rpy = RollPitchYaw(RotationMatrix(R)).vector()
    return _vec([math.pi if abs(abs(a) - math.pi) < 1e-12 else a for a in rpy])


def _inertial(shapes: list[Cylinder], origin: np.ndarray, mass: float) -> str:
    """``<inertial>`` of ``mass`` spread over ``shapes`` at uniform density, about the COM."""
    vol = np.array([math.pi * s.radius ** 2 * s.length for s in shapes])
    masses = mass * vol / vol.sum()
    centres = np.array([0.5 * (s.p_a + s.p_b) for s in shapes])
    com = masses @ centres / mass
    inertia = np.zeros((3, 3))
    for s, m, p in zip(shapes, masses, centres):
        r, length = s.radius, s.length
        I_C = np.diag([m * (3 * r * r + length * length) / 12] * 2 + [m * r * r / 2])
        R = s.rotation()
        dp = p - com
        inertia += R @ I_C @ R.T + m * (dp @ dp * np.eye(3) - np.outer(dp, dp))
    inertia[np.abs(inertia) < 1e-12 * np.abs(inertia).max()] = 0.0  # round-off of the chain
    (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = inertia + 0.0  # no "-0"
    return (f'    <inertial>\n      <origin xyz="{_vec(com - origin)}" rpy="0 0 0"/>\n'
            f'      <mass value="{_num(mass)}"/>\n'
            f'      <inertia ixx="{ixx:.6g}" ixy="{ixy:.6g}" ixz="{ixz:.6g}" iyy="{iyy:.6g}" '
            f'iyz="{iyz:.6g}" izz="{izz:.6g}"/>\n    </inertial>\n')


def _link(name: str, shapes: list[Cylinder], origin: np.ndarray, mass: float, rgba: str) -> str:
    out = [f'  <link name="{name}">\n', _inertial(shapes, origin, mass)]
    for j, s in enumerate(shapes):
        pose = f'<origin xyz="{_vec(0.5 * (s.p_a + s.p_b) - origin)}" rpy="{_rpy(s.rotation())}"/>'
        geometry = (f'<geometry><cylinder radius="{_num(s.radius)}" '
                    f'length="{_num(s.length)}"/></geometry>')
        out.append(f'    <visual name="{name}_visual_{j}">\n      {pose}\n      {geometry}\n'
                   f'      <material name="{name}_colour"><color rgba="{rgba}"/></material>\n'
                   f'    </visual>\n')
        out.append(f'    <collision name="{name}_collision_{j}">\n      {pose}\n'
                   f'      {geometry}\n    </collision>\n')
    out.append("  </link>\n")
    return "".join(out)


def _joint(i: int, arm: ArmKinematics, xyz, axis) -> str:
    parent = "base_link" if i == 0 else f"link_{i}"
    return (f'  <joint name="{arm.joint_names[i]}" type="revolute">\n'
            f'    <parent link="{parent}"/>\n    <child link="link_{i + 1}"/>\n'
            f'    <origin xyz="{_vec(xyz)}" rpy="0 0 0"/>\n    <axis xyz="{_vec(axis)}"/>\n'
            f'    <limit lower="{float(arm.lower[i])!r}" upper="{float(arm.upper[i])!r}" '
            f'velocity="{float(arm.velocity_limits[i])!r}" effort="1000"/>\n  </joint>\n')


def arm_urdf(arm: ArmKinematics, mass: float, rgba: str = "0.6 0.6 0.6 1") -> str:
    """URDF text of ``arm`` (its kinematics and limits) with ``mass`` [kg] over the links.

    Effort limits are placeholders (1000 N m; unused by planning). Masses per link follow the
    shapes' volumes; visual = collision geometry.
    """
    axes, points, X_BF = _zero_chain(arm)
    p_F = X_BF[:3, 3]
    shapes = (_ur_shapes if isinstance(arm, URKinematics) else _opw_shapes)(
        arm, axes, points, p_F)
    origins = [np.zeros(3)] + [points[i] for i in range(6)]
    vol = np.array([sum(math.pi * s.radius ** 2 * s.length for s in link) for link in shapes])
    masses = mass * vol / vol.sum()
    params = ", ".join(f"{k} {_num(v) if isinstance(v, float) else v}"
                       for k, v in vars(arm.params).items())
    out = ['<?xml version="1.0"?>\n<!--\n',
           f"  {arm.name}: generated by drake_masonry.kinematics.urdf (do not edit; edit the\n"
           "  parameters and regenerate with drake_masonry.kinematics.urdf.write_models).\n",
           f"  Kinematic parameters: {params}.\n",
           "  Frames: base_link = the controller's base frame; link_i on joint i's axis with the\n"
           "  base orientation at q = 0; flange = tool0. Joint angles = the controller's.\n",
           f"  Units: m, kg, kg m^2, rad, rad/s. Arm mass {_num(mass)} kg (data sheet) spread\n"
           "  over primitive cylinders at uniform density; visual = collision. Effort:\n"
           "  placeholder.\n",
           f'-->\n<robot name="{arm.name}">\n']
    out.append(_link("base_link", shapes[0], origins[0], masses[0], rgba))
    for i in range(6):
        out.append(_link(f"link_{i + 1}", shapes[i + 1], origins[i + 1], masses[i + 1], rgba))
        out.append(_joint(i, arm, origins[i + 1] - origins[i], axes[i]))
    out.append('  <link name="flange"/>\n  <joint name="flange_joint" type="fixed">\n'
               '    <parent link="link_6"/>\n    <child link="flange"/>\n'
               f'    <origin xyz="{_vec(p_F - origins[6])}" rpy="{_rpy(X_BF[:3, :3])}"/>\n'
               "  </joint>\n</robot>\n")
    return "".join(out)


def arm_directives(name: str, package: str = "drake_masonry_models") -> str:
    """Model directives (``*.dmd.yaml``) that weld the arm's ``base_link`` to the world."""
    return (f"# {name} alone, base_link (the controller's base frame) welded to the world at\n"
            "# identity. Generated by drake_masonry.kinematics.urdf.\n"
            "# Frames: world W = robot base B. Units: translation [m], rotation [deg].\n"
            f"directives:\n- add_model:\n    name: {name}\n"
            f"    file: package://{package}/{name}/{name}.urdf\n"
            f"- add_weld:\n    parent: world\n    child: {name}::base_link\n    X_PC:\n"
            "      translation: [0, 0, 0]\n      rotation: !Rpy { deg: [0, 0, 0] }\n")


def write_models(models_dir: str | Path) -> list[Path]:
    """Write ``<name>/<name>.urdf`` and ``<name>/<name>.dmd.yaml`` of every :data:`GENERATED`
    arm into ``models_dir``; returns the paths written."""
    out = []
    for name, (mass, rgba) in GENERATED.items():
        folder = Path(models_dir) / name
        folder.mkdir(parents=True, exist_ok=True)
        for path, text in ((folder / f"{name}.urdf", arm_urdf(arm_kinematics(name), mass, rgba)),
                           (folder / f"{name}.dmd.yaml", arm_directives(name))):
            path.write_text(text)
            out.append(path)
    return out
