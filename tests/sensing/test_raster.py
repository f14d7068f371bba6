"""The course-top raster's rectangle without trimesh or scipy: trimesh's rectangle, its long side
turned by the direction rule.

Frames: W world (2-D: its x, y). Units: m.
"""

import math

import numpy as np
import pytest
import trimesh

from drake_masonry.sensing.course_top import footprint_polygon_of
from drake_masonry.sensing.raster import course_top_raster, oriented_bounds_2d
from drake_masonry.spec.errors import InputError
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


def _long_side(T: np.ndarray) -> np.ndarray:
    """The direction in the input of the rectangle frame's +x (T's rotation's first row)."""
    return T[0, :2]


def test_oriented_bounds_are_trimesh_rectangle_with_the_direction_rule(rng):
    """Every point set: trimesh's extents (1e-12 m) and its transform or that transform turned
    by half a turn (1e-12), the one whose long side points towards −x (−y when along y)."""
    n = 0
    for P in _point_sets(rng):
        T_ref, ext_ref = trimesh.bounds.oriented_bounds_2D(P)
        T, ext = oriented_bounds_2d(P)
        np.testing.assert_allclose(ext, ext_ref, rtol=0, atol=1e-12)
        half_turn = np.diag([-1.0, -1.0, 1.0]) @ T_ref
        same = np.allclose(T, T_ref, rtol=0, atol=1e-12)
        assert same or np.allclose(T, half_turn, rtol=0, atol=1e-12), (T, T_ref)
        u = _long_side(T)
        assert u[0] < -1e-9 or (abs(u[0]) <= 1e-9 and u[1] < 0.0), u
        n += 1
    assert n > 90


def test_oriented_bounds_need_an_area():
    """Collinear or coincident points: a one-line error, not a hull library's traceback."""
    for P in (np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), np.zeros((4, 2))):
        with pytest.raises(InputError, match="span no area"):
            oriented_bounds_2d(P)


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


def test_course_top_raster_of_the_shipped_walls_runs_towards_minus_x():
    """The rasters of nonstandard_28 on trimesh's rectangle, long side towards −x: the first
    pass starts at the course's +x end (1e-12 m), each course the same way."""
    wall, _ = shipped("nonstandard_28", "ur10e_cell")
    for c in sorted({b.course for b in wall.bricks}):
        fps = [(b.X_WOdesign, b.size) for b in wall.course(c)]
        got = course_top_raster(fps, 0.15, n_passes=2, margin=0.01)
        T2, ext = trimesh.bounds.oriented_bounds_2D(_course_corners(wall, c))
        T_inv = np.linalg.inv(T2)
        u = T_inv[:2, 0] / np.linalg.norm(T_inv[:2, 0])
        u = u if u[0] < 0 else -u
        start = T_inv[:2, 2] + ((0.5 / 2 - 0.5) * ext[1]) * np.array([-u[1], u[0]]) \
            - (ext[0] / 2 + 0.01) * u
        np.testing.assert_allclose(got[0][0].translation()[:2], start, atol=1e-12)
        a, b = (X.translation()[:2] for X in got[0])
        assert b[0] < a[0] - 0.5 and abs(b[1] - a[1]) < 1e-9
