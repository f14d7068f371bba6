"""Physics of execution: the swept boxes of a place descent, the re-check of a corrected
descent and where a released brick comes to rest (descent contact, then the adhesive bed).

Frames: W world (+z up), O brick (top-face centre), T TCP. Units: metres [m].

Every solid is a vertical box (:mod:`drake_masonry.tolerance.geometry`): flat bricks and
the tool's vertical fingers, each swept straight down. A vertical sweep of a vertical box is
the box extended upwards by the descent length, so the swept-volume tests below are exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.scene.tool import finger_boxes
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.tolerance import AdhesiveModel
from drake_masonry.spec.wall import BrickSpec
from drake_masonry.state import AsBuiltWall
from drake_masonry.tolerance.geometry import (
    BoxSet,
    Rect,
    VerticalBox,
    brick_box,
    rect_penetration,
    union_bounds,
)

#: A bed deeper than this [m] below the squeezed minimum counts as driven in (round-off guard).
DRIVEN_IN_TOL = 1e-12


@dataclass
class Collision:
    """A collision: brick, course, type, depth [m], and what it touched."""

    brick: str
    course: int
    type: str
    depth: float
    other: str = ""

    def as_dict(self) -> dict:
        return {"brick": self.brick, "course": self.course, "type": self.type,
                "depth_m": self.depth, "other": self.other}


class ToolSweep:
    """The swept boxes of a vertical place descent with one cell's tool, and its re-check.

    The held brick and the two open fingers are extended upwards by the descent length
    (from the pre-place pose down to the release), which is exact for a vertical
    straight-line motion of boxes with vertical sides (flat bricks, vertical fingers).

    Args:
      cell: the work cell (gripper geometry, ``X_OT``, approach distance, place clearance).
    """

    def __init__(self, cell: Workcell):
        self.X_OT = cell.tool.X_OT.to_rigid_transform()
        fingers = finger_boxes(cell.tool.gripper)               # the scene's finger boxes
        self.names = tuple(f.name for f in fingers)
        self.p_TF = np.column_stack([f.X_TC.translation() for f in fingers])  # (3, 2) in T
        self.finger_size = tuple(float(x) for x in fingers[0].size)
        self.approach = float(cell.motion.approach_distance)
        self.clearance = float(cell.motion.place_clearance)

    def boxes(self, held: VerticalBox, X_WT: RigidTransform, rise: float) -> list[VerticalBox]:
        """Held brick (``held``: its box at the release) and fingers (TCP ``X_WT`` at the
        release) swept up by ``rise`` [m].

        Raises:
          ValueError: the TCP's z axis is not vertical (the fingers would not be vertical
            boxes).
        """
        R = X_WT.rotation().matrix()
        if abs(abs(R[2, 2]) - 1.0) > 1e-9:
            raise ValueError("ToolSweep: the TCP z axis must be vertical at the release "
                             "(tool.X_OT tilts the fingers)")
        fx, fy, fz = self.finger_size
        ux, uy = float(R[0, 0]), float(R[1, 0])  # the finger's length axis (T x) in plan
        out = [VerticalBox("held_brick", held.rect, held.z_lo, held.z_hi + rise)]
        for side, p_WF in zip(self.names, (X_WT @ self.p_TF).T, strict=True):
            z_c = float(p_WF[2])
            out.append(VerticalBox(side, Rect(float(p_WF[0]), float(p_WF[1]), ux, uy, fx / 2,
                                              fy / 2), z_c - fz / 2, z_c + fz / 2 + rise))
        return out

    def recheck(self, X_WOtarget: RigidTransform, size, estimated: BoxSet) -> SweepResult:
        """Re-check a corrected place descent against the *estimated* as-built wall.

        The descent is the validator's ``place`` LinearMove: from ``size[2] +
        approach_distance`` above the release straight down, with the measured ``size``
        (3,) [m]. Its ``ok`` must be called with the cell's ``place_clearance``.
        """
        held = brick_box("held_brick", X_WOtarget, size)
        moving = self.boxes(held, X_WOtarget @ self.X_OT, float(size[2]) + self.approach)
        return sweep_test(moving, estimated, self.clearance)


@dataclass
class SweepResult:
    """Result of a swept-box test.

    Attributes:
      min_distance: smallest distance [m] found (−depth when penetrating, inf if none near).
      pair: (moving box name, fixed brick id) of the closest pair, or ("", "").
    """

    min_distance: float
    pair: tuple[str, str]

    def ok(self, clearance: float) -> bool:
        return self.min_distance >= clearance


def sweep_test(moving: list[VerticalBox], fixed: BoxSet, clearance: float) -> SweepResult:
    """Closest approach between moving (swept) boxes and the fixed bricks (exact).

    Pairs whose bounds are more than ``clearance`` (+ 1 µm) apart are skipped (they cannot be
    closer than ``clearance``; the result is then ``inf``). A penetrating pair reports
    ``−penetration depth``, any other the distance.
    """
    best = SweepResult(math.inf, ("", ""))
    margin = clearance + 1e-6  # pairs at the boundary are measured, not skipped
    rows = fixed.near(union_bounds(moving), margin)
    for m in moving:
        for i in rows:
            f = fixed.boxes[i]
            if m.within(f, margin):
                d = m.distance(f)
                if d < best.min_distance:
                    best = SweepResult(d, (m.name, f.name))
    return best


def deepest_contact(moving: list[VerticalBox], fixed: BoxSet, rows: list[int]) -> SweepResult:
    """The most penetrating pair of moving boxes and the fixed bricks ``rows``.

    ``min_distance`` is ``−depth`` [m] of that pair; ``inf`` (pair ``("", "")``) if none
    penetrates.
    """
    best = SweepResult(math.inf, ("", ""))
    for m in moving:
        for i in rows:
            f = fixed.boxes[i]
            d = -m.penetration(f)
            if d < 0 and d < best.min_distance:
                best = SweepResult(d, (m.name, f.name))
    return best


def full_recheck(planner, brick: BrickSpec, as_built: AsBuiltWall, q_start: np.ndarray,
                 X_WOpickup: RigidTransform, X_WOtarget: RigidTransform,
                 course_scan: list | None = None, prefer=None, size_measured=None):
    """The validator's full cycle check of a corrected brick (``Planner.plan_brick``).

    Returns the :class:`~drake_masonry.plan.BrickTask` (``task.ok`` False → reject; its
    ``combo`` is the (branch, grasp flip) to prefer next). Slow (≈ 0.7 s per brick). The
    pickup and held brick, the footprint and the pre-place height use ``size_measured``; the
    estimated bricks of ``as_built`` keep their own sizes.
    """
    return planner.plan_brick(brick, as_built, q_start, X_WOpickup, X_WOtarget, course_scan,
                              prefer, size_measured=size_measured)


# ------------------------------------------------------------------------------- landing
@dataclass(frozen=True)
class Landing:
    """Where a released brick comes to rest.

    Attributes:
      collision: the first collision of the release, or None.
      rect: its footprint (where it was released; bricks land flat, straight down).
      z_bottom: the brick's resting bottom [m] (jammed on the squeezed bed after a collision
        that drove it in).
      drop: height [m] it fell onto the bed when released above it by more than the drop
        tolerance, else 0.
    """

    collision: Collision | None
    rect: Rect
    z_bottom: float
    drop: float = 0.0


class Execution:
    """Releasing a brick on the true wall: the descent sweep, then the adhesive bed.

    Args:
      cell: the work cell (tool geometry, approach distance).
      platform_z: top of the construction platform [m].
      adhesive: the true adhesive model (minimum squeezed thickness, drop tolerance).
    """

    def __init__(self, cell: Workcell, platform_z: float, adhesive: AdhesiveModel):
        self.sweep = ToolSweep(cell)
        self.platform_z = float(platform_z)
        self.adhesive = adhesive

    def land(self, brick: BrickSpec, X_WOrel: RigidTransform, s_true: np.ndarray,
             X_WTact: RigidTransform, t_adhesive: float, true: BoxSet) -> Landing:
        """The outcome of releasing ``brick`` (true size ``s_true`` [m]) at ``X_WOrel``.

        Args:
          X_WTact: the TCP at the release (fingers).
          t_adhesive: true adhesive bed under it [m].
          true: the true bricks placed so far.
        """
        box = brick_box(brick.id, X_WOrel, s_true)
        collision = self._descent(brick, box, X_WTact, true)
        z_s, support = self._support(box, brick.course, true)
        t_min = min(self.adhesive.min_thickness, t_adhesive)
        z_cmd = box.z_lo
        if collision is None and z_cmd < z_s + t_min - DRIVEN_IN_TOL:
            collision = Collision(brick.id, brick.course, "driven into the wall",
                                  z_s + t_min - z_cmd, support)
        if z_cmd < z_s + t_min:
            return Landing(collision, box.rect, z_s + t_min)  # jammed on the squeezed bed
        if z_cmd > z_s + t_adhesive:
            drop = z_cmd - (z_s + t_adhesive)
            return Landing(collision, box.rect, z_s + t_adhesive,
                           drop if drop > self.adhesive.drop_tolerance else 0.0)
        return Landing(collision, box.rect, z_cmd)

    def _support(self, box: VerticalBox, course: int, true: BoxSet) -> tuple[float, str]:
        """Highest true top [m] under the footprint (or the platform) and whose it is."""
        x0, y0, _, x1, y1, _ = box.bounds
        best = None
        for i in true.near((x0, y0, -math.inf, x1, y1, math.inf), max_course=course - 1):
            b = true.boxes[i]
            if rect_penetration(box.rect, b.rect) > 0 and (best is None or b.z_hi > best.z_hi):
                best = b
        if best is None:
            return self.platform_z, "platform"
        return max(self.platform_z, best.z_hi), best.name

    def _descent(self, brick: BrickSpec, box: VerticalBox, X_WTact: RigidTransform,
                 true: BoxSet) -> Collision | None:
        """Collision of the held brick / fingers with the true bricks of its course and above.

        One candidate filter for the whole descent (the swept boxes enclose the released
        brick); then the released footprint against each candidate (``lateral overlap``),
        then the swept boxes (``descent contact``).
        """
        c = brick.course
        moving = self.sweep.boxes(box, X_WTact, float(brick.size[2]) + self.sweep.approach)
        rows = true.near(union_bounds(moving), min_course=c)
        for i in rows:
            b = true.boxes[i]
            plan = rect_penetration(box.rect, b.rect)
            if plan > 0 and min(box.z_hi, b.z_hi) - max(box.z_lo, b.z_lo) > 0:
                return Collision(brick.id, c, "lateral overlap", plan, b.name)
        r = deepest_contact(moving, true, rows)
        if r.min_distance < 0:
            what = "finger" if r.pair[0].startswith("finger") else "held brick"
            return Collision(brick.id, c, f"descent contact ({what})", -r.min_distance,
                             r.pair[1])
        return None
