"""Bricks as boxes: the one conversion between 8 box corners and a brick (``X_WO``, size), and
the wall-level fields an imported list of bricks needs.

Frames: W world (+z up), O brick (origin at the centre of the **top** face, +x along the
length). Units: metres [m], radians [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import PoseSpec, yaw_transform
from drake_masonry.spec.wall import (
    DEFAULT_ADHESIVE,
    DEFAULT_GAP,
    AlignmentPlanes,
    BrickSpec,
    PlaneSpec,
    WallDesign,
    brick_corners,
)

FLAT_TOL = 1e-6  # [m] corners of a flat brick must share two heights to this tolerance
YAW_TOL = 1e-6  # [rad] a yaw this close to ±π/2 is taken as +π/2 (the brick is symmetric)


@dataclass(frozen=True)
class ImportedBrick:
    """A brick read from a file: its id, pose of the top-face centre, size and build hints."""

    id: str
    X_WO: RigidTransform
    size: tuple[float, float, float]  #: length, width, height [m]
    order: int | None = None  #: build order from the file, when it has one
    course: int | None = None  #: course index from the file, when it has one


def brick_from_corners(p_W: np.ndarray, who: str) -> tuple[RigidTransform, tuple]:
    """(``X_WO``, (length, width, height) [m]) of a flat box from its 8 corners ``(8, 3)``.

    The box must be laid flat (4 corners at its bottom height, 4 at its top, within
    :data:`FLAT_TOL`) and rectangular; +x of O is along the longer side, its yaw in
    (-π/2, π/2] (to :data:`YAW_TOL`).
    """
    p = np.asarray(p_W, float)
    if p.shape != (8, 3) or not np.all(np.isfinite(p)):
        raise InputError(f"{who}: expected a box with 8 finite corners, got {p.shape}")
    z = np.sort(p[:, 2])
    if z[3] - z[0] > FLAT_TOL or z[7] - z[4] > FLAT_TOL or z[4] - z[3] <= FLAT_TOL:
        raise InputError(f"{who}: the box is not laid flat (corner heights "
                         f"{np.round(z, 6).tolist()} m)")
    top = p[np.argsort(p[:, 2])[4:]]
    c = top.mean(axis=0)
    d = top[:, :2] - c[:2]
    # the rectangle's sides: the two shortest distinct corner-to-corner vectors from corner 0
    v = d[1:] - d[0]
    v = v[np.argsort(np.linalg.norm(v, axis=1))]
    a, b = v[0], v[1]
    if abs(a @ b) > 1e-6 * np.linalg.norm(a) * np.linalg.norm(b) + 1e-12:
        raise InputError(f"{who}: the box's top face is not a rectangle")
    long_, short = (b, a) if np.linalg.norm(b) >= np.linalg.norm(a) else (a, b)
    yaw = math.atan2(long_[1], long_[0])
    if yaw <= -math.pi / 2 + YAW_TOL:
        yaw += math.pi
    elif yaw > math.pi / 2 + YAW_TOL:
        yaw -= math.pi
    size = (float(np.linalg.norm(long_)), float(np.linalg.norm(short)), float(z[7] - z[0]))
    return yaw_transform(yaw, [c[0], c[1], float(z[7:].mean())]), size


def box_corners(X_WO: RigidTransform, size) -> np.ndarray:
    """The 8 corners ``(8, 3)`` [m] of a brick (bottom face first, counter-clockwise)."""
    return brick_corners(X_WO, size, "both")[[4, 5, 6, 7, 0, 1, 2, 3]]


def courses_by_height(bottoms: np.ndarray, tol: float = 1e-4) -> np.ndarray:
    """Course index of each brick from its bottom height [m]: heights within ``tol`` [m] of
    each other form one course, numbered upwards from 0."""
    levels: list[float] = []
    for z in np.sort(bottoms):
        if not levels or z - levels[-1] > tol:
            levels.append(float(z))
    return np.array([int(np.argmin(np.abs(np.array(levels) - z))) for z in bottoms])


def wall_from_bricks(bricks: list[ImportedBrick], name: str, source: str,
                     gap: float = DEFAULT_GAP, adhesive: float = DEFAULT_ADHESIVE,
                     platform_z: float | None = None) -> WallDesign:
    """A validated :class:`WallDesign` of imported bricks.

    Missing courses come from the bottom heights (:func:`courses_by_height`), a missing build
    order from the course and then the order in the file. ``platform_z`` defaults to the
    lowest bottom minus the adhesive bed. The alignment planes are the wall's bounds in W: the
    front face at the smallest y (normal -y), the start at the smallest x (normal -x), the end
    at the largest x (normal +x) — a wall running along +x of W.
    """
    if not bricks:
        raise InputError(f"{source}: no bricks found")
    bottoms = np.array([b.X_WO.translation()[2] - b.size[2] for b in bricks])
    derived = courses_by_height(bottoms)
    courses = [b.course if b.course is not None else int(k)
               for b, k in zip(bricks, derived, strict=True)]
    if all(b.order is not None for b in bricks):
        orders = [b.order for b in bricks]
    else:
        rank = sorted(range(len(bricks)), key=lambda i: (courses[i], i))
        orders = [0] * len(bricks)
        for o, i in enumerate(rank):
            orders[i] = o
    specs = [BrickSpec(id=b.id, course=c, order=o, X_WO=PoseSpec.from_rigid_transform(b.X_WO),
                       size=[round(s, 9) for s in b.size])
             for b, c, o in zip(bricks, courses, orders, strict=True)]
    z0 = float(bottoms.min() - adhesive) if platform_z is None else platform_z
    pts = np.vstack([brick_corners(b.X_WO, b.size, "bottom") for b in bricks])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    alignment = AlignmentPlanes(
        face=PlaneSpec(point=[0.0, float(lo[1]), z0], normal=[0.0, -1.0, 0.0]),
        start=PlaneSpec(point=[float(lo[0]), 0.0, z0], normal=[-1.0, 0.0, 0.0]),
        end=PlaneSpec(point=[float(hi[0]), 0.0, z0], normal=[1.0, 0.0, 0.0]))
    wall = WallDesign(name=name, description=f"Imported from {source}.", platform_z=z0,
                      gap=gap, adhesive=adhesive, alignment=alignment, bricks=specs)
    return wall.validate(source)
