"""Adaptive correction: grasp and placement poses from measured bricks and course tops.

Frames: W world (+z up), T tool centre point (TCP), O brick (origin at the centre of the
**top** face, +z up, +x along the length). ``X_WOdesign`` nominal pose, ``X_WOmeasured`` a
scanned pose, ``X_WOtarget`` the corrected placement. Units: metres [m], radians [rad].

The correction of one brick (``X_WOtarget = X_WOdesign · ΔX_z · ΔX_xy``, DESIGN.md):

* **Grasp** at ``X_WTgrasp = X_WOmeasured · X_OT``.
* **Vertical**: ``z_target = z_top_measured + h_measured + h_adhesive``. ``z_top_measured``
  is, by default (``vertical="support"``), the highest *measured* top of the bricks of the
  course below whose estimated footprints overlap the brick's footprint (the course-top scan
  gives one mean height per brick, :attr:`CourseTopEstimate.z_top_per_brick`), or the
  platform for course 0. ``vertical="course"`` uses the course mean (one ``ΔX_z`` shared by
  the whole course, the literal DESIGN.md formula): it drives a brick into a neighbour that is
  taller than the course mean by more than what the adhesive absorbs (``h_adhesive − t_min``,
  0.5 mm at the defaults), which the within-batch height spread of standard bricks exceeds
  routinely (see ``docs/tolerance.md``).
* **Lateral** (uniform for straight and rotated bonds; reduces to "faces on the planes" for a
  straight brick): perpendicular to the face plane, the measured footprint's extreme point
  towards the face plane keeps the design's offset from it (0 for a straight brick whose long
  face lies in the face plane); then along the course (the wall axis ``alignment.axis``) the
  brick is shifted until its measured footprint is ``gap`` from the previous brick's *estimated*
  footprint (closest points, the rule the design generators space bricks by), or, for the
  first brick of a course, until its extreme point towards the start plane keeps the design's
  offset from the start plane. Shifting along the wall axis (not the rotated brick's own axis)
  keeps rotated bricks on the design's centre line, as :func:`~drake_masonry.design.rotated_bond`
  builds them. The last brick of a course is not stretched to the end plane (one cannot keep
  both the gaps and both planes); the resulting end-plane deviation is reported by the
  simulator.
* **Re-check** before execution (:func:`recheck_descent`): the corrected place descent (a
  vertical ``LinearMove`` of the held brick and the open fingers from the pre-place height to
  the release) is swept against the *estimated* as-built wall with FCL boxes and must keep the
  cell's ``place_clearance``. :func:`full_recheck` runs the validator's whole cycle instead
  (``Planner.plan_brick``, ≈ 0.7 s per brick).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.spec.poses import yaw_transform
from drake_masonry.spec.wall import BrickSpec, WallDesign, brick_corners
from drake_masonry.state import PlacedBrick

#: Largest plan distance [m] between design footprints for two bricks of a course to count as
#: neighbours (design gap + this).
NEIGHBOUR_SLACK = 1e-6


#: Plan overlap [m²] above which a brick of the course below supports a brick.
SUPPORT_AREA = 1e-8


# ------------------------------------------------------------------------- 2D rectangles
def rect_xy(X_WO: RigidTransform, size) -> np.ndarray:
    """Footprint corners ``(4, 2)`` [m] in W (x, y), counter-clockwise from above."""
    return brick_corners(X_WO, (size[0], size[1], 1.0), "top")[:, :2]


def _axes(P: np.ndarray) -> np.ndarray:
    e = np.roll(P, -1, axis=0) - P
    n = np.column_stack([-e[:, 1], e[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def rect_penetration(A: np.ndarray, B: np.ndarray) -> float:
    """Penetration depth [m] of two convex polygons ``(k, 2)`` (separating-axis theorem).

    The smallest translation that separates them; 0 if they do not overlap.
    """
    depth = math.inf
    for n in np.vstack([_axes(A), _axes(B)]):
        a, b = A @ n, B @ n
        ov = min(a.max(), b.max()) - max(a.min(), b.min())
        if ov <= 0:
            return 0.0
        depth = min(depth, ov)
    return float(depth)


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances ``(m,)`` of points ``p (m, 2)`` to segment a–b."""
    d = b - a
    t = np.clip(((p - a) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * d), axis=1)


def rect_distance(A: np.ndarray, B: np.ndarray) -> float:
    """Plan distance [m] between two convex polygons; negative = −penetration depth."""
    pen = rect_penetration(A, B)
    if pen > 0:
        return -pen
    best = math.inf
    for P, Q in ((A, B), (B, A)):
        for k in range(len(Q)):
            best = min(best, float(_point_segment(P, Q[k], Q[(k + 1) % len(Q)]).min()))
    return best


# ------------------------------------------------------------------------- wall structure
@dataclass(frozen=True)
class CourseLinks:
    """Per brick id: the previous brick of its course (start side) or None, and supports."""

    previous: dict[str, str | None]
    supports: dict[str, list[str]]


def course_links(wall: WallDesign) -> CourseLinks:
    """Start-side neighbour in the course and the supporting bricks below, from the design."""
    prev: dict[str, str | None] = {}
    sup: dict[str, list[str]] = {}
    axis = wall.alignment.axis[:2]
    fp = {b.id: rect_xy(b.X_WOdesign, b.size) for b in wall.bricks}
    for b in wall.in_build_order():
        same = [o for o in wall.course(b.course) if o.order < b.order]
        cands = []
        for o in same:
            d = rect_distance(fp[b.id], fp[o.id])
            ahead = (b.X_WO.xyz[0] - o.X_WO.xyz[0]) * axis[0] + \
                (b.X_WO.xyz[1] - o.X_WO.xyz[1]) * axis[1]
            if d <= wall.gap + NEIGHBOUR_SLACK and ahead > 0:
                cands.append((d, o.order, o.id))
        prev[b.id] = max(cands, key=lambda c: c[1])[2] if cands else None
        below = [o for o in wall.bricks if o.course == b.course - 1]
        sup[b.id] = [o.id for o in below
                     if rect_penetration(fp[b.id], fp[o.id]) > math.sqrt(SUPPORT_AREA)]
    return CourseLinks(prev, sup)


# ------------------------------------------------------------------------------ correction
@dataclass
class Correction:
    """A corrected placement.

    Attributes:
      X_WOtarget: corrected top-face pose (design yaw, corrected position).
      z_support: the measured support height used [m].
      dz: ``z_target − z_design`` [m].
      dxy: (2,) float, plan shift from the design [m].
    """

    X_WOtarget: RigidTransform
    z_support: float
    dz: float
    dxy: np.ndarray


class Corrector:
    """Computes ``X_WOtarget`` for each brick of ``wall`` from measurements.

    Args:
      wall: the design (alignment planes, gap, adhesive, platform).
      vertical: ``"support"`` (highest measured top under the footprint, default) or
        ``"course"`` (the course mean, shared by the course).
      adhesive: nominal adhesive thickness [m] planned into ``z_target``; default the wall's.
    """

    def __init__(self, wall: WallDesign, vertical: str = "support",
                 adhesive: float | None = None):
        if vertical not in ("support", "course"):
            raise ValueError(f"vertical must be 'support' or 'course', got {vertical!r}")
        self.wall = wall
        self.vertical = vertical
        self.adhesive = wall.adhesive if adhesive is None else float(adhesive)
        self.links = course_links(wall)
        al = wall.alignment
        self.axis = np.asarray(al.axis[:2], float)
        self.n_face = np.asarray(al.face.normal[:2], float)
        self.p_face = np.asarray(al.face.point[:2], float)
        self.n_start = np.asarray(al.start.normal[:2], float)
        self.p_start = np.asarray(al.start.point[:2], float)
        self._design_face_offset = {}
        self._design_start_offset = {}
        for b in wall.bricks:
            P = rect_xy(b.X_WOdesign, b.size)
            self._design_face_offset[b.id] = float(np.max((P - self.p_face) @ self.n_face))
            self._design_start_offset[b.id] = float(np.max((P - self.p_start) @ self.n_start))

    def support_height(self, brick: BrickSpec, footprint: np.ndarray,
                       estimated: dict[str, PlacedBrick], course_mean: float | None) -> float:
        """Measured height [m] of the surface the brick will rest on."""
        if brick.course == 0:
            return float(self.wall.platform_z)
        if self.vertical == "course" and course_mean is not None:
            return float(course_mean)
        tops = [float(estimated[i].X_WO.translation()[2]) for i in self.links.supports[brick.id]
                if i in estimated and rect_penetration(
                    footprint, rect_xy(estimated[i].X_WO, estimated[i].size)) > 0]
        if not tops:  # nothing estimated under it: fall back to every estimated support
            tops = [float(estimated[i].X_WO.translation()[2])
                    for i in self.links.supports[brick.id] if i in estimated]
        if not tops:
            return float(course_mean if course_mean is not None
                         else brick.X_WO.xyz[2] - brick.size[2] - self.adhesive)
        return max(tops)

    def correct(self, brick: BrickSpec, size_measured, estimated: dict[str, PlacedBrick],
                course_mean: float | None = None) -> Correction:
        """The corrected placement of ``brick`` of measured ``size_measured`` (3,) [m].

        Args:
          estimated: the estimated as-built bricks by id (poses with measured top heights).
          course_mean: measured mean top of the course below [m] (``vertical="course"``).
        """
        s = np.asarray(size_measured, float)
        X_d = brick.X_WOdesign
        yaw = brick.yaw
        p = X_d.translation()[:2].copy()
        # 1. perpendicular to the face plane: keep the design offset of the extreme point.
        P = rect_xy(yaw_transform(yaw, [p[0], p[1], 0.0]), s)
        off = float(np.max((P - self.p_face) @ self.n_face))
        p = p - (off - self._design_face_offset[brick.id]) * self.n_face
        # 2. along the wall axis: gap after the previous brick, or the start-plane offset.
        prev_id = self.links.previous[brick.id]
        if prev_id is not None and prev_id in estimated:
            prev = estimated[prev_id]
            Q = rect_xy(prev.X_WO, prev.size)
            p = self._slide_to_gap(p, yaw, s, Q)
        else:
            P = rect_xy(yaw_transform(yaw, [p[0], p[1], 0.0]), s)
            off = float(np.max((P - self.p_start) @ self.n_start))
            # the start normal points against the axis: moving +axis lowers the offset
            p = p + (off - self._design_start_offset[brick.id]) * self.axis
        footprint = rect_xy(yaw_transform(yaw, [p[0], p[1], 0.0]), s)
        z_sup = self.support_height(brick, footprint, estimated, course_mean)
        z = z_sup + s[2] + self.adhesive
        X_t = yaw_transform(yaw, [p[0], p[1], z])
        return Correction(X_t, z_sup, z - float(X_d.translation()[2]),
                          p - X_d.translation()[:2])

    def _slide_to_gap(self, p: np.ndarray, yaw: float, s: np.ndarray, Q: np.ndarray,
                      ) -> np.ndarray:
        """Move ``p`` along the wall axis until the footprint is ``gap`` from polygon Q."""
        gap = self.wall.gap
        u = self.axis
        t = 0.0
        for _ in range(20):
            P = rect_xy(yaw_transform(yaw, [p[0] + t * u[0], p[1] + t * u[1], 0.0]), s)
            d = rect_distance(P, Q)
            err = gap - d
            if abs(err) < 1e-12:
                break
            # d grows (locally linearly) with t at the rate of the separating direction's
            # component along u; the secant from a small probe step gives it.
            h = 1e-6
            P2 = rect_xy(yaw_transform(yaw, [p[0] + (t + h) * u[0],
                                             p[1] + (t + h) * u[1], 0.0]), s)
            rate = (rect_distance(P2, Q) - d) / h
            if rate <= 1e-3:  # moving along u does not open the gap here: push ahead
                t += max(err, 1e-4)
                continue
            t += err / rate
        return p + t * u
