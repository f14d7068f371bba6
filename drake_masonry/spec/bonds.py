"""Wall generators beyond a straight wall: bonds, L and T corners, openings with lintels, piers.

Frames: W world (+z up). A wall leg is a straight band of width ``w`` (the brick's width for a
single-wythe wall, its length for two-wythe bonds) from ``start`` along a horizontal unit
direction ``d``; its front face is the leg's right-hand side seen from above when ``d`` is
+x (the face ``y = origin_y``). Brick frame O: origin at the centre of the brick's top face,
+x along the brick's length. Units: metres [m], degrees only in YAML (``rpy_deg``).

Each course of a leg is filled by :func:`fill_line`: full bricks ``gap`` apart, starting with a
full brick or a half bat (``(L − gap) / 2``, so that head joints fall over the middle of the
bricks below) and closed at the far end by a bat cut to the remaining length (a bat shorter
than ``min_bat`` is avoided by cutting the last two units equally). Bats are bricks of their
own (shorter) size: every check downstream uses each brick's own size.

Bonds (single wythe unless stated):

- ``running``: courses alternate full-brick / half-bat starts (half-brick lap).
- ``stack``: every course starts with a full brick (head joints aligned; no lap).
- ``english`` (two wythes, wall thickness = brick length): courses alternate two rows of
  stretchers (collar joint ``L − 2 w``) and one row of headers (bricks turned 90°), a queen
  closer (a quarter-brick bat) after the first header of the header courses.
- ``flemish`` (two wythes): every course alternates header, stretcher pair, header …, the
  courses shifted by a quarter of the header + stretcher pitch.

Corners: :func:`corner_wall` builds an L (leg B leaves the end of leg A at 90°) or a T (leg B
leaves the middle of leg A). The legs' bond is interleaved at the corner: on even courses leg A
runs through the corner and leg B butts against it; on odd courses leg B runs through and leg
A stops short, so every corner brick laps the one below by ``L − w``.

Openings: an opening (window or door) spans ``[x_start, x_start + width]`` along the leg from
course ``sill`` (0 for a door) up to, not including, course ``head``. The head course carries a
lintel — one unit of length ``width + 2 · bearing`` (default bearing 100 mm), the brick's width
and height — and the bricks of the head course and above fill around it. Piers are what
remains between openings (or an opening and a wall end); a pier shorter than
:data:`MIN_PIER`, or two lintels of one course that would overlap, is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np
from pydantic import Field, model_validator

from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import PoseSpec, Schema, Vector3
from drake_masonry.spec.wall import (
    DEFAULT_ADHESIVE,
    DEFAULT_GAP,
    US_MODULAR_BRICK,
    AlignmentPlanes,
    BrickSpec,
    PlaneSpec,
    WallDesign,
)

MIN_BAT = 0.04  # [m] shortest cut brick a mason would lay (and a gripper can hold)
LINTEL_BEARING = 0.10  # [m] lintel bearing on each jamb
MIN_PIER = 0.09  # [m] shortest pier (wall between two openings)
MAX_BRICK = 2.0  # [m] largest brick dimension a design may have

Bond = Literal["running", "stack", "english", "flemish"]


@dataclass(frozen=True)
class Unit:
    """One unit laid along a line: start and end along the line [m], its length [m]."""

    s0: float
    s1: float

    @property
    def length(self) -> float:
        return self.s1 - self.s0


def fill_line(s0: float, s1: float, L: float, gap: float, first: float | None = None,
              min_bat: float = MIN_BAT) -> list[Unit]:
    """Units ``gap`` apart filling ``[s0, s1]`` exactly [m].

    ``first`` [m] is the length of the first unit (default a full brick ``L``); then full
    bricks; the last is a bat cut to what remains. When that bat would be shorter than
    ``min_bat``, the last full brick and the bat are replaced by two equal bats.
    """
    if s1 - s0 < min_bat - 1e-12:
        raise InputError(f"a wall segment of {(s1 - s0) * 1e3:.1f} mm is shorter than the "
                         f"shortest bat ({min_bat * 1e3:.0f} mm)")
    lengths: list[float] = []
    s, head = s0, (L if first is None else first)
    while s1 - s > head + 1e-12:
        lengths.append(head)
        s += head + gap
        head = L
    rest = s1 - s  # in (-gap, head]
    if rest >= min_bat or not lengths:
        lengths.append(rest)
    else:
        total = lengths[-1] + gap + rest
        if total <= L + 1e-12:
            lengths[-1] = total
        else:
            lengths[-1:] = [(total - gap) / 2, (total - gap) / 2]
    units, s = [], s0
    for u in lengths:
        units.append(Unit(s, s + u))
        s += u + gap
    units[-1] = Unit(units[-1].s0, s1)  # close exactly on s1 (floating point)
    return units


def subtract(segment: tuple[float, float], holes: Sequence[tuple[float, float]], gap: float
             ) -> list[tuple[float, float]]:
    """``segment`` minus the ``holes`` (each widened by ``gap`` on both sides) [m]."""
    pieces = [segment]
    for h0, h1 in sorted(holes):
        out = []
        for a, b in pieces:
            if h1 + gap <= a or h0 - gap >= b:
                out.append((a, b))
                continue
            if h0 - gap > a:
                out.append((a, h0 - gap))
            if h1 + gap < b:
                out.append((h1 + gap, b))
        pieces = out
    return [p for p in pieces if p[1] - p[0] > 1e-9]


class OpeningSpec(Schema):
    """A window or door in leg A: along-leg extent [m] and the courses it spans."""

    x_start: float = Field(ge=0, le=100, description="start along leg A from its start [m]")
    width: float = Field(gt=0, le=10, description="clear width [m]")
    sill: int = Field(ge=0, description="first course left open (0 = a door)")
    head: int = Field(ge=1, description="course carrying the lintel")
    bearing: float = Field(LINTEL_BEARING, ge=0.02, le=1,
                           description="lintel bearing on each side [m]")

    @model_validator(mode="after")
    def _order(self) -> OpeningSpec:
        if self.head <= self.sill:
            raise ValueError(f"head ({self.head}) must be above sill ({self.sill})")
        return self


class WallSpec(Schema):
    """A wall to generate (``drake-masonry design SPEC.yaml``)."""

    name: str = Field("wall", min_length=1, max_length=80)
    bond: Bond = "running"
    courses: int = Field(7, ge=1, le=200)
    length: float = Field(gt=0, le=100, description="leg A outer length [m]")
    brick: Vector3 = Field(default_factory=lambda: list(US_MODULAR_BRICK),
                           description="brick length, width, height [m]")
    gap: float = Field(DEFAULT_GAP, ge=0, le=0.03, description="head gap [m]")
    adhesive: float = Field(DEFAULT_ADHESIVE, ge=0, le=0.03, description="bed thickness [m]")
    origin: Vector3 = Field(default_factory=lambda: [0.0, 0.0, 0.4],
                            description="start corner of the front face on the platform [m]")
    corner: Literal["none", "L", "T"] = "none"
    corner_length: float = Field(0.0, ge=0, le=100, description="leg B length [m]")
    corner_at: float | None = Field(None, ge=0, le=100,
                                    description="T corner: leg B's centre along leg A [m]")
    openings: list[OpeningSpec] = Field(default_factory=list)

    @model_validator(mode="after")
    def _consistent(self) -> WallSpec:
        if any(b <= 0 or b > MAX_BRICK for b in self.brick):
            raise ValueError(f"brick dimensions must be in (0, {MAX_BRICK:g}] m, got {self.brick}")
        if self.corner != "none" and self.corner_length <= 0:
            raise ValueError("corner_length must be > 0 for an L or T corner")
        if self.corner != "none" and self.bond in ("english", "flemish"):
            raise ValueError(f"corners are generated for single-wythe bonds, not {self.bond}")
        ordered = sorted(enumerate(self.openings), key=lambda io: io[1].x_start)
        for (i, a), (j, b) in zip(ordered, ordered[1:]):
            pier = b.x_start - (a.x_start + a.width)
            if pier < MIN_PIER:
                raise ValueError(f"the pier between openings {i} and {j} is {pier * 1e3:.1f} mm, "
                                 f"less than {MIN_PIER * 1e3:.0f} mm")
            if a.head == b.head and pier < a.bearing + b.bearing + self.gap:
                raise ValueError(f"the lintels of openings {i} and {j} overlap (pier "
                                 f"{pier * 1e3:.1f} mm < bearings {a.bearing * 1e3:.0f} + "
                                 f"{b.bearing * 1e3:.0f} mm + gap)")
        for i, o in enumerate(self.openings):
            if o.head >= self.courses:
                raise ValueError(f"openings.{i}.head ({o.head}) must be below the top "
                                 f"course ({self.courses - 1})")
            if o.x_start - o.bearing < 0 or o.x_start + o.width + o.bearing > self.length:
                raise ValueError(f"openings.{i}: the lintel ({o.width + 2 * o.bearing:.3f} m "
                                 f"with its bearings) must lie within the wall's length "
                                 f"{self.length:.3f} m")
        return self


# ---------------------------------------------------------------------------- generation
def _brick(leg_origin, d, s0, s1, offset, z_top, w_unit, h, course, bid) -> BrickSpec:
    """A brick of length ``s1 − s0`` along the unit direction ``d`` [m], its centre line
    ``offset`` [m] to the left of the leg's start line."""
    d = np.asarray(d, float)
    n = np.array([-d[1], d[0], 0.0])  # left of d, seen from above
    c = np.asarray(leg_origin, float) + d * 0.5 * (s0 + s1) + n * offset
    yaw = math.degrees(math.atan2(d[1], d[0]))
    return BrickSpec(id=bid, course=course, order=0,
                     X_WO=PoseSpec(xyz=[float(c[0]), float(c[1]), z_top],
                                   rpy_deg=[0.0, 0.0, yaw]),
                     size=[round(float(s1 - s0), 9), w_unit, h])


def _header(leg_origin, d, s0, s1, depth, z_top, h, course, bid) -> BrickSpec:
    """A header: a brick turned 90° across the leg, ``s1 − s0`` wide along it [m]."""
    d = np.asarray(d, float)
    n = np.array([-d[1], d[0], 0.0])
    c = np.asarray(leg_origin, float) + d * 0.5 * (s0 + s1) + n * 0.5 * depth
    yaw = math.degrees(math.atan2(n[1], n[0]))
    return BrickSpec(id=bid, course=course, order=0,
                     X_WO=PoseSpec(xyz=[float(c[0]), float(c[1]), z_top],
                                   rpy_deg=[0.0, 0.0, yaw]),
                     size=[depth, round(float(s1 - s0), 9), h])


def _course_units(spec: WallSpec, c: int, segment: tuple[float, float], from_end: bool
                  ) -> list[Unit]:
    """Units of one single-wythe course segment; ``from_end`` fills from the segment's far
    end (the corner) so the bond is regular where two legs meet."""
    L, _, _ = spec.brick
    half = (L - spec.gap) / 2
    first = half if (spec.bond == "running" and c % 2 == 1 and spec.corner == "none") else None
    a, b = segment
    if not from_end:
        return fill_line(a, b, L, spec.gap, first)
    mirrored = fill_line(-b, -a, L, spec.gap, first)
    return [Unit(-u.s1, -u.s0) for u in reversed(mirrored)]


def _leg_a_segments(spec: WallSpec, c: int, through: bool) -> tuple[list, list]:
    """Brick segments and lintels of leg A in course ``c`` [m along the leg]."""
    _, w, _ = spec.brick
    lo, hi = 0.0, spec.length
    holes, lintels = [], []
    if spec.corner == "L" and not through:
        hi = spec.length - w - spec.gap
    if spec.corner == "T" and not through:
        x_t = spec.corner_at if spec.corner_at is not None else spec.length / 2
        holes.append((x_t - w / 2, x_t + w / 2))
    for o in spec.openings:
        if o.sill <= c < o.head:
            holes.append((o.x_start, o.x_start + o.width))
        elif c == o.head:
            lint = (o.x_start - o.bearing, o.x_start + o.width + o.bearing)
            holes.append(lint)
            lintels.append(lint)
    return subtract((lo, hi), holes, spec.gap), lintels


def _single_wythe(spec: WallSpec) -> list[BrickSpec]:
    L, w, h = spec.brick
    o = np.asarray(spec.origin, float)
    bricks: list[BrickSpec] = []
    for c in range(spec.courses):
        z_top = float(o[2] + (c + 1) * (h + spec.adhesive))
        a_through = c % 2 == 0
        segments, lintels = _leg_a_segments(spec, c, a_through)
        leg_a, k = [], 0
        for seg in segments:
            from_end = spec.corner == "L" and math.isclose(seg[1], spec.length if a_through else
                                                           spec.length - w - spec.gap)
            for u in _course_units(spec, c, seg, from_end):
                leg_a.append(_brick(o, (1, 0, 0), u.s0, u.s1, w / 2, z_top, w, h, c,
                                    f"c{c}a{k}"))
                k += 1
        for j, (s0, s1) in enumerate(lintels):
            leg_a.append(_brick(o, (1, 0, 0), s0, s1, w / 2, z_top, w, h, c, f"c{c}lintel{j}"))
        leg_b = _leg_b_course(spec, c, a_through, z_top) if spec.corner != "none" else []
        # The leg that runs through the corner is laid first: the other leg's brick then
        # butts against it head-on, and no finger has to reach into a 3 mm head joint.
        bricks += leg_a + leg_b if a_through else leg_b + leg_a
    return bricks


def _leg_b_course(spec: WallSpec, c: int, a_through: bool, z_top: float) -> list[BrickSpec]:
    """Leg B (along +y of W, leaving leg A's back face) in course ``c``."""
    L, w, h = spec.brick
    o = np.asarray(spec.origin, float)
    if spec.corner == "L":
        x_b = spec.length - w / 2
    else:
        x_b = spec.corner_at if spec.corner_at is not None else spec.length / 2
    start = o + np.array([x_b + w / 2, 0.0, 0.0])  # leg B's right-hand face line
    s_lo = 0.0 if not a_through else w + spec.gap
    units = fill_line(s_lo, spec.corner_length, L, spec.gap)
    return [_brick(start, (0, 1, 0), u.s0, u.s1, w / 2, z_top, w, h, c, f"c{c}b{k}")
            for k, u in enumerate(units)]


def _two_wythe(spec: WallSpec) -> list[BrickSpec]:
    """English and Flemish bonds: wall thickness = brick length."""
    L, w, h = spec.brick
    if spec.openings:
        raise InputError(f"openings are generated for single-wythe bonds, not {spec.bond}")
    o = np.asarray(spec.origin, float)
    collar = L - 2 * w
    if collar < spec.gap:
        raise InputError(f"{spec.bond} bond: the brick's length {L * 1e3:.0f} mm leaves a collar "
                         f"joint of {collar * 1e3:.1f} mm between two {w * 1e3:.0f} mm wythes, "
                         f"less than the gap {spec.gap * 1e3:.1f} mm")
    bricks: list[BrickSpec] = []
    for c in range(spec.courses):
        z_top = float(o[2] + (c + 1) * (h + spec.adhesive))
        if spec.bond == "english":
            bricks += _english_course(spec, c, o, z_top, collar)
        else:
            bricks += _flemish_course(spec, c, o, z_top)
    return bricks


def _english_course(spec: WallSpec, c: int, o, z_top: float, collar: float) -> list[BrickSpec]:
    L, w, h = spec.brick
    if c % 2 == 0:  # stretchers, front and back wythes
        out = []
        for row, off in (("f", w / 2), ("r", w + collar + w / 2)):
            for k, u in enumerate(fill_line(0.0, spec.length, L, spec.gap)):
                out.append(_brick(o, (1, 0, 0), u.s0, u.s1, off, z_top, w, h, c, f"c{c}{row}{k}"))
        return out
    queen = (w - spec.gap) / 2  # queen closer: half a header's width
    units = fill_line(0.0, spec.length, w, spec.gap)
    if len(units) > 2:
        first = units[0]
        rest = fill_line(first.s1 + spec.gap + queen + spec.gap, spec.length, w, spec.gap)
        units = [first, Unit(first.s1 + spec.gap, first.s1 + spec.gap + queen)] + rest
    return [_header(o, (1, 0, 0), u.s0, u.s1, L, z_top, h, c, f"c{c}h{k}")
            for k, u in enumerate(units)]


def _flemish_course(spec: WallSpec, c: int, o, z_top: float) -> list[BrickSpec]:
    L, w, h = spec.brick
    collar = L - 2 * w
    pitch = w + L + 2 * spec.gap  # header + stretcher
    out, s, k = [], 0.0, 0
    if c % 2 == 1:  # shift by a quarter of a header + stretcher with a closer
        q = (pitch / 2 - spec.gap) / 2
        out.append(_header(o, (1, 0, 0), 0.0, q, L, z_top, h, c, f"c{c}q"))
        s = q + spec.gap
    header = True
    while s < spec.length - 1e-9:
        u = w if header else L
        s1 = min(s + u, spec.length)
        if s1 - s < MIN_BAT:
            break
        if header:
            out.append(_header(o, (1, 0, 0), s, s1, L, z_top, h, c, f"c{c}h{k}"))
        else:
            out.append(_brick(o, (1, 0, 0), s, s1, w / 2, z_top, w, h, c, f"c{c}f{k}"))
            out.append(_brick(o, (1, 0, 0), s, s1, w + collar + w / 2, z_top, w, h, c,
                              f"c{c}r{k}"))
        s = s1 + spec.gap
        header = not header
        k += 1
    return out


def _alignment(spec: WallSpec, bricks: list[BrickSpec]) -> AlignmentPlanes:
    """Face at the front face of leg A, start/end at leg A's ends."""
    o = np.asarray(spec.origin, float)
    return AlignmentPlanes(
        face=PlaneSpec(point=list(o), normal=[0.0, -1.0, 0.0]),
        start=PlaneSpec(point=list(o), normal=[-1.0, 0.0, 0.0]),
        end=PlaneSpec(point=[float(o[0] + spec.length), float(o[1]), float(o[2])],
                      normal=[1.0, 0.0, 0.0]))


def generate(spec: WallSpec) -> WallDesign:
    """The :class:`WallDesign` of ``spec``, bricks numbered in build order (course by course;
    in each course the leg that runs through the corner first, leg A from its start, leg B
    from the corner), validated."""
    bricks = _two_wythe(spec) if spec.bond in ("english", "flemish") else _single_wythe(spec)
    for i, b in enumerate(bricks):
        b.order = i
    L, w, h = spec.brick
    extras = []
    if spec.corner != "none":
        extras.append(f"{spec.corner} corner, leg B {spec.corner_length:.3f} m")
    if spec.openings:
        extras.append(f"{len(spec.openings)} opening(s) with lintels")
    design = WallDesign(
        name=spec.name,
        description=(f"{spec.bond.capitalize()} bond, {spec.courses} courses, leg A "
                     f"{spec.length:.3f} m, brick {L * 1e3:.0f} x {w * 1e3:.0f} x "
                     f"{h * 1e3:.0f} mm, gap {spec.gap * 1e3:.1f} mm, adhesive "
                     f"{spec.adhesive * 1e3:.1f} mm" + "".join(f"; {e}" for e in extras) + "."),
        platform_z=float(spec.origin[2]), gap=spec.gap, adhesive=spec.adhesive,
        alignment=_alignment(spec, bricks), bricks=bricks)
    return design.validate(f"design {spec.name}")


def shipped_specs() -> dict[str, WallSpec]:
    """The generated designs shipped in ``planning/walls/`` besides the straight walls."""
    L = US_MODULAR_BRICK[0]
    return {
        "corner_l": WallSpec(name="corner_l", courses=5, length=2 * L + 0.1, corner="L",
                             corner_length=US_MODULAR_BRICK[1] + DEFAULT_GAP + L),
        "window": WallSpec(name="window", courses=6, length=4 * L + 3 * DEFAULT_GAP,
                           openings=[OpeningSpec(x_start=1.5 * L + DEFAULT_GAP,
                                                 width=L + DEFAULT_GAP, sill=2, head=4,
                                                 bearing=0.1)]),
        # A facade beyond one reach (irb4600_track_cell): 1,093 bricks, a window.
        "facade_1000": WallSpec(name="facade_1000", courses=21, length=10.4,
                                openings=[OpeningSpec(x_start=4.6, width=0.7, sill=6, head=15)]),
    }
