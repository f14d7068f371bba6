"""Laser scan rasters: straight sensor passes over a brick or a course top.

Frames: W world (+z up), S laser sensor (+z along the beam), O brick (top-face centre).
Units: m, rad. A raster is a list of passes ``(X_WS_start, X_WS_end)``, run in order with the
laser on along each pass; successive passes alternate direction (boustrophedon).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from shapely.geometry import LineString, MultiPoint, Polygon
from shapely.geometry.polygon import orient

from drake_masonry.sensing.course_top import footprint_polygon_of
from drake_masonry.spec.cell import LaserSpec
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import yaw_of
from drake_masonry.spec.wall import brick_size3

BRICK_PASS_ANGLE = math.pi / 4  # [rad] default angle of brick-scan passes to the brick's +x


def sensor_down(yaw: float = 0.0) -> RotationMatrix:
    """``R_WS`` of a sensor with its beam (+z_S) pointing down (−z_W), +x_S at ``yaw`` [rad]."""
    return RotationMatrix.MakeZRotation(yaw) @ RotationMatrix.MakeXRotation(math.pi)


def scan_raster(center_W, yaw: float, extent_xy, working_distance: float, pass_spacing: float,
                margin: float = 0.0, R_WS: RotationMatrix | None = None,
                pass_angle: float = 0.0) -> list[tuple[RigidTransform, RigidTransform]]:
    """Straight boustrophedon passes covering a horizontal rectangle.

    Args:
      center_W: (3,) float, centre of the rectangle on the scanned surface [m].
      yaw: rotation of the rectangle's +x about +z_W [rad].
      extent_xy: (2,) float, rectangle size along its x and y [m].
      working_distance: height of the sensor origin above the surface [m].
      pass_spacing: perpendicular distance between neighbouring passes [m].
      margin: extra coverage added on every side of the rectangle [m].
      R_WS: sensor orientation for every sample; default :func:`sensor_down` along the passes.
      pass_angle: direction of the passes relative to the rectangle's +x [rad]; each pass is the
        chord of the (margin-grown) rectangle along that direction, so the path length is
        ≈ area / pass_spacing whatever the angle.

    Returns:
      list of ``(X_WS_start, X_WS_end)`` per pass, in scan order (directions alternate).
    """
    c, half = _raster_region(center_W, extent_xy, pass_spacing, margin)
    rect = Polygon([(-half[0], -half[1]), (half[0], -half[1]), (half[0], half[1]),
                    (-half[0], half[1])])
    u = np.array([math.cos(pass_angle), math.sin(pass_angle)])
    nrm = np.array([-u[1], u[0]])
    h_nrm = abs(nrm[0]) * half[0] + abs(nrm[1]) * half[1]
    n_pass = max(1, math.ceil(2 * h_nrm / pass_spacing - 1e-9))
    reach = 2 * float(np.sum(half))
    R_WL = RotationMatrix.MakeZRotation(yaw).matrix()[:2, :2]
    if R_WS is None:
        R_WS = sensor_down(yaw + pass_angle)
    passes = []
    for j in range(n_pass):
        o = (j - (n_pass - 1) / 2) * pass_spacing
        line = LineString([o * nrm - reach * u, o * nrm + reach * u])
        chord = rect.intersection(line)
        if chord.is_empty or chord.length <= 1e-9:
            continue
        a, b = np.asarray(chord.coords)[[0, -1]]
        if (b - a) @ u < 0:
            a, b = b, a
        if len(passes) % 2:
            a, b = b, a
        ends = []
        for q in (a, b):
            p = c + np.append(R_WL @ q, working_distance)
            ends.append(RigidTransform(R_WS, p))
        passes.append((ends[0], ends[1]))
    return passes


def _raster_region(center_W, extent_xy, pass_spacing: float, margin: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Checked ``(centre (3,) [m], half sizes (2,) [m] grown by margin)`` of a raster."""
    c = np.asarray(center_W, dtype=float).reshape(-1)
    ext = np.asarray(extent_xy, dtype=float).reshape(-1)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise InputError(f"scan raster: center_W must be 3 finite numbers, got {center_W!r}")
    if ext.shape != (2,) or not np.all(np.isfinite(ext)) or np.any(ext < 0):
        raise InputError(f"scan raster: extent_xy must be 2 non-negative numbers, "
                         f"got {extent_xy!r}")
    if not (pass_spacing > 0 and math.isfinite(pass_spacing)):
        raise InputError(f"scan raster: pass_spacing must be > 0, got {pass_spacing}")
    if not (margin >= 0 and math.isfinite(margin)):
        raise InputError(f"scan raster: margin must be ≥ 0, got {margin}")
    half = ext / 2 + margin
    if np.any(half <= 0):
        raise InputError("scan raster: the rectangle (with margin) has zero area")
    return c, half


def brick_scan_raster(nominal_X_WO: RigidTransform, nominal_size, laser: LaserSpec,
                      pass_angle: float = BRICK_PASS_ANGLE, R_WS: RotationMatrix | None = None
                      ) -> list[tuple[RigidTransform, RigidTransform]]:
    """The raster over a brick on the pickup platform: passes at 45° to its axes by default.

    Covers the brick's nominal top face grown by ``laser.scan_margin`` on every side, at
    ``laser.working_distance`` above it, ``laser.pass_spacing`` between passes.

    Args:
      nominal_X_WO: nominal brick pose (top-face centre).
      nominal_size: (3,) float, nominal [length, width, height] [m].
      laser: sensor and scan settings (working distance, pass spacing, margin).
      pass_angle: pass direction relative to the brick's +x [rad]; 45° crosses all four edges.
      R_WS: sensor orientation for every sample (e.g. the grasp's); default
        :func:`sensor_down` along the passes.

    Returns:
      list of ``(X_WS_start, X_WS_end)``; see :func:`scan_raster`.
    """
    size = brick_size3(nominal_size, "brick scan raster")
    return scan_raster(nominal_X_WO.translation(), yaw_of(nominal_X_WO.rotation()), size[:2],
                       laser.working_distance, laser.pass_spacing, laser.scan_margin,
                       R_WS=R_WS, pass_angle=pass_angle)


def course_top_raster(course_footprints: Sequence, working_distance: float, n_passes: int = 2,
                      margin: float = 0.01, z_top: float | None = None,
                      R_WS: RotationMatrix | None = None
                      ) -> list[tuple[RigidTransform, RigidTransform]]:
    """Passes along a course: straight lines along the long axis of its minimum-area rectangle
    (:func:`oriented_bounds_2d`). The first pass runs towards −x of W (towards −y for a course
    along y), from its start ``margin`` beyond the course's end; the passes alternate.

    Args:
      course_footprints: list of ``(X_WO, size (3,))`` per brick or shapely Polygons.
      working_distance: sensor height above the course top [m].
      n_passes: passes along the course, evenly spread across its width (at (i + ½)/n).
      margin: run-in/run-out beyond the course ends [m].
      z_top: nominal course top height [m]; default the highest footprint X_WO height
        (required for polygons).
      R_WS: sensor orientation; default :func:`sensor_down` along the course.

    Returns:
      list of ``(X_WS_start, X_WS_end)``.
    """
    who = "course top raster"
    if not course_footprints:
        raise InputError(f"{who}: no brick footprints given")
    if n_passes < 1:
        raise InputError(f"{who}: n_passes must be ≥ 1, got {n_passes}")
    polys, zs = zip(*(footprint_polygon_of(f, who) for f in course_footprints))
    zs = [zz for zz in zs if zz is not None]
    if z_top is None:
        if not zs:
            raise InputError(f"{who}: z_top is required when the footprints are polygons")
        z_top = max(zs)
    corners = np.concatenate([np.asarray(p.exterior.coords)[:, :2] for p in polys])
    T2, ext = oriented_bounds_2d(corners)
    T_inv = np.linalg.inv(T2)
    ext = np.asarray(ext, dtype=float)
    axis_long = 0 if ext[0] >= ext[1] else 1
    yaw = math.atan2(T_inv[1, axis_long], T_inv[0, axis_long])
    length, width = ext[axis_long], ext[1 - axis_long]
    c = T_inv[:2, 2]
    u = np.array([math.cos(yaw), math.sin(yaw)])
    nrm = np.array([-u[1], u[0]])
    if R_WS is None:
        R_WS = sensor_down(yaw)
    out = []
    for i in range(n_passes):
        o = ((i + 0.5) / n_passes - 0.5) * width
        a = c + o * nrm - (length / 2 + margin) * u
        b = c + o * nrm + (length / 2 + margin) * u
        if i % 2:
            a, b = b, a
        z = z_top + working_distance
        out.append((RigidTransform(R_WS, [a[0], a[1], z]), RigidTransform(R_WS, [b[0], b[1], z])))
    return out


def oriented_bounds_2d(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The minimum-area rectangle around 2-D points, as ``trimesh.bounds.oriented_bounds_2D``
    finds it (every edge of the convex hull tried as a side; the first of the smallest area
    kept), with the convex hull from shapely (GEOS: no scipy or trimesh at start-up) and the
    direction of its long side fixed by a rule instead of by the hull's edge order: the
    returned frame's +x points towards −x of the input (towards −y where the long side is
    perpendicular to x, to 1e-9).

    Args:
      points: ``(n, 2)`` float [m], spanning an area.

    Returns:
      ``(T (3, 3), extents (2,))``: the homogeneous 2-D transform that moves the points so that
      their rectangle is axis-aligned and centred at the origin, longer side along +x, and
      the rectangle's side lengths [m] (longer first).

    Raises:
      InputError: the points are collinear or coincide (no rectangle of positive area).
    """
    hull = MultiPoint(np.asarray(points, float)).convex_hull
    if not isinstance(hull, Polygon):
        raise InputError(f"oriented bounds: the {len(points)} points span no area "
                         f"(their hull is a {hull.geom_type})")
    corners = np.asarray(orient(hull, 1.0).exterior.coords)[:-1]  # counter-clockwise
    u = np.roll(corners, -1, axis=0) - corners  # the hull's edges
    norm = np.sqrt(np.dot(u**2, [1, 1]))
    keep = norm > 1e-10
    u = u[keep] / norm[keep].reshape((-1, 1))
    x, y = np.dot(u, corners.T), np.dot(np.fliplr(u) * [-1.0, 1.0], corners.T)
    bounds = np.column_stack((x.min(axis=1), y.min(axis=1), x.max(axis=1), y.max(axis=1)))
    extents = np.diff(bounds.reshape((-1, 2, 2)), axis=1).reshape((-1, 2))
    k = np.prod(extents, axis=1).argmin()
    ext = extents[k]
    T = _planar(-bounds[k][:2] - ext * 0.5, float(np.arctan2(*u[k][::-1])))
    if ext[1] > ext[0]:
        T, ext = np.dot(_planar(np.zeros(2), np.pi / 2), T), ext[::-1]
    # the long side's direction in the input, T⁻¹'s first column (= T's first row, a rotation)
    along = T[0, :2]
    if along[0] > 1e-9 or (abs(along[0]) <= 1e-9 and along[1] > 0.0):
        T = np.dot(_planar(np.zeros(2), np.pi), T)  # turned half a turn: still centred
    return T, ext


def _planar(offset: np.ndarray, theta: float) -> np.ndarray:
    """``(3, 3)``: 2-D homogeneous transform, rotation by ``-theta`` [rad] then ``offset`` [m]
    (trimesh's ``planar_matrix``)."""
    T = np.eye(3)
    c, s = np.cos(theta), np.sin(theta)
    T[0, :2] = [c, s]
    T[1, :2] = [-s, c]
    T[:2, 2] = offset
    return T
