"""Physics of execution: the swept boxes of a descent and the exact box tests that decide
whether a brick hits its neighbours or the wall (FCL).

Frames: W world, O brick, T TCP. Units: m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import fcl
import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.scene.tool import finger_boxes
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.wall import BrickSpec
from drake_masonry.state import AsBuiltWall


# ------------------------------------------------------------------------------ re-check
@dataclass(frozen=True)
class BoxGeom:
    """A box: pose of its centre ``X_WC`` and full extents ``size`` (3,) [m]; ``name``."""

    name: str
    X_WC: RigidTransform
    size: np.ndarray

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        R = np.abs(self.X_WC.rotation().matrix())
        half = R @ (np.asarray(self.size) / 2)
        c = self.X_WC.translation()
        return c - half, c + half

    def fcl_object(self) -> fcl.CollisionObject:
        return fcl.CollisionObject(
            fcl.Box(*[float(x) for x in self.size]),
            fcl.Transform(self.X_WC.rotation().matrix(), self.X_WC.translation()))


def brick_box(name: str, X_WO: RigidTransform, size) -> BoxGeom:
    """The box of a brick whose top-face centre is at ``X_WO``."""
    s = np.asarray(size, float)
    return BoxGeom(name, X_WO @ RigidTransform([0.0, 0.0, -s[2] / 2]), s)


def descent_boxes(X_WOrelease: RigidTransform, size, X_OT: RigidTransform, cell: Workcell,
                  rise: float, X_WTrelease: RigidTransform | None = None,
                  bottom_trim: float = 0.0) -> list[BoxGeom]:
    """Swept volumes of a vertical place descent: held brick and the two open fingers.

    The boxes are extended upwards by ``rise`` [m] (the descent length: from the pre-place
    pose down to the release), which is exact for a vertical straight-line motion of boxes
    with vertical sides (flat bricks, the tool's vertical fingers).

    Args:
      X_WOrelease: pose of the held brick's top-face centre at the release.
      size: (3,) float, held brick [m].
      X_OT: TCP in the brick frame at grasp (the finger boxes are placed at
        ``X_WTrelease = X_WOrelease · X_OT`` unless ``X_WTrelease`` is given).
      rise: descent length [m].
      bottom_trim: raise the held brick's swept bottom by this much [m] (its contact with the
        bed it lands on is the vertical model's business, not the sweep's).
    """
    s = np.asarray(size, float)
    X_WT = X_WOrelease @ X_OT if X_WTrelease is None else X_WTrelease
    out = []
    hb = s.copy()
    hb[2] = s[2] + rise - bottom_trim
    c = X_WOrelease @ np.array([0.0, 0.0, -s[2] / 2])
    c = c + [0.0, 0.0, (rise + bottom_trim) / 2]
    out.append(BoxGeom("held_brick", RigidTransform(X_WOrelease.rotation(), c), hb))
    for finger in finger_boxes(cell.tool.gripper):
        X_WF = X_WT @ finger.X_TC
        # vertical fingers: the T-z extent is the world z extent; sweep upwards.
        ext = finger.size.copy()
        ext[2] += rise
        c = X_WF.translation() + [0.0, 0.0, rise / 2]
        out.append(BoxGeom(finger.name, RigidTransform(X_WF.rotation(), c), ext))
    return out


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


def sweep_test(moving: list[BoxGeom], fixed: list[BoxGeom], clearance: float,
               want_distance: bool = True) -> SweepResult:
    """Closest approach between moving (swept) boxes and fixed boxes (python-fcl).

    Pairs whose axis-aligned bounds are more than ``clearance`` (+ 1 µm) apart are skipped
    (they cannot be closer than ``clearance``; the result is then ``inf``). A
    penetrating pair reports ``−penetration depth``; otherwise the FCL distance (only if
    ``want_distance``; else pairs that do not touch report ``inf``).
    """
    best = SweepResult(math.inf, ("", ""))
    if not fixed:
        return best
    lo_f = np.array([f.aabb()[0] for f in fixed])
    hi_f = np.array([f.aabb()[1] for f in fixed])
    req = fcl.CollisionRequest(num_max_contacts=1, enable_contact=True)
    margin = clearance + 1e-6  # pairs at the boundary are measured, not skipped
    for m in moving:
        lo, hi = m.aabb()
        near = np.all((lo_f <= hi + margin) & (hi_f >= lo - margin), axis=1)
        if not np.any(near):
            continue
        om = m.fcl_object()
        for k in np.flatnonzero(near):
            of = fixed[k].fcl_object()
            res = fcl.CollisionResult()
            if fcl.collide(om, of, req, res):
                d = -float(max(c.penetration_depth for c in res.contacts)) if res.contacts \
                    else 0.0
            elif want_distance:
                d = float(fcl.distance(om, of, fcl.DistanceRequest(), fcl.DistanceResult()))
            else:
                continue
            if d < best.min_distance:
                best = SweepResult(d, (m.name, fixed[k].name))
    return best


def recheck_descent(X_WOtarget: RigidTransform, size, estimated: AsBuiltWall | list,
                    cell: Workcell, approach: float | None = None) -> SweepResult:
    """Re-check a corrected place descent against the *estimated* as-built wall.

    The descent is the validator's ``place`` LinearMove: from ``size[2] + approach_distance``
    above the release straight down (:meth:`Planner._cycle`). The result's ``ok`` must be
    called with ``cell.motion.place_clearance``.
    """
    m = cell.motion
    rise = float(size[2]) + (m.approach_distance if approach is None else approach)
    X_OT = cell.tool.X_OT.to_rigid_transform()
    moving = descent_boxes(X_WOtarget, size, X_OT, cell, rise)
    bricks = estimated.bricks if isinstance(estimated, AsBuiltWall) else estimated
    fixed = [brick_box(b.id, b.X_WO, b.size) for b in bricks]
    return sweep_test(moving, fixed, m.place_clearance)


def full_recheck(planner, brick: BrickSpec, as_built: AsBuiltWall, q_start: np.ndarray,
                 X_WOpickup: RigidTransform, X_WOtarget: RigidTransform,
                 course_scan: list | None = None, prefer=None, size_measured=None):
    """The validator's full cycle check of a corrected brick (``Planner.plan_brick``).

    Returns the :class:`~drake_masonry.plan.BrickTask` (``task.ok`` False → reject). Slow
    (≈ 0.7 s per brick). The pickup and held brick, the footprint and the pre-place height
    use ``size_measured``; the estimated bricks of ``as_built`` keep their own sizes.
    """
    return planner.plan_brick(brick, as_built, q_start, X_WOpickup, X_WOtarget, course_scan,
                              prefer, size_measured=size_measured)
