"""The course-top raster's rectangle without trimesh: the same transform, bit for bit.

Frames: W world (2-D: its x, y). Units: m.
"""

import math

import numpy as np
import pytest
import trimesh

from drake_masonry.sensing.course_top import footprint_polygon_of
from drake_masonry.sensing.raster import course_top_raster, oriented_bounds_2d
from conftest import shipped


def _course_corners(wall, course: int) -> np.ndarray:
    polys = [footprint_polygon_of((b.X_WOdesign, b.size), "test")[0] for b in wall.course(course)]
    return np.concatenate([np.asarray(p.exterior.coords)[:, :2] for p in polys])


def _point_sets(rng):
    """Course corners of the shipped walls, then rectangles (four tied edges), rotated and
    shifted rectangles, and random clouds."""
    for name in ("nonstandard_28", "running_bond_21", "running_bond_halves"):
        wall, _ = shipped(name, "ur10e_cell")
        for c in sorted({b.course for b in wall.bricks}):
            yield _course_corners(wall, c)
    square = np.array([[0.0, 0.0], [0.588, 0.0], [0.588, 0.092], [0.0, 0.092]])
    yield square
    for _ in range(40):
        a = rng.uniform(-math.pi, math.pi)
        R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        yield square @ R.T * rng.uniform(0.2, 3.0) + rng.uniform(-2.0, 2.0, 2)
        yield rng.normal(size=(int(rng.integers(3, 60)), 2)) * rng.uniform(0.01, 2.0, 2)


def test_oriented_bounds_equal_trimesh_bit_for_bit(rng):
    n = 0
    for P in _point_sets(rng):
        T_ref, ext_ref = trimesh.bounds.oriented_bounds_2D(P)
        T, ext = oriented_bounds_2d(P)
        assert np.array_equal(T, T_ref) and np.array_equal(ext, ext_ref)
        n += 1
    assert n > 90


def test_oriented_bounds_numbers():
    """A 2 × 1 rectangle at 30°, centred at (1, 2): extents (2, 1), the points centred."""
    a = math.radians(30.0)
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    P = np.array([[-1.0, -0.5], [1.0, -0.5], [1.0, 0.5], [-1.0, 0.5]]) @ R.T + [1.0, 2.0]
    T, ext = oriented_bounds_2d(P)
    np.testing.assert_allclose(ext, [2.0, 1.0], atol=1e-12)
    moved = (T[:2, :2] @ P.T).T + T[:2, 2]
    np.testing.assert_allclose(np.abs(moved), [[1.0, 0.5]] * 4, atol=1e-12)
    assert math.atan2(T[0, 1], T[0, 0]) % math.pi == pytest.approx(a, abs=1e-12)  # long side


def test_course_top_raster_of_the_shipped_walls_unchanged():
    """The rasters of nonstandard_28 equal those of trimesh's rectangle (pass by pass)."""
    wall, _ = shipped("nonstandard_28", "ur10e_cell")
    for c in sorted({b.course for b in wall.bricks}):
        fps = [(b.X_WOdesign, b.size) for b in wall.course(c)]
        got = course_top_raster(fps, 0.15, n_passes=2, margin=0.01)
        T2, ext = trimesh.bounds.oriented_bounds_2D(_course_corners(wall, c))
        T_inv = np.linalg.inv(T2)
        u = T_inv[:2, 0] / np.linalg.norm(T_inv[:2, 0])
        start = T_inv[:2, 2] + ((0.5 / 2 - 0.5) * ext[1]) * np.array([-u[1], u[0]]) \
            - (ext[0] / 2 + 0.01) * u
        np.testing.assert_allclose(got[0][0].translation()[:2], start, atol=1e-12)
