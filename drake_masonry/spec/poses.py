"""Pose helpers shared by every module: YAML pose schema and small RigidTransform utilities.

Frames: any pair (A, B); a :class:`PoseSpec` in a file is always ``X_AB`` of the frame the
field names, in the parent frame the field's documentation names.
Units: ``xyz`` in metres [m], ``rpy_deg`` in degrees [deg] (roll-pitch-yaw, extrinsic X-Y-Z,
Drake's ``RollPitchYaw`` convention). Inside the code everything is SI (radians).
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
"""Three finite numbers (finiteness from :class:`Schema`'s ``allow_inf_nan=False``)."""

#: Largest position coordinate [m] and angle [deg] a pose in a file may hold.
POSE_LIMITS = (1000.0, 360.0)


def _within(limit: float, unit: str):
    def check(v: list[float]) -> list[float]:
        if any(abs(x) > limit for x in v):
            raise ValueError(f"each value must lie in [-{limit}, {limit}] {unit}, got {v}")
        return v
    return AfterValidator(check)


Position3 = Annotated[Vector3, _within(POSE_LIMITS[0], "m")]
Angles3 = Annotated[Vector3, _within(POSE_LIMITS[1], "deg")]


class Schema(BaseModel):
    """Base of every YAML schema: unknown fields are errors, NaN and ±inf are rejected in every
    float (lists included), values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)


class PoseSpec(Schema):
    """A pose ``X_AB`` as written in YAML: translation [m] and roll-pitch-yaw [deg]."""

    xyz: Position3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="p_AB [m]")
    rpy_deg: Angles3 = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="RollPitchYaw of R_AB [deg]"
    )

    def to_rigid_transform(self) -> RigidTransform:
        rpy = RollPitchYaw(np.deg2rad(self.rpy_deg))
        return RigidTransform(rpy, np.asarray(self.xyz, dtype=float))

    @classmethod
    def from_rigid_transform(cls, X_AB: RigidTransform) -> PoseSpec:
        rpy = RollPitchYaw(X_AB.rotation()).vector()
        return cls(xyz=[float(x) for x in X_AB.translation()],
                   rpy_deg=[float(np.rad2deg(a)) for a in rpy])


def pose(xyz=(0.0, 0.0, 0.0), rpy_deg=(0.0, 0.0, 0.0)) -> RigidTransform:
    """``RigidTransform`` from a translation [m] and roll-pitch-yaw [deg]."""
    return RigidTransform(RollPitchYaw(np.deg2rad(np.asarray(rpy_deg, float))),
                          np.asarray(xyz, dtype=float))


def yaw_transform(yaw: float, p=(0.0, 0.0, 0.0)) -> RigidTransform:
    """Rotation ``yaw`` [rad] about +z followed by translation ``p`` [m]."""
    return RigidTransform(RotationMatrix.MakeZRotation(yaw), np.asarray(p, dtype=float))


def pose_error(X_a: RigidTransform, X_b: RigidTransform) -> tuple[float, float]:
    """(translation error [m], rotation angle error [rad]) between two poses."""
    X_ab = X_a.inverse() @ X_b
    dp = float(np.linalg.norm(X_ab.translation()))
    angle = float(X_ab.rotation().ToAngleAxis().angle())
    return dp, angle


def pose_json_wxyz(X_AB: RigidTransform) -> dict:
    """``{"xyz": p_AB [m], "quat_wxyz": R_AB as a unit quaternion, scalar first}``."""
    q = X_AB.rotation().ToQuaternion()
    return {"xyz": [float(v) for v in X_AB.translation()],
            "quat_wxyz": [float(q.w()), float(q.x()), float(q.y()), float(q.z())]}


def yaw_of(R_WO: RotationMatrix) -> float:
    """Rotation [rad] about world +z of a frame whose +z is (nearly) vertical."""
    m = R_WO.matrix()
    return math.atan2(m[1, 0], m[0, 0])


def wrap_angle(a: float) -> float:
    """``a`` [rad] wrapped into [-π, π)."""
    return (a + math.pi) % (2 * math.pi) - math.pi
