"""Course-top estimate: the height of a course from its scanned top points, outliers rejected
per brick footprint.

Frames: W world. Units: m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

from drake_masonry.sensing.scan import ScanData
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.wall import brick_corners, brick_size3


@dataclass
class CourseTopEstimate:
    """As-built height of a course from the points on its bricks' top faces.

    Attributes:
      z_top_mean: mean height of the accepted top-face points [m].
      z_std: their standard deviation [m].
      n_points: accepted points.
      z_top_per_brick: (k,) float mean height per footprint [m] (NaN where none).
      n_rejected: points inside the footprints rejected as outliers (spill, debris).
    """

    z_top_mean: float
    z_std: float
    n_points: int
    z_top_per_brick: np.ndarray
    n_rejected: int


def footprint_polygon_of(item, who: str) -> tuple[Polygon, float | None]:
    """(top-face polygon in W (x, y) [m], its height [m] or None) of ``(X_WO, size (3,) [m])``
    or of a shapely Polygon (height None); ``who`` names the caller in errors."""
    if isinstance(item, Polygon):
        return item, None
    try:
        X_WO, size = item
    except (TypeError, ValueError):
        raise InputError(f"{who}: a footprint must be (X_WO, size) or a shapely Polygon") from None
    p_W = brick_corners(X_WO, brick_size3(size, who), "top")
    return Polygon(p_W[:, :2]), float(X_WO.translation()[2])


def estimate_course_top(scan: ScanData, course_footprints: Sequence, exclude_edge: float = 0.005,
                        *, label: str = "", min_points: int = 20, mad_k: float = 4.0,
                        min_sigma: float = 1e-5) -> CourseTopEstimate:
    """Mean height of the scan points on a course's top faces (its as-built height).

    Points count only if they fall inside a brick footprint shrunk by ``exclude_edge`` (so edges,
    chamfers and gaps are out); of those, points farther than ``mad_k`` robust sigmas
    (1.4826 · MAD, at least ``min_sigma``) from the median of *their brick's* points are
    rejected (adhesive spill, debris) — per brick, since neighbouring bricks of one course
    differ in height by more than the noise.

    Args:
      scan: the scan over the course (simulated or recorded).
      course_footprints: list of ``(X_WO, size (3,))`` per brick or shapely Polygons in W (x, y).
      exclude_edge: distance from a footprint edge within which points are ignored [m].
      label: course name for messages.
      min_points: fewest accepted points.
      mad_k: rejection threshold in robust sigmas [-].
      min_sigma: floor of the robust sigma [m] (zero-noise scans).

    Returns:
      CourseTopEstimate.
    """
    who = f"course top scan {label}" if label else "course top scan"
    if not course_footprints:
        raise InputError(f"{who}: no brick footprints given")
    polys = [footprint_polygon_of(f, who)[0].buffer(-exclude_edge) for f in course_footprints]
    pts = scan.p_W[np.all(np.isfinite(scan.p_W), axis=1)]
    which = _footprint_index(pts, polys)
    sel = which >= 0
    z = pts[sel, 2]
    brick = which[sel]
    if len(z) < min_points:
        raise InputError(f"{who}: only {len(z)} points on the course's top faces, "
                         f"need ≥ {min_points}")
    # Outliers are rejected per brick footprint: real bricks of one course differ in height
    # by far more than the sensor noise, so one course-wide median would discard whole bricks.
    keep = np.zeros(len(z), dtype=bool)
    for k in range(len(polys)):
        on = np.flatnonzero(brick == k)
        keep[on[_consistent(z[on], mad_k, min_sigma)]] = True
    if np.count_nonzero(keep) < min_points:
        raise InputError(f"{who}: only {np.count_nonzero(keep)} consistent points on the "
                         f"course's top faces, need ≥ {min_points}")
    zk = z[keep]
    per = np.array([float(np.mean(z[keep & (brick == k)])) if np.any(keep & (brick == k))
                    else math.nan for k in range(len(polys))])
    return CourseTopEstimate(z_top_mean=float(np.mean(zk)), z_std=float(np.std(zk)),
                             n_points=int(len(zk)), z_top_per_brick=per,
                             n_rejected=int(np.count_nonzero(~keep)))


def _footprint_index(p_W: np.ndarray, polys: list[Polygon]) -> np.ndarray:
    """(m,) int index of the first polygon containing each point (m, 3) [m] in (x, y), or −1."""
    which = np.full(len(p_W), -1, dtype=int)
    for k, poly in enumerate(polys):
        if not poly.is_empty:
            which[shapely.contains_xy(poly, p_W[:, 0], p_W[:, 1]) & (which < 0)] = k
    return which


def _consistent(z: np.ndarray, mad_k: float, min_sigma: float) -> np.ndarray:
    """(m,) bool heights ``z`` [m] within ``mad_k`` robust sigmas (1.4826 · MAD, at least
    ``min_sigma`` [m]) of their median, iterated on the kept ones (at most 5 rounds)."""
    keep = np.ones(len(z), dtype=bool)
    if len(z) == 0:
        return keep
    for _ in range(5):
        med = float(np.median(z[keep]))
        sig = max(1.4826 * float(np.median(np.abs(z[keep] - med))), min_sigma)
        new = np.abs(z - med) <= mad_k * sig
        if np.array_equal(new, keep):
            break
        keep = new
    return keep
