"""The TCP of a cell: flange-to-TCP offset and base pose applied to an arm's FK/IK.

Frames: W world, B base, F flange, T TCP. Units: m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.kinematics.arm import robot_arm
from drake_masonry.kinematics.base import ArmKinematics


@dataclass(frozen=True)
class CellTcp:
    """The TCP of an arm in a cell: ``X_BT(q) = fk(q) · X_FT`` and ``X_WT = X_WB · X_BT``.

    ``p_WT(Q)`` is vectorised over joint samples ``Q`` (n, 6) [rad] → (n, 3) [m] (a
    :class:`drake_masonry.planner.timing.limits.TcpModel`).
    """

    arm: ArmKinematics
    X_WB: RigidTransform
    X_FT: RigidTransform

    @classmethod
    def of(cls, cell, s: float = 0.0) -> CellTcp:
        """From a :class:`~drake_masonry.spec.cell.Workcell`, the base at track position
        ``s`` [m] (the cell's fixed base without a track)."""
        return cls(robot_arm(cell.robot), cell.X_WB(s), cell.tool.X_FT.to_rigid_transform())

    def X_BT(self, q) -> RigidTransform:
        return self.arm.fk(q) @ self.X_FT

    def X_WT(self, q) -> RigidTransform:
        return self.X_WB @ self.X_BT(q)

    def p_WT(self, Q) -> np.ndarray:
        p_BT = self.arm.fk_points(Q, self.X_FT.translation())
        return p_BT @ self.X_WB.rotation().matrix().T + self.X_WB.translation()

    def tcp_velocity(self, q, qd) -> np.ndarray:
        """``v_BT`` (3,) [m/s] of the TCP, expressed in B, at ``q`` [rad], ``qd`` [rad/s]."""
        J = self.arm.jacobian(q)
        w = J[:3] @ qd
        v_F = J[3:] @ qd
        p_FT_B = self.arm.fk(q).rotation().matrix() @ self.X_FT.translation()
        return v_F + np.cross(w, p_FT_B)
