"""The facade's lintel on the track cell's pickup platform: along the pallet axis its brick scan
starts inside the arm's inner workspace; across the platform (the cell's ``pickup_long``) its
scan and its grasp are in reach and clear, and its whole cycle plans at its station.

Frames: W world, B robot base, T TCP, S laser, O brick. Units: metres."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.kinematics.arm import robot_arm
from drake_masonry.plan import Scan
from drake_masonry.planner.frames import grasp_target
from drake_masonry.sensing.raster import brick_scan_raster
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.io import load_yaml_model
from drake_masonry.spec.poses import yaw_of
from drake_masonry.spec.wall import WallDesign

STATION = 4.5  # [m] the station that lays c15lintel0 (plan_stations on the shipped cell)


@lru_cache(maxsize=1)
def _inputs():
    cell = Workcell.load(PLANNING_DIR / "cells" / "irb4600_track_cell.yaml")
    wall = load_yaml_model(PLANNING_DIR / "walls" / "facade_1000.yaml", WallDesign)
    lintel = next(b for b in wall.bricks if b.id == "c15lintel0")
    return wall, cell, lintel


def _scan_and_grasp_B(X_WO, flip: bool):
    """TCP targets in B of every pass end of the lintel's brick scan (sensor oriented like the
    grasp, as the planner scans) and of its grasp, and whether each has an IK solution."""
    _, cell, lintel = _inputs()
    arm = robot_arm(cell.robot)
    X_BW = cell.X_WB(STATION).inverse()
    X_TF = cell.tool.X_FT.to_rigid_transform().inverse()
    X_TS = cell.tool.laser.X_TS.to_rigid_transform()
    X_WTgrasp = grasp_target(X_WO, cell.tool.X_OT.to_rigid_transform(), flip)
    passes = brick_scan_raster(X_WO, lintel.size, cell.tool.laser,
                               R_WS=X_WTgrasp.rotation() @ X_TS.rotation())
    targets = [X_WS @ X_TS.inverse() for a, b in passes for X_WS in (a, b)] + [X_WTgrasp]
    p_BT = np.array([(X_BW @ X).translation() for X in targets])
    reach = [bool(arm.ik_all(X_BW @ X @ X_TF)) for X in targets]
    return p_BT, reach


def test_along_the_pallet_the_lintel_scan_starts_inside_the_inner_workspace():
    """pickup_X_WO (yaw 0): the brick's axis points away from the base, its near end 0.6 m
    from axis 1; the first pass starts with the TCP at (0.334, 0.574, 0.207) m in B, 0.664 m
    from axis 1: no IK solution on either grasp (2 of 80 pass ends unreachable; 12 with the
    flipped grasp, whose TCP trails the spot towards the base), the grasp itself is."""
    _, cell, lintel = _inputs()
    X_WO = cell.pickup_pose(lintel.size[2], STATION)  # no length: the pallet pose
    p_BT, reach = _scan_and_grasp_B(X_WO, False)
    np.testing.assert_allclose(p_BT[0], [0.334, 0.574457, 0.207], atol=1e-6)
    assert np.hypot(*p_BT[0, :2]) == pytest.approx(0.6645, abs=1e-4)
    assert not reach[0] and reach.count(False) == 2 and reach[-1]
    _, reach_flipped = _scan_and_grasp_B(X_WO, True)
    assert not reach_flipped[0] and reach_flipped.count(False) == 12 and reach_flipped[-1]


def test_across_the_platform_every_scan_pass_and_both_grasps_have_ik_solutions():
    """pickup_long (yaw 90°, the same centre, 1.092 m from axis 1): every TCP of the scan is
    at least 1.084 m (0.864 m with the flipped grasp) from axis 1, and every pass end and the
    grasp have IK solutions on both grasps."""
    _, cell, lintel = _inputs()
    X_WO = cell.pickup_pose(lintel.size[2], STATION, lintel.size[0])
    assert yaw_of(X_WO.rotation()) == pytest.approx(np.pi / 2, abs=1e-12)
    for flip, r_min in ((False, 1.0841), (True, 0.8641)):
        p_BT, reach = _scan_and_grasp_B(X_WO, flip)
        assert len(reach) == 81 and all(reach), flip
        assert np.min(np.hypot(p_BT[:-1, 0], p_BT[:-1, 1])) == pytest.approx(r_min, abs=1e-4)


def test_the_lintel_cycle_plans_at_its_station_from_the_across_pose():
    """The lintel's whole cycle from home at its station (the wall as designed below course
    15 standing): it checks out on the first branch, picked across the platform, the scan's
    40 passes clear of everything by at least the 5 mm margin."""
    from drake_masonry.planner.planner import Planner
    from drake_masonry.state import AsBuiltWall, PlacedBrick

    wall, cell, lintel = _inputs()
    planner = Planner(wall, cell)
    planner.set_station(STATION)
    as_built = AsBuiltWall([PlacedBrick(b.id, b.X_WOdesign, np.asarray(b.size))
                            for b in wall.in_build_order() if b.course < lintel.course])
    X_WOpickup = cell.pickup_pose(lintel.size[2], STATION, lintel.size[0])
    task = planner.plan_brick(lintel, as_built, cell.robot.q_home, X_WOpickup,
                              lintel.X_WOdesign)
    assert task.ok, task.failure
    assert task.branch == "front/up/noflip"
    assert task.X_WOpickup.IsExactlyEqualTo(X_WOpickup)
    scan = next(s for s in task.steps if isinstance(s, Scan) and s.target == "brick")
    passes = [m for m in scan.moves if m.laser_on]
    assert len(passes) == 40
    assert min(m.check.min_clearance for m in scan.moves) >= cell.motion.clearance_margin
