"""Systematic errors of one trial: the arm's absolute accuracy (a perturbed kinematic model),
the laser-mount (``X_TS``) calibration error, the pickup-platform height error and the laser's
linearity, as rigid error transforms at the cycle's nominal poses.

Frames: W world, B robot base, F flange, T TCP, S laser sensor, O brick. Units: m, rad.

A left error in W maps a commanded pose to the true one: ``X_WTtrue = E_WT · X_WTcmd`` with
``E_WT = X_WB · X_BTpert(q) · X_BTnom(q)⁻¹ · X_WB⁻¹``, ``q`` the nominal inverse of the
commanded pose and ``X_BT(q) = fk(q) · X_FT`` (nominal and perturbed arm). With the wall frame
taught at the first brick's release, ``E_ref⁻¹ · E_WT``. A laser measures from its true pose
``X_WStrue = E_WT · X_WT · X_TS · ΔX_TS`` while the controller reads the samples at
``X_WS = X_WT · X_TS``: every scanned point is ``D⁻¹ · p_true`` with ``D = X_WStrue · X_WS⁻¹``.

``E`` is evaluated once per trial at the nominal poses of each brick (the pickup scan, the grasp,
the release, the course-top scan over it), all in one batched forward kinematics, and applied to
the commanded pose, which differs from the nominal one by millimetres: the first-order error of
that is the gradient of ``E`` (≈ the parameter errors over the arm's size, 1e-4) times the
offset, about 1 µm (tested against the exact inverse + perturbed forward kinematics).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_masonry.kinematics.base import ArmKinematics
from drake_masonry.kinematics.opw import OPWKinematics
from drake_masonry.kinematics.tcp import CellTcp
from drake_masonry.kinematics.ur import URKinematics
from drake_masonry.sensing.raster import BRICK_PASS_ANGLE, course_top_raster, sensor_down
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import yaw_of
from drake_masonry.spec.tolerance import RobotAccuracy, ToleranceConfig
from drake_masonry.spec.wall import WallDesign

#: The nominal poses of each brick's cycle at which the arm's error is evaluated.
POSES = ("scan", "grasp", "release", "course")

#: Standard normals per trial for the kinematic parameters (the most any family uses: OPW's
#: 7 lengths + 6 joint zeros), so a trial's later draws do not depend on the arm.
N_KINEMATIC_DRAWS = 13

_UR_D, _UR_A = (0, 3, 4, 5), (1, 2)  # the nonzero lengths of a UR table


def perturbed_arm(arm: ArmKinematics, ra: RobotAccuracy, z: np.ndarray) -> ArmKinematics:
    """``arm`` with its link lengths and joint zeros perturbed by standard normals ``z``
    (:data:`N_KINEMATIC_DRAWS`) scaled by ``ra``'s σ: UR d1, d4, d5, d6, a2, a3 then the six
    joint zeros; OPW a1, a2, b, c1, c2, c3, c4 then the six joint zeros."""
    s_l, s_q = ra.sigma_length, math.radians(ra.sigma_joint_offset_deg)
    p = arm.params
    if isinstance(arm, URKinematics):
        d, a = np.array(p.d), np.array(p.a)
        d[list(_UR_D)] += s_l * z[:4]
        a[list(_UR_A)] += s_l * z[4:6]
        new = dataclasses.replace(p, d=tuple(d), a=tuple(a),
                                  theta_offset=tuple(np.array(p.theta_offset) + s_q * z[6:12]))
    elif isinstance(arm, OPWKinematics):
        names = ("a1", "a2", "b", "c1", "c2", "c3", "c4")
        new = dataclasses.replace(
            p, **{n: getattr(p, n) + s_l * float(z[i]) for i, n in enumerate(names)},
            offsets=tuple(np.array(p.offsets) + s_q * z[7:13]))
    else:
        raise InputError(f"robot_accuracy: no perturbed model for a {type(arm).__name__}")
    return dataclasses.replace(arm, params=new)


def _matrices(X: list[RigidTransform]) -> np.ndarray:
    return np.array([x.GetAsMatrix4() for x in X])


def inverse_transforms(T: np.ndarray) -> np.ndarray:
    """Inverses of rigid transforms ``T`` (..., 4, 4)."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def small_rotation(angles: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of roll, pitch, yaw ``angles`` [rad]."""
    return RollPitchYaw(*map(float, angles)).ToRotationMatrix().matrix()


# ------------------------------------------------------------------------- nominal poses
@dataclass(frozen=True)
class NominalPoses:
    """The cycle's nominal TCP poses per brick (build order) and their joint angles.

    Attributes:
      X_WT: (4, n, 4, 4) TCP poses for :data:`POSES`.
      X_WS: (2, n, 4, 4) sensor poses of the ``scan`` and ``course`` poses.
      q: (4 · n, 6) [rad] nominal inverse (:func:`_nominal_ik`), rows ordered like
        ``X_WT.reshape(-1, 4, 4)``.
    """

    X_WT: np.ndarray
    X_WS: np.ndarray
    q: np.ndarray

    @classmethod
    def of(cls, wall: WallDesign, cell: Workcell) -> NominalPoses:
        """Raises:
          InputError: a pose with no joint solution within the limits (named brick)."""
        bricks = wall.in_build_order()
        X_OT = cell.tool.X_OT.to_rigid_transform()
        X_TS = cell.tool.laser.X_TS.to_rigid_transform()
        wd = cell.tool.laser.working_distance
        course_R = {c: course_top_raster([(b.X_WOdesign, b.size) for b in wall.course(c)],
                                         wd)[0][0].rotation() for c in {b.course for b in bricks}}
        X_WS_scan, X_WS_course, grasp, release = [], [], [], []
        up = np.array([0.0, 0.0, wd])
        for b in bricks:
            X_pick = cell.pickup_pose(b.size[2], length=b.size[0])
            grasp.append(X_pick @ X_OT)
            release.append(b.X_WOdesign @ X_OT)
            R_scan = sensor_down(yaw_of(X_pick.rotation()) + BRICK_PASS_ANGLE)
            X_WS_scan.append(_facing(R_scan, X_pick.translation() + up, X_TS, grasp[-1]))
            X_WS_course.append(_facing(course_R[b.course], b.X_WOdesign.translation() + up,
                                       X_TS, release[-1]))
        X_WS = np.stack([_matrices(X_WS_scan), _matrices(X_WS_course)])
        X_ST = X_TS.inverse().GetAsMatrix4()
        X_WT = np.stack([X_WS[0] @ X_ST, _matrices(grasp), _matrices(release), X_WS[1] @ X_ST])
        return cls(X_WT, X_WS, _nominal_ik(cell, X_WT, [b.id for b in bricks]))


def _facing(R_WS: RotationMatrix, p_WS: np.ndarray, X_TS: RigidTransform,
            X_WTnear: RigidTransform) -> RigidTransform:
    """The sensor pose at ``p_WS`` with the beam of ``R_WS``, turned by 0 or π about the beam
    (the same raster for a 1D laser), whichever puts the TCP's yaw nearer ``X_WTnear``'s (the
    arm turns its wrist least between the scan and the grasp or release)."""
    def turn(a: float) -> float:
        R_WT = R_WS @ RotationMatrix.MakeZRotation(a) @ X_TS.rotation().inverse()
        return abs(math.remainder(yaw_of(R_WT) - yaw_of(X_WTnear.rotation()), 2 * math.pi))
    a = min((0.0, math.pi), key=turn)
    return RigidTransform(R_WS @ RotationMatrix.MakeZRotation(a), p_WS)


def _nominal_ik(cell: Workcell, X_WT: np.ndarray, ids: list[str]) -> np.ndarray:
    """Joint angles (4 · n, 6) [rad] of the poses ``X_WT`` (4, n, 4, 4): the grasp and the
    release nearest the home configuration, the pickup scan nearest the grasp and the
    course-top scan nearest the release (the arm moves between them without changing
    branch)."""
    tcp = CellTcp.of(cell)
    X_BW = tcp.X_WB.inverse().GetAsMatrix4()
    X_TF = tcp.X_FT.inverse().GetAsMatrix4()
    q = np.empty(X_WT.shape[:2] + (6,))
    order = (("grasp", "home"), ("release", "home"), ("scan", "grasp"), ("course", "release"))
    for kind, ref in order:
        i = POSES.index(kind)
        for k, bid in enumerate(ids):
            q_ref = cell.robot.q_home if ref == "home" else q[POSES.index(ref), k]
            sols = tcp.arm.ik_all(RigidTransform(X_BW @ X_WT[i, k] @ X_TF), q_ref)
            if not sols:
                raise InputError(f"robot_accuracy: the {kind} pose of brick '{bid}' has no "
                                 "joint solution within the limits")
            q[i, k] = sols[0].q
    return q.reshape(-1, 6)


# ---------------------------------------------------------------------------- one trial
@dataclass(frozen=True)
class TrialErrors:
    """The systematic errors of one trial at the nominal poses.

    Attributes:
      E: (4, n, 4, 4) left errors ``E_WT`` in W per :data:`POSES` and brick.
      D_inv: (2, n, 4, 4) inverses of the sensor-pose errors ``D`` of the ``scan`` and
        ``course`` poses: what a scanned point is read as, ``D⁻¹ · p_true``.
      platform: error [m] of the pickup platform top the controller uses (believed − true):
        the platform is calibrated with the laser from the first pickup scan pose (so it
        carries that pose's ``D``), with a further ``platform_height_sigma`` error.
      linearity_phase: phase [rad] of the laser's linearity curve.
    """

    E: np.ndarray
    D_inv: np.ndarray
    platform: float
    linearity_phase: float

    def tcp(self, kind: str, k: int, X_WTcmd: RigidTransform) -> RigidTransform:
        """True TCP pose for the command ``X_WTcmd`` of brick ``k``'s ``kind`` pose, the
        error's rotation reduced to its yaw: the fingers seat the brick flat on the platform
        and on the bed (the tilt, ≈ σ_joint, is dropped, as the held brick's)."""
        E = self.E[POSES.index(kind), k]
        R = RotationMatrix.MakeZRotation(math.atan2(E[1, 0], E[0, 0])) @ X_WTcmd.rotation()
        return RigidTransform(R, E[:3, :3] @ X_WTcmd.translation() + E[:3, 3])

    def read(self, kind: str, k) -> np.ndarray:
        """``D⁻¹`` (4, 4) of brick ``k``'s ``scan`` or ``course`` pose (``k`` an index or an
        index array → (m, 4, 4))."""
        return self.D_inv[("scan", "course").index(kind), k]


class AccuracyModel:
    """The systematic errors of a wall's trials in a cell under ``cfg``.

    Args:
      wall, cell: the design and the work cell (the arm, its base, the tool's ``X_FT``,
        ``X_OT`` and ``X_TS``).
      cfg: ``robot_accuracy`` and ``calibration`` σ.
    """

    def __init__(self, wall: WallDesign, cell: Workcell, cfg: ToleranceConfig):
        self.cfg = cfg
        self.tcp = CellTcp.of(cell)
        self.nominal = NominalPoses.of(wall, cell)
        self.p_platform = cell.pickup_pose(0.0).translation()  # [m] top, under the brick
        self.X_WB = self.tcp.X_WB.GetAsMatrix4()
        self.X_FT = self.tcp.X_FT.GetAsMatrix4()
        X_BT = self.tcp.arm.fk_batch(self.nominal.q) @ self.X_FT
        self._X_BT_nom_inv = inverse_transforms(X_BT)
        self._X_BW = inverse_transforms(self.X_WB)
        self._X_SW = inverse_transforms(self.nominal.X_WS)

    def arm_errors(self, z: np.ndarray) -> np.ndarray:
        """``E_WT`` (4, n, 4, 4) of the arm perturbed by standard normals ``z``."""
        arm = perturbed_arm(self.tcp.arm, self.cfg.robot_accuracy, z)
        E_B = (arm.fk_batch(self.nominal.q) @ self.X_FT) @ self._X_BT_nom_inv
        E = self.X_WB @ E_B @ self._X_BW
        E = E.reshape(self.nominal.X_WT.shape)
        if self.cfg.robot_accuracy.taught_frame:
            E = inverse_transforms(E[POSES.index("release"), 0]) @ E
        return E

    def errors(self, world) -> TrialErrors:
        """A trial's errors from the draws of its
        :class:`~drake_masonry.tolerance.world.TrueWorld`: ``kinematic``
        (:data:`N_KINEMATIC_DRAWS`) and ``mount`` (6,) standard normals (x, y, z, roll, pitch,
        yaw of ``ΔX_TS`` in S), ``platform`` a standard normal, ``linearity_phase`` [rad]."""
        cal = self.cfg.calibration
        mount = world.mount
        E = self.arm_errors(world.kinematic)
        dX_TS = np.eye(4)
        dX_TS[:3, :3] = small_rotation(mount[3:] * math.radians(cal.mount_sigma_deg))
        dX_TS[:3, 3] = mount[:3] * cal.mount_sigma_xyz
        X_WS = self.nominal.X_WS
        E_S = E[[POSES.index("scan"), POSES.index("course")]]
        D_inv = inverse_transforms(E_S @ X_WS @ dX_TS @ self._X_SW)
        # the platform top as the laser reads it from the first pickup scan pose
        z_read = transform_points(D_inv[0, 0], self.p_platform)[2]
        platform = z_read - self.p_platform[2] + float(world.platform) * cal.platform_height_sigma
        return TrialErrors(E, D_inv, float(platform), float(world.linearity_phase))


def transform_points(D_inv: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Points ``p`` (..., 3) [m] moved by rigid transforms ``D_inv`` (..., 4, 4)."""
    return np.einsum("...ij,...j->...i", D_inv[..., :3, :3], p) + D_inv[..., :3, 3]
