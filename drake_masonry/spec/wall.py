"""Wall designs: bricks with nominal poses, validation, generators and YAML in/out.

Frames: W world, O brick (origin at the centre of the brick's **top** face, +z up, +x along
the brick's length, +y along its width). ``X_WOdesign`` is the nominal pose of a brick.
Units: metres [m] and radians [rad] in the code; the YAML stores positions in metres and
angles in degrees (see :class:`~drake_masonry.spec.poses.PoseSpec`).

A wall sits on the construction platform whose top is at ``platform_z`` [m]. Every course has
an adhesive bed of ``adhesive`` [m] below it, so course ``c`` of bricks of height ``h`` has its
top at ``platform_z + (c + 1) * (h + adhesive)``. Bricks are laid flat (roll = pitch = 0) and
may be rotated about the vertical.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
import shapely
from pydantic import AfterValidator, Field, model_validator
from pydrake.math import RigidTransform
from shapely import STRtree
from shapely.geometry import Polygon

from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import load_yaml_model, save_yaml_model
from drake_masonry.spec.poses import PoseSpec, Schema, Vector3, yaw_transform

#: US modular clay brick, 7 5/8 x 3 5/8 x 2 1/4 in: length, width, height [m].
US_MODULAR_BRICK = (0.194, 0.092, 0.057)


DEFAULT_GAP = 0.003  # [m] lateral (head) gap between neighbours in a course


DEFAULT_ADHESIVE = 0.0008  # [m] adhesive bed thickness


#: Geometric tolerance of the validation checks [m] (numerical noise, not a build tolerance).
GEOMETRY_TOL = 1e-7


#: Range of each brick dimension [m] (a brick, not a building).
BRICK_SIZE_RANGE = (0.01, 1.0)

#: Most bricks in one wall design.
MAX_BRICKS = 10_000


def _positive3(v: list[float]) -> list[float]:
    if any(x <= 0 for x in v):
        raise ValueError(f"every dimension must be > 0, got {v}")
    lo, hi = BRICK_SIZE_RANGE
    if any(not lo <= x <= hi for x in v):
        raise ValueError(f"every dimension must lie in [{lo}, {hi}] m, got {v}")
    return v


Size3 = Annotated[Vector3, AfterValidator(_positive3)]


class PlaneSpec(Schema):
    """A plane through ``point`` [m] with unit ``normal`` (pointing out of the wall)."""

    point: Vector3
    normal: Vector3

    @model_validator(mode="after")
    def _unit_normal(self) -> PlaneSpec:
        n = float(np.linalg.norm(self.normal))
        if n < 1e-9:
            raise ValueError("plane normal must be non-zero")
        if abs(n - 1.0) > 1e-9:
            self.__dict__["normal"] = [float(x / n) for x in self.normal]
        return self

    def signed_distance(self, p_W: np.ndarray) -> np.ndarray:
        """Signed distance [m] of points ``p_W`` ``(n, 3)`` or ``(3,)`` along the normal."""
        return (np.asarray(p_W) - np.asarray(self.point)) @ np.asarray(self.normal)


class AlignmentPlanes(Schema):
    """The wall's reference planes used by the lateral correction.

    ``face``: the wall's front face plane (bricks of a straight course have a long face in it);
    ``start`` / ``end``: the wall's end planes (normals pointing away from the wall).
    ``axis`` is the unit direction along the courses (from start towards end).
    """

    face: PlaneSpec
    start: PlaneSpec
    end: PlaneSpec

    @property
    def axis(self) -> np.ndarray:
        return -np.asarray(self.start.normal)


class BrickSpec(Schema):
    """One brick of the design."""

    id: str = Field(min_length=1, description="unique brick identifier")
    course: int = Field(ge=0, le=MAX_BRICKS, description="course index, 0 = on the platform")
    order: int = Field(ge=0, le=10**9, description="build order (unique)")
    X_WO: PoseSpec = Field(description="nominal pose X_WOdesign of the top-face centre")
    size: Size3 = Field(description="nominal [length, width, height] [m]")

    @property
    def X_WOdesign(self) -> RigidTransform:
        return self.X_WO.to_rigid_transform()

    @property
    def yaw(self) -> float:
        """Rotation about the vertical [rad]."""
        return float(math.radians(self.X_WO.rpy_deg[2]))

    def footprint(self, X_WO: RigidTransform | None = None, size=None) -> np.ndarray:
        """Corners ``(4, 3)`` of the brick's bottom face in W, counter-clockwise from above."""
        return brick_corners(X_WO if X_WO is not None else self.X_WOdesign,
                             self.size if size is None else size, face="bottom")


class WallDesign(Schema):
    """A wall: bricks with nominal poses, in build order, on a construction platform."""

    name: str = "wall"
    description: str = ""
    platform_z: float = Field(ge=-10.0, le=10.0,
                              description="top of the construction platform in W [m]")
    gap: float = Field(DEFAULT_GAP, ge=0, le=0.05, description="design lateral gap [m]")
    adhesive: float = Field(DEFAULT_ADHESIVE, ge=0, le=0.05, description="adhesive bed [m]")
    alignment: AlignmentPlanes
    bricks: list[BrickSpec] = Field(min_length=1, max_length=MAX_BRICKS)

    # ----------------------------------------------------------------------------- queries
    def in_build_order(self) -> list[BrickSpec]:
        return sorted(self.bricks, key=lambda b: b.order)

    def brick(self, brick_id: str) -> BrickSpec:
        for b in self.bricks:
            if b.id == brick_id:
                return b
        raise KeyError(brick_id)

    @property
    def n_courses(self) -> int:
        return max(b.course for b in self.bricks) + 1

    def course(self, c: int) -> list[BrickSpec]:
        return [b for b in self.in_build_order() if b.course == c]

    def last_in_course(self, brick: BrickSpec) -> bool:
        return max(b.order for b in self.course(brick.course)) == brick.order

    def course_top_z(self, c: int) -> float:
        """Nominal top height of course ``c`` [m] (mean over its bricks)."""
        return float(np.mean([b.X_WO.xyz[2] for b in self.bricks if b.course == c]))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lower, upper) ``(3,)`` [m] of all bricks in W."""
        pts = np.vstack([brick_corners(b.X_WOdesign, b.size, face="both") for b in self.bricks])
        return pts.min(axis=0), pts.max(axis=0)

    # -------------------------------------------------------------------------- validation
    def validate(self, source: str = "wall") -> WallDesign:
        """Check the design; raise :class:`InputError` naming the first offending brick."""
        validate_wall(self, source)
        return self

    # ------------------------------------------------------------------------------- YAML
    @classmethod
    def load(cls, path: str | Path) -> WallDesign:
        design = load_yaml_model(path, cls)
        return design.validate(str(path))

    def save(self, path: str | Path) -> None:
        save_yaml_model(
            self, path,
            header=(f"Wall design '{self.name}' (drake_masonry WallDesign schema).\n"
                    "Units: metres; rpy_deg in degrees. X_WO = top-face centre of each brick.\n"
                    + (self.description + "\n" if self.description else "")),
        )


# --------------------------------------------------------------------------------- geometry
def brick_corners(X_WO: RigidTransform, size, face: str = "bottom") -> np.ndarray:
    """Corners of a brick in W.

    Args:
      X_WO: pose of the brick's top-face centre.
      size: (length, width, height) [m].
      face: "top" or "bottom" → ``(4, 3)`` counter-clockwise seen from above; "both" → ``(8, 3)``.
    """
    L, w, h = (float(x) for x in size)
    xy = np.array([[-L / 2, -w / 2], [L / 2, -w / 2], [L / 2, w / 2], [-L / 2, w / 2]])
    faces = {"top": [0.0], "bottom": [-h], "both": [0.0, -h]}[face]
    p_O = np.vstack([np.column_stack([xy, np.full(4, z)]) for z in faces])
    return (X_WO @ p_O.T).T


def footprint_polygon(X_WO: RigidTransform, size) -> Polygon:
    """The brick's footprint as a shapely polygon in the W xy-plane [m]."""
    return Polygon(brick_corners(X_WO, size, "bottom")[:, :2])


@dataclass(frozen=True)
class _Placed:
    brick: BrickSpec
    poly: Polygon
    z_top: float
    z_bottom: float


def validate_wall(design: WallDesign, source: str = "wall") -> None:
    """Reject duplicate ids/orders, tilted bricks, overlaps and unsupported bricks."""
    dup = [k for k, n in Counter(b.id for b in design.bricks).items() if n > 1]
    if dup:
        raise InputError(f"{source}: duplicate brick id '{dup[0]}'")
    dup_order = [k for k, n in Counter(b.order for b in design.bricks).items() if n > 1]
    if dup_order:
        ids = [b.id for b in design.bricks if b.order == dup_order[0]]
        raise InputError(f"{source}: bricks {ids} share build order {dup_order[0]}")
    placed: list[_Placed] = []
    for b in design.bricks:
        roll, pitch = b.X_WO.rpy_deg[0], b.X_WO.rpy_deg[1]
        if abs(roll) > 1e-6 or abs(pitch) > 1e-6:
            raise InputError(f"{source}: brick '{b.id}': field 'X_WO.rpy_deg': bricks are laid "
                             f"flat (roll = pitch = 0), got roll {roll}, pitch {pitch} deg")
        z_top = b.X_WO.xyz[2]
        placed.append(_Placed(b, footprint_polygon(b.X_WOdesign, b.size), z_top,
                              z_top - b.size[2]))
    _check_gaps(placed, design.gap, source)
    _check_support(placed, design, source)
    _check_alignment(design, source)


def _neighbours(placed: list[_Placed], reach: float) -> list[np.ndarray]:
    """For each footprint ``i``, the sorted indices of the footprints whose bounds come within
    ``reach`` [m] of its own, ``i`` included (one STRtree query for all of them): every
    footprint within ``reach`` of footprint ``i`` is among them (bounds farther apart than
    ``reach`` keep the polygons farther apart too)."""
    polys = np.array([p.poly for p in placed], dtype=object)
    grown = shapely.bounds(polys) + np.array([-reach, -reach, reach, reach])
    i, j = STRtree(polys).query(shapely.box(*grown.T))
    order = np.lexsort((j, i))
    i, j = i[order], j[order]
    return np.split(j, np.searchsorted(i, np.arange(1, len(placed))))


def _check_gaps(placed: list[_Placed], gap: float, source: str) -> None:
    """Bricks whose height ranges overlap must be at least ``gap`` [m] apart in plan; the
    first offending pair in design order (the one of a loop over every pair), found among
    each brick's STRtree neighbours: linear in the bricks for a wall's bounded neighbourhoods."""
    neighbours = _neighbours(placed, gap)
    for i, a in enumerate(placed):
        for j in neighbours[i]:
            if j <= i:
                continue
            c = placed[j]
            z_overlap = min(a.z_top, c.z_top) - max(a.z_bottom, c.z_bottom)
            if z_overlap <= GEOMETRY_TOL:
                continue
            d = a.poly.distance(c.poly)
            if a.poly.intersection(c.poly).area > GEOMETRY_TOL**2 or d < gap - 1e-9:
                what = "overlaps" if a.poly.intersects(c.poly) and d == 0 else (
                    f"is {d * 1e3:.3f} mm from")
                raise InputError(
                    f"{source}: brick '{c.brick.id}' {what} brick '{a.brick.id}' "
                    f"(minimum gap {gap * 1e3:.3f} mm)")


def _check_support(placed: list[_Placed], design: WallDesign, source: str) -> None:
    """The bottom of every brick sits on the platform (+ adhesive) or on bricks below
    (+ adhesive) laid before it; the supports of a brick are found among its STRtree
    neighbours (a support's footprint overlaps its own)."""
    tol_z = 1e-6
    neighbours = _neighbours(placed, 0.0)
    for i, p in enumerate(placed):
        bed = p.z_bottom - design.adhesive
        if abs(bed - design.platform_z) <= tol_z:
            continue
        near = [placed[j] for j in neighbours[i] if j != i]
        supports = [q for q in near if abs(q.z_top - bed) <= tol_z
                    and p.poly.intersection(q.poly).area > 1e-8]
        if not supports:
            raise InputError(
                f"{source}: brick '{p.brick.id}' is unsupported: its bottom at "
                f"z = {p.z_bottom:.4f} m has no brick top (or the platform at "
                f"{design.platform_z:.4f} m) {design.adhesive * 1e3:.2f} mm below it")
        late = [q.brick.id for q in supports if q.brick.order > p.brick.order]
        if late:
            raise InputError(f"{source}: brick '{p.brick.id}' is built before brick "
                             f"'{late[0]}' that supports it (build order)")


ALIGNMENT_TOL = 0.001  # [m] how close an alignment plane must come to the bricks


def _check_alignment(design: WallDesign, source: str) -> None:
    """Each alignment plane (face, start, end) must touch the bricks: some brick corner within
    :data:`ALIGNMENT_TOL` of it (a plane off the wall would shift every corrected brick)."""
    corners = np.vstack([brick_corners(b.X_WOdesign, b.size, "bottom") for b in design.bricks])
    for name in ("face", "start", "end"):
        plane = getattr(design.alignment, name)
        d = float(np.min(np.abs(plane.signed_distance(corners))))
        if d > ALIGNMENT_TOL:
            raise InputError(
                f"{source}: field 'alignment.{name}': the plane is {d * 1e3:.1f} mm from the "
                f"nearest brick corner; it must touch the wall (within "
                f"{ALIGNMENT_TOL * 1e3:.0f} mm)")


# ------------------------------------------------------------------------------- generators
def _alignment(x_start: float, x_end: float, y_face: float, z: float) -> AlignmentPlanes:
    return AlignmentPlanes(
        face=PlaneSpec(point=[0.0, y_face, z], normal=[0.0, -1.0, 0.0]),
        start=PlaneSpec(point=[x_start, 0.0, z], normal=[-1.0, 0.0, 0.0]),
        end=PlaneSpec(point=[x_end, 0.0, z], normal=[1.0, 0.0, 0.0]),
    )


def _add_course(bricks: list, c: int, centres, lengths, y: float, z_top: float, w: float,
                h: float) -> None:
    """Append course ``c``: bricks of ``lengths`` [m] centred at x ``centres`` [m] on the line
    ``y`` [m], tops at ``z_top`` [m], ids ``c<c>b<i>``, build order continuing ``bricks``."""
    for i, (x, length) in enumerate(zip(centres, lengths, strict=True)):
        bricks.append(BrickSpec(
            id=f"c{c}b{i}", course=c, order=len(bricks),
            X_WO=PoseSpec(xyz=[x, y, z_top], rpy_deg=[0.0, 0.0, 0.0]), size=[length, w, h]))


def running_bond(
    n_courses: int = 7,
    bricks_per_course: int = 3,
    brick_size=US_MODULAR_BRICK,
    gap: float = DEFAULT_GAP,
    adhesive: float = DEFAULT_ADHESIVE,
    origin=(0.0, 0.0, 0.4),
    name: str | None = None,
    half_bats: bool = False,
) -> WallDesign:
    """A straight running-bond wall along +x of W.

    Without ``half_bats``, course ``c`` is shifted by half a brick pitch (``(L + gap) / 2``) on
    odd courses, so every head joint sits over the middle of a brick below. With ``half_bats``
    the ends are flush: odd courses hold a half bat of length ``(L − gap) / 2``,
    ``bricks_per_course − 1`` whole bricks and a closing half bat, so every course is
    ``n L + (n − 1) gap`` long (a wall of two brick sizes). ``origin`` [m] is the start corner
    of the wall's front face on the platform top (the wall extends along +x and +y from it).
    Every neighbour pair in a course is exactly ``gap`` apart.
    """
    who = "running_bond_halves" if half_bats else "running_bond"
    if n_courses < 1 or bricks_per_course < 1:
        raise InputError(f"{who}: n_courses and bricks_per_course must be >= 1")
    L, w, h = (float(x) for x in brick_size)
    x0, y0, z0 = (float(x) for x in origin)
    pitch, half = L + gap, (L - gap) / 2
    bricks: list[BrickSpec] = []
    for c in range(n_courses):
        if half_bats:
            lengths = [L] * bricks_per_course if c % 2 == 0 else \
                [half] + [L] * (bricks_per_course - 1) + [half]
            centres, x = [], x0
            for length in lengths:
                centres.append(x + length / 2)
                x += length + gap
        else:
            shift = 0.5 * pitch if c % 2 else 0.0
            lengths = [L] * bricks_per_course
            centres = [x0 + shift + L / 2 + i * pitch for i in range(bricks_per_course)]
        _add_course(bricks, c, centres, lengths, y0 + w / 2, z0 + (c + 1) * (h + adhesive), w, h)
    if half_bats:
        length = bricks_per_course * pitch - gap
        description = (f"Running bond with half bats closing the odd courses, {n_courses} "
                       f"courses of {bricks_per_course} bricks (odd: {bricks_per_course - 1} + 2 "
                       f"halves), brick {L * 1e3:.0f} x {w * 1e3:.0f} x {h * 1e3:.0f} mm, half "
                       f"bat {half * 1e3:.1f} mm long, gap {gap * 1e3:.1f} mm, adhesive "
                       f"{adhesive * 1e3:.1f} mm.")
    else:
        length = bricks_per_course * pitch - gap + (0.5 * pitch if n_courses > 1 else 0.0)
        description = (f"Running bond, {n_courses} courses x {bricks_per_course} bricks, "
                       f"brick {L * 1e3:.0f} x {w * 1e3:.0f} x {h * 1e3:.0f} mm, "
                       f"gap {gap * 1e3:.1f} mm, adhesive {adhesive * 1e3:.1f} mm.")
    return WallDesign(
        name=name or ("running_bond_halves" if half_bats
                      else f"running_bond_{n_courses * bricks_per_course}"),
        description=description, platform_z=z0, gap=gap, adhesive=adhesive,
        alignment=_alignment(x0, x0 + length, y0, z0), bricks=bricks,
    ).validate(who)


def slide_to_gap(P: np.ndarray, Q: np.ndarray, u: np.ndarray, gap: float) -> float:
    """How far [m] to move convex polygon ``P`` along ``u`` to leave it ``gap`` from ``Q``.

    The distance of ``P + t·u`` from ``Q`` is convex in ``t``; this returns the largest ``t``
    at which it equals ``gap`` (closest points), i.e. where ``P`` moving along ``+u`` leaves
    the ``gap`` band around ``Q``. Exact (closed form, no iteration): ``P + t·u`` is within
    ``gap`` of ``Q`` iff ``t·u`` lies in the Minkowski difference ``D = Q ⊖ P`` grown by a disk
    of radius ``gap``; the exit point of that line is where it crosses a circle of radius
    ``gap`` around a vertex difference ``q_i − p_j`` or an edge difference (an edge of one
    polygon minus a vertex of the other) shifted by ``gap`` along its normal. Every such
    candidate lies inside the grown ``D`` and its boundary consists of them, so the largest
    candidate is the exit.

    Args:
      P: (n, 2) float, vertices of the moving polygon [m] (convex, in order).
      Q: (m, 2) float, vertices of the fixed polygon [m] (convex, in order).
      u: (2,) float, unit direction of motion.
      gap: required closest-point distance [m] (> 0).

    Raises:
      ValueError: the line of motion never comes within ``gap`` of ``Q``.
    """
    u = np.asarray(u, float)
    B = np.array([[u[0], -u[1]], [u[1], u[0]]])          # x @ B = (x·u, x·u⊥): the line is b = 0
    p, q = np.asarray(P, float) @ B, np.asarray(Q, float) @ B
    V = (q[:, None, :] - p[None, :, :]).reshape(-1, 2)    # vertex differences (a, b)
    dq = np.concatenate([q[1:], q[:1]]) - q               # edges (vertex i to i + 1)
    dp = np.concatenate([p[1:], p[:1]]) - p
    E = np.concatenate([np.repeat(dq, len(p), 0),         # edge of Q − vertex of P
                        np.tile(-dp, (len(q), 1))])       # vertex of Q − edge of P
    with np.errstate(divide="ignore", invalid="ignore"):  # edges along u cross nowhere
        N = np.column_stack([-E[:, 1], E[:, 0]]) / np.hypot(E[:, 0], E[:, 1])[:, None]
        start = np.concatenate([V, V])[None] + np.array([gap, -gap])[:, None, None] * N[None]
        s = -start[..., 1] / E[:, 1]                      # where each shifted edge crosses b = 0
        t_edge = start[..., 0] + s * E[:, 0]
    b2 = gap * gap - V[:, 1] ** 2                         # circles of radius gap round V
    t = np.concatenate([(V[:, 0] + np.sqrt(np.abs(b2)))[b2 >= 0], t_edge[(s >= 0) & (s <= 1)]])
    if t.size == 0:
        raise ValueError("slide_to_gap: the polygon never comes within gap of the other")
    return float(t.max())


def rotated_bond(
    n_courses: int = 7,
    bricks_per_course: int = 4,
    brick_size=US_MODULAR_BRICK,
    gap: float = DEFAULT_GAP,
    adhesive: float = DEFAULT_ADHESIVE,
    max_yaw_deg: float = 15.0,
    origin=(0.0, 0.0, 0.4),
    name: str | None = None,
) -> WallDesign:
    """A "nonstandard" running bond: every brick rotated about its vertical axis.

    Brick ``i`` of course ``c`` has yaw ``max_yaw · sin(2π (i / n + c / n_courses))`` (a wave
    that travels up the wall). Bricks are centred on the wall's centre line
    ``y = origin_y + w / 2`` and placed left to right so that each is exactly ``gap`` from its
    predecessor (closest points, :func:`slide_to_gap`). Odd courses start half a
    pitch further along, like a running bond, and each course is centred on the same mid-line
    as course 0 so the bond overlaps.
    """
    if n_courses < 1 or bricks_per_course < 1:
        raise InputError("rotated_bond: n_courses and bricks_per_course must be >= 1")
    L, w, h = (float(x) for x in brick_size)
    x0, y0, z0 = (float(x) for x in origin)
    y_mid = y0 + w / 2
    bricks: list[BrickSpec] = []
    course_x: list[list[float]] = []
    yaws_all: list[list[float]] = []
    for c in range(n_courses):
        yaws = [math.radians(max_yaw_deg) * math.sin(2 * math.pi * (i / bricks_per_course
                + c / n_courses)) for i in range(bricks_per_course)]
        xs = []
        prev = None
        for yaw in yaws:
            if prev is None:
                # Start so that the rotated footprint's lowest x is at x0.
                poly = footprint_polygon(yaw_transform(yaw, (0.0, y_mid, 0.0)), (L, w, 1.0))
                x = x0 - poly.bounds[0]
            else:
                P = brick_corners(yaw_transform(yaw, (xs[-1], y_mid, 0.0)), (L, w, 1.0))
                x = xs[-1] + slide_to_gap(P[:, :2], prev, np.array([1.0, 0.0]), gap)
            xs.append(x)
            prev = brick_corners(yaw_transform(yaw, (x, y_mid, 0.0)), (L, w, 1.0))[:, :2]
        course_x.append(xs)
        yaws_all.append(yaws)
    mid0 = 0.5 * (course_x[0][0] + course_x[0][-1])
    pitch = (course_x[0][-1] - course_x[0][0]) / max(bricks_per_course - 1, 1)
    for c in range(n_courses):
        xs = course_x[c]
        centre = mid0 + (0.5 * pitch if c % 2 else 0.0)
        dx = centre - 0.5 * (xs[0] + xs[-1])
        z_top = z0 + (c + 1) * (h + adhesive)
        for i, (x, yaw) in enumerate(zip(xs, yaws_all[c])):
            bricks.append(BrickSpec(
                id=f"c{c}b{i}", course=c, order=len(bricks),
                X_WO=PoseSpec(xyz=[x + dx, y_mid, z_top],
                              rpy_deg=[0.0, 0.0, math.degrees(yaw)]),
                size=[L, w, h]))
    design = WallDesign(
        name=name or f"nonstandard_{n_courses * bricks_per_course}",
        description=(f"Rotated (nonstandard) running bond, {n_courses} courses x "
                     f"{bricks_per_course} bricks, yaw up to {max_yaw_deg:g} deg, brick "
                     f"{L * 1e3:.0f} x {w * 1e3:.0f} x {h * 1e3:.0f} mm, gap {gap * 1e3:.1f} mm, "
                     f"adhesive {adhesive * 1e3:.1f} mm."),
        platform_z=z0, gap=gap, adhesive=adhesive,
        alignment=_alignment(x0, x0, y0, z0),  # replaced below with the true extents
        bricks=bricks,
    )
    lo, hi = design.bounds()
    design.alignment = _alignment(float(lo[0]), float(hi[0]), y0, z0)
    return design.validate("rotated_bond")


def neighbour_gaps(design: WallDesign) -> list[tuple[str, str, float]]:
    """(id, id, plan distance [m]) of consecutive bricks in each course (in build order)."""
    out = []
    for c in range(design.n_courses):
        course = sorted(design.course(c), key=lambda b: b.X_WO.xyz[0])
        for a, b in zip(course, course[1:]):
            d = footprint_polygon(a.X_WOdesign, a.size).distance(
                footprint_polygon(b.X_WOdesign, b.size))
            out.append((a.id, b.id, float(d)))
    return out


def shipped_walls() -> dict[str, WallDesign]:
    """The straight reference designs shipped in ``planning/walls/`` (all shipped designs and
    their regeneration: :mod:`drake_masonry.spec.shipped`)."""
    return {
        "running_bond_21": running_bond(7, 3),
        "nonstandard_28": rotated_bond(7, 4),
        "running_bond_halves": running_bond(7, 3, half_bats=True),
    }


# --------------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------------
def brick_size3(size, who: str) -> np.ndarray:
    s = np.asarray(size, dtype=float).reshape(-1)
    if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise InputError(f"{who}: size must be 3 positive numbers [length, width, height], "
                         f"got {size!r}")
    return s
