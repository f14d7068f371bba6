"""The projection pose: where the projector must be to cast a brick's footprint.

Frames: W world, P projector optical frame, T TCP. Units: m, rad.
"""

from __future__ import annotations

import math
from typing import Iterator, NamedTuple, Sequence

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.sensing.projector import Projector, as_points, image_margin
from drake_masonry.spec.errors import InputError


def bounding_box_centre(Q_W) -> np.ndarray:
    """(3,) float centre [m] of the axis-aligned (in W) bounding box of (n, 3) points."""
    Q = as_points(Q_W, "Q_W")
    return 0.5 * (Q.min(axis=0) + Q.max(axis=0))


def projection_pose(Q_W, standoff=0.35, approach_direction=(0.0, 0.0, 1.0),
                    roll: float = 0.0) -> RigidTransform:
    """Projector pose ``X_WP`` looking at the footprint ``Q_W``.

    The lens sits at ``c + standoff · a`` (``c`` the centre of the bounding box of ``Q_W``,
    ``a`` the unit ``approach_direction`` from ``c`` towards the projector), or at
    ``c + standoff`` when ``standoff`` is a (3,) offset vector [m] in W. P's +z points at
    ``c``. At ``roll = 0`` P's +x is world +x made perpendicular to +z (world +y when +z is
    nearly parallel to world x); ``roll`` [rad] then turns P about its own +z.

    Args:
        Q_W: (n, 3) float footprint points [m] in W.
        standoff: float distance [m] along ``approach_direction``, or (3,) offset [m] in W.
        approach_direction: (3,) float, default +z of W (projector above, looking down).
        roll: rotation [rad] about P's +z.
    """
    c = bounding_box_centre(Q_W)
    s = np.asarray(standoff, dtype=float)
    if s.ndim == 0:
        a = np.asarray(approach_direction, dtype=float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
            raise InputError(f"approach_direction: expected a non-zero 3-vector, got {a}")
        if not (math.isfinite(float(s)) and float(s) > 0.0):
            raise InputError(f"standoff: must be a positive distance [m], got {float(s)}")
        offset = float(s) * a / np.linalg.norm(a)
    elif s.shape == (3,) and np.all(np.isfinite(s)) and np.linalg.norm(s) > 1e-12:
        offset = s
    else:
        raise InputError(f"standoff: expected a distance [m] or a non-zero 3-vector, got {s}")
    p_WP = c + offset
    z = -offset / np.linalg.norm(offset)
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R_WP0 = RotationMatrix(np.column_stack([x, y, z]))
    R_WP = R_WP0 @ RotationMatrix.MakeZRotation(float(roll))
    return RigidTransform(R_WP, p_WP)


class ProjectionCandidate(NamedTuple):
    """One candidate projection pose."""

    X_WP: RigidTransform  #: projector pose in W
    X_WT: RigidTransform  #: TCP target ``X_WP · X_TP⁻¹``
    roll: float  #: rotation about P's +z [rad]
    fits: bool  #: every footprint point inside the image with the margin
    min_margin: float  #: smallest border distance [fraction of the image]; < 0 outside


def projection_pose_candidates(Q_W, projector: Projector, X_TP: RigidTransform | None = None,
                               standoffs: Sequence = (0.35,),
                               approach_dirs: Sequence = ((0.0, 0.0, 1.0),),
                               n_roll: int = 8, margin: float = 0.0,
                               rolls: Sequence[float] | None = None
                               ) -> list[ProjectionCandidate]:
    """Candidate projection poses for the footprint ``Q_W`` (n, 3) [m], as a list (see
    :func:`iter_projection_pose_candidates`)."""
    return list(iter_projection_pose_candidates(Q_W, projector, X_TP, standoffs, approach_dirs,
                                                n_roll, margin, rolls))


def iter_projection_pose_candidates(Q_W, projector: Projector,
                                    X_TP: RigidTransform | None = None,
                                    standoffs: Sequence = (0.35,),
                                    approach_dirs: Sequence = ((0.0, 0.0, 1.0),),
                                    n_roll: int = 8, margin: float = 0.0,
                                    rolls: Sequence[float] | None = None
                                    ) -> Iterator[ProjectionCandidate]:
    """Candidate projection poses for the footprint ``Q_W`` (n, 3) [m], one at a time (a
    caller that stops at the first usable one computes no more).

    Enumerates every standoff (distance [m] or (3,) offset [m]), approach direction and roll
    [rad] about P's +z, in that nesting order (roll fastest): the given ``rolls``, or
    ``n_roll`` rolls evenly spaced in [0, 2π). Each carries the TCP target
    ``X_WT = X_WP · X_TP⁻¹`` (``X_TP`` defaults to ``projector.X_TP``) and whether the
    footprint fits the image with ``margin`` [fraction]. The caller picks the first one IK
    reaches (the planner does, with the rolls and approaches it names). Bad arguments raise
    :class:`InputError` before the first candidate.
    """
    if rolls is None:
        if n_roll < 1:
            raise InputError(f"n_roll: must be >= 1, got {n_roll}")
        rolls = [2.0 * math.pi * k / n_roll for k in range(n_roll)]
    X_TP = projector.X_TP if X_TP is None else X_TP
    return _candidates(Q_W, projector, X_TP.inverse(), standoffs, approach_dirs, rolls, margin)


def _candidates(Q_W, projector: Projector, X_PT: RigidTransform, standoffs, approach_dirs,
                rolls, margin: float) -> Iterator[ProjectionCandidate]:
    for standoff in standoffs:
        for a in approach_dirs:
            for roll in rolls:
                X_WP = projection_pose(Q_W, standoff, a, float(roll))
                m = image_margin(projector, Q_W, X_WP)
                yield ProjectionCandidate(X_WP, X_WP @ X_PT, float(roll), m >= margin, m)
