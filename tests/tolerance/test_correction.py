"""Tests of drake_masonry.tolerance.correction and .physics: corrections from measurements,
the descent re-check and the exact vertical-box tests.

Frames: W world, T TCP, O brick (top-face centre). Units: metres, radians.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from drake_masonry.spec.cell import shipped_ur10e_cell
from drake_masonry.spec.poses import yaw_transform
from drake_masonry.spec.wall import running_bond, shipped_walls
from drake_masonry.state import PlacedBrick
from drake_masonry.tolerance.correction import Corrector, course_links
from drake_masonry.tolerance.geometry import (
    BoxSet,
    brick_box,
    rect_distance,
    rect_of,
    rect_penetration,
)
from drake_masonry.tolerance.physics import ToolSweep


def placed_boxes(bricks: list[PlacedBrick], courses: dict[str, int] | None = None) -> BoxSet:
    """A BoxSet of placed bricks (``courses``: brick id → course, default 0)."""
    out = BoxSet(len(bricks))
    for b in bricks:
        out.add(brick_box(b.id, b.X_WO, b.size), (courses or {}).get(b.id, 0))
    return out


def _design_estimates(wall, upto=None):
    return placed_boxes([PlacedBrick(b.id, b.X_WOdesign, np.asarray(b.size, float))
                         for b in wall.in_build_order() if upto is None or b.order < upto],
                        {b.id: b.course for b in wall.bricks})


def _estimates(bricks: dict, wall):
    return placed_boxes(list(bricks.values()), {b.id: b.course for b in wall.bricks})


def test_rect_distance_and_penetration():
    A = rect_of(RigidTransform(), [2.0, 1.0, 1.0])
    B = rect_of(RigidTransform([2.5, 0.0, 0.0]), [2.0, 1.0, 1.0])
    assert rect_distance(A, B) == pytest.approx(0.5)
    C = rect_of(RigidTransform([1.9, 0.0, 0.0]), [2.0, 1.0, 1.0])
    assert rect_penetration(A, C) == pytest.approx(0.1)
    assert rect_distance(A, C) == pytest.approx(-0.1)
    # corner to corner at 45°: distance is the diagonal gap
    D = rect_of(yaw_transform(0.0, [3.0, 2.0, 0.0]), [2.0, 1.0, 1.0])
    assert rect_distance(A, D) == pytest.approx(math.hypot(1.0, 1.0))
    # rotated 45° and just touching the corner: no penetration
    E = rect_of(yaw_transform(math.pi / 4, [1.0 + math.sqrt(0.5), 0.0, 0.0]), [1.0, 1.0, 1.0])
    assert rect_penetration(A, E) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("name", ["running_bond_21", "nonstandard_28"])
def test_nominal_measurements_reproduce_the_design(name):
    wall = shipped_walls()[name]
    dut = Corrector(wall)
    for b in wall.in_build_order():
        est = _design_estimates(wall, b.order)
        corr = dut.correct(b, b.size, est)
        assert corr.X_WOtarget.IsNearlyEqualTo(b.X_WOdesign, 1e-9), b.id


def test_course_links_of_running_bond():
    wall = running_bond(3, 3)
    links = course_links(wall)
    assert links.previous["c0b0"] is None and links.previous["c0b1"] == "c0b0"
    assert links.previous["c1b0"] is None and links.previous["c1b2"] == "c1b1"
    assert sorted(links.supports["c1b0"]) == ["c0b0", "c0b1"]
    assert links.supports["c0b0"] == []


def test_lateral_correction_of_oversize_bricks():
    wall = running_bond(2, 3)
    dut = Corrector(wall)
    L, w, h = wall.bricks[0].size
    est = {}
    shifts = []
    for b in wall.course(0):
        s = np.array([L + 0.004, w + 0.002, h])  # 4 mm longer, 2 mm wider
        corr = dut.correct(b, s, _estimates(est, wall))
        est[b.id] = PlacedBrick(b.id, corr.X_WOtarget, s)
        shifts.append(corr.dxy)
        # the long face stays on the face plane (y = 0), the start face after the gap
        P = rect_of(corr.X_WOtarget, s).corners()
        assert P[:, 1].min() == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose([d[0] for d in shifts], [0.002, 0.006, 0.010], atol=1e-9)
    np.testing.assert_allclose([d[1] for d in shifts], [0.001] * 3, atol=1e-12)
    ids = [b.id for b in wall.course(0)]
    for a, b in zip(ids, ids[1:], strict=False):
        d = rect_distance(rect_of(est[a].X_WO, est[a].size), rect_of(est[b].X_WO, est[b].size))
        assert d == pytest.approx(wall.gap, abs=1e-9)


def test_rotated_bricks_keep_the_gap_to_the_estimated_previous_brick():
    wall = shipped_walls()["nonstandard_28"]
    dut = Corrector(wall)
    rng = np.random.default_rng(3)
    est = {}
    for b in wall.in_build_order():
        s = np.asarray(b.size) + rng.uniform(-0.003, 0.003, 3)
        corr = dut.correct(b, s, _estimates(est, wall))
        est[b.id] = PlacedBrick(b.id, corr.X_WOtarget, s)
        prev = dut.links.previous[b.id]
        if prev is not None:
            d = rect_distance(rect_of(est[prev].X_WO, est[prev].size),
                              rect_of(corr.X_WOtarget, s))
            assert d == pytest.approx(wall.gap, abs=1e-9), b.id
        # yaw is the design's; the height is the highest support + h + adhesive
        assert abs(corr.X_WOtarget.rotation().ToAngleAxis().angle()
                   - b.X_WOdesign.rotation().ToAngleAxis().angle()) < 1e-12
        assert corr.X_WOtarget.translation()[2] == pytest.approx(
            corr.z_support + s[2] + wall.adhesive, abs=1e-12)


def test_vertical_support_vs_course_mean():
    wall = running_bond(2, 3)
    est = _design_estimates(wall, 3)
    i = est.index["c0b1"]
    z = est.boxes[i].z_hi + 0.002  # the middle brick of course 0 is 2 mm taller
    est.set_top(i, z)
    b = wall.brick("c1b0")  # rests on c0b0 and c0b1
    mean = float(np.mean([e.z_hi for e in est.boxes]))
    sup = Corrector(wall, "support").correct(b, b.size, est, mean)
    crs = Corrector(wall, "course").correct(b, b.size, est, mean)
    assert sup.z_support == pytest.approx(z, abs=1e-12)
    assert crs.z_support == pytest.approx(mean, abs=1e-12)
    with pytest.raises(ValueError, match="vertical"):
        Corrector(wall, "median")


def test_descent_boxes_geometry():
    cell = shipped_ur10e_cell()
    X_OT = cell.tool.X_OT.to_rigid_transform()
    X_WO = RigidTransform([0.3, 0.05, 0.5])
    size = [0.194, 0.092, 0.057]
    boxes = ToolSweep(cell).boxes(brick_box("b", X_WO, size), X_WO @ X_OT, rise=0.1)
    held, f1, f2 = boxes
    lo, hi = held.bounds[:3], held.bounds[3:]
    np.testing.assert_allclose(lo, [0.3 - 0.097, 0.05 - 0.046, 0.5 - 0.057], atol=1e-12)
    np.testing.assert_allclose(hi, [0.3 + 0.097, 0.05 + 0.046, 0.6], atol=1e-12)
    g = cell.tool.gripper
    for f in (f1, f2):
        lo, hi = f.bounds[:3], f.bounds[3:]
        # the open fingers sit beside the long faces with the opening clearance
        gap = min(abs(lo[1] - (0.05 + 0.046)), abs((0.05 - 0.046) - hi[1]))
        assert gap == pytest.approx(g.opening_clearance + 0.5 * (g.grip_width - 0.092), abs=1e-9)
        # fingertip: finger_tip_z beyond T (T is 25 mm under the top face)
        assert lo[2] == pytest.approx(0.5 - 0.025 - g.finger_tip_z, abs=1e-9)


@pytest.mark.parametrize("factor", [0.1, 1.0, 10.0])
def test_recheck_at_the_clearance_boundary(factor):
    cell = shipped_ur10e_cell()
    wall = running_bond(1, 2)
    a, b = wall.in_build_order()
    c = cell.motion.place_clearance
    # neighbour `factor × clearance` away from the held brick's end face
    shift = wall.gap - factor * c
    X_t = RigidTransform(b.X_WOdesign.translation() - [shift, 0.0, 0.0])
    r = ToolSweep(cell).recheck(X_t, b.size, placed_boxes([PlacedBrick(a.id, a.X_WOdesign,
                                                                       np.asarray(a.size))]))
    if factor <= 1.0:
        assert r.min_distance == pytest.approx(factor * c, abs=1e-7)
        assert r.pair == ("held_brick", a.id)
    else:  # farther than the clearance: skipped by the bounds test
        assert r.min_distance >= factor * c - 1e-7
    assert r.ok(c) == (factor >= 1.0)


def test_recheck_reports_penetration_depth():
    cell = shipped_ur10e_cell()
    wall = running_bond(1, 2)
    a, b = wall.in_build_order()
    X_t = RigidTransform(b.X_WOdesign.translation() - [wall.gap + 0.002, 0.0, 0.0])
    r = ToolSweep(cell).recheck(X_t, b.size, placed_boxes([PlacedBrick(a.id, a.X_WOdesign,
                                                                       np.asarray(a.size))]))
    assert r.min_distance == pytest.approx(-0.002, abs=1e-6)
    assert not r.ok(0.0)


def test_sweep_needs_vertical_fingers():
    cell = shipped_ur10e_cell()
    X_WO = RigidTransform([0.3, 0.05, 0.5])
    held = brick_box("b", X_WO, [0.194, 0.092, 0.057])
    X_WTtilted = RigidTransform(RollPitchYaw(math.pi - 0.1, 0.0, 0.0), [0.3, 0.05, 0.475])
    with pytest.raises(ValueError, match="TCP z axis must be vertical"):
        ToolSweep(cell).boxes(held, X_WTtilted, rise=0.1)
