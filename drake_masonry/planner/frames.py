"""The named frames of one brick cycle, computed before any motion is planned.

Frames: W world, O brick (origin at the centre of the **top** face, +z up, +x along the
length), T tool centre point. Units: metres [m], radians [rad].

A cycle is a chain of TCP targets (as a pick in Tedrake's *manipulation* is): the grasp
``X_WTgrasp = X_WOpickup · R_z(flip·π) · X_OT``, the pre-grasp ``approach_distance`` above it,
the release ``X_WTrelease = X_WOtarget · R_z(flip·π) · X_OT`` and the pre-place one brick height
plus ``approach_distance`` above the release (so the held brick clears the tops of its
neighbours), and the adhesive footprint ``footprint_W``: the four bottom corners of the brick
at its target, lowered by the adhesive bed onto the course below. The projection pose ``X_WP``
is searched afterwards (it depends on IK and occlusion, see
:func:`drake_masonry.planner.projection_pose.projection_pose_candidates`); the motions are
planned between these targets.

The grasp is symmetric: ``flip`` turns the brick frame by π about +z_O before applying
``X_OT`` (the brick's twin grasp, fingers on the same two long faces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.spec.wall import brick_corners


def shift_z(X: RigidTransform, dz: float) -> RigidTransform:
    """``X`` translated by ``dz`` [m] along world +z."""
    return RigidTransform(X.rotation(), X.translation() + [0.0, 0.0, dz])


def at_z(X: RigidTransform, z: float) -> RigidTransform:
    """``X`` with its origin moved to height ``z`` [m] in W (orientation kept)."""
    p = X.translation().copy()
    p[2] = z
    return RigidTransform(X.rotation(), p)


def grasp_target(X_WO: RigidTransform, X_OT: RigidTransform, flip: bool) -> RigidTransform:
    """TCP target ``X_WT = X_WO · R_z(π if flip) · X_OT`` for a brick at ``X_WO``."""
    R = RotationMatrix.MakeZRotation(math.pi) if flip else RotationMatrix()
    return X_WO @ RigidTransform(R) @ X_OT


@dataclass(frozen=True)
class CycleFrames:
    """The targets of one brick cycle (all in W)."""

    X_WOpickup: RigidTransform  #: brick on the pickup platform
    X_WOtarget: RigidTransform  #: brick at its (corrected) place in the wall
    X_WTgrasp: RigidTransform  #: TCP at grasp
    X_WTpregrasp: RigidTransform  #: ``approach_distance`` above the grasp
    X_WTrelease: RigidTransform  #: TCP at release
    X_WTpreplace: RigidTransform  #: brick height + ``approach_distance`` above the release
    footprint_W: np.ndarray  #: (4, 3) adhesive footprint on the course below [m]


def cycle_frames(X_WOpickup: RigidTransform, X_WOtarget: RigidTransform, X_OT: RigidTransform,
                 flip: bool, size, approach_distance: float, adhesive: float) -> CycleFrames:
    """The named frames of one cycle.

    Args:
        X_WOpickup, X_WOtarget: brick poses in W at pickup and at its place.
        X_OT: TCP in the brick frame at grasp (fixed per tool).
        flip: use the brick's twin grasp (turned by π about +z_O).
        size: (3,) brick size [m] (length, width, height) used for the pre-place height and
            the footprint (nominal in validation, measured in adaptive execution).
        approach_distance: pre-grasp / pre-place offset [m].
        adhesive: bed thickness [m] between the brick and the course below.
    """
    size = np.asarray(size, float)
    X_WTgrasp = grasp_target(X_WOpickup, X_OT, flip)
    X_WTrelease = grasp_target(X_WOtarget, X_OT, flip)
    footprint_W = brick_corners(X_WOtarget, size, "bottom") - [0.0, 0.0, adhesive]
    return CycleFrames(
        X_WOpickup=X_WOpickup, X_WOtarget=X_WOtarget,
        X_WTgrasp=X_WTgrasp, X_WTpregrasp=shift_z(X_WTgrasp, approach_distance),
        X_WTrelease=X_WTrelease,
        X_WTpreplace=shift_z(X_WTrelease, float(size[2]) + approach_distance),
        footprint_W=footprint_W)
