"""The Drake scene: directives, known collisions, known free poses, filters, ray casting."""

import numpy as np
import pytest
from pydrake.geometry import GeometrySet, Role
from pydrake.math import RigidTransform

from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.scene.diagram import Scene, cell_directives
from drake_masonry.spec.cell import shipped_irb4600_cell, shipped_ur10e_cell
from drake_masonry.spec.wall import running_bond
from drake_masonry.state import AsBuiltWall, PlacedBrick


@pytest.fixture
def ur_scene():
    cell = shipped_ur10e_cell()
    wall = running_bond(2, 3)
    dut = Scene(cell, wall)
    return cell, wall, dut


def _q_at(dut, cell, X_WT, q_ref):
    arm = arm_kinematics(cell.robot.model)
    X_BF = cell.robot.X_WBase.inverse() @ X_WT @ dut.X_FT.inverse()
    return arm.ik_all(X_BF, q_ref=q_ref)[0].q


def test_directives_name_our_package():
    text = cell_directives(shipped_ur10e_cell())
    assert "package://drake_masonry_models/ur10e/ur10e.urdf" in text
    assert "drake_models" not in text
    assert "!Rpy { deg:" in text


def test_home_pose_is_free_with_whole_wall(ur_scene):
    cell, wall, dut = ur_scene
    dut.set_holding(None)
    dut.set_as_built(AsBuiltWall.from_design(wall))
    assert not dut.in_collision(cell.robot.q_home)
    assert dut.collision_pairs(cell.robot.q_home) == []


def test_known_collision_arm_pushed_into_wall(ur_scene):
    cell, wall, dut = ur_scene
    dut.set_holding(None)
    dut.set_as_built(AsBuiltWall.from_design(wall))
    b = wall.brick("c0b1")
    # The TCP 10 mm below the top face of a placed brick: fingers inside the neighbours?
    # No: the gripper housing sits 75 mm above the TCP; push the TCP 80 mm into the brick.
    X_WT = b.X_WOdesign @ dut.X_OT @ RigidTransform([0.0, 0.0, 0.08])
    q = _q_at(dut, cell, X_WT, cell.robot.q_home)
    assert dut.in_collision(q)
    pairs = {frozenset(p[:2]) for p in dut.collision_pairs(q)}
    assert frozenset({"gripper_housing", "brick_c0b1"}) in pairs
    c = dut.clearance(q)
    assert c.distance < -0.004  # penetration deeper than 4 mm


def test_known_free_grasp_pose_and_clearances(ur_scene):
    """Fingers straddle the brick on the pickup platform with the 8 mm opening clearance."""
    cell, wall, dut = ur_scene
    dut.set_holding(None)
    X_WO = cell.pickup_pose(0.057)
    dut.set_as_built(AsBuiltWall(), PlacedBrick("c0b0", X_WO, np.array([0.194, 0.092, 0.057])))
    X_WT = X_WO @ dut.X_OT
    q = _q_at(dut, cell, X_WT, cell.robot.q_home)
    assert not dut.in_collision(q)
    c = dut.clearance(q, max_distance=0.05)
    assert {c.body_a, c.body_b} & {"finger_left", "finger_right"}
    assert c.distance == pytest.approx(cell.tool.gripper.opening_clearance, abs=1e-4)


def _gripped_at_pickup(cell, dut):
    """(X_WO, q): the gripper closed on the brick on the pickup platform, holding it."""
    X_WO = cell.pickup_pose(0.057)
    q = _q_at(dut, cell, X_WO @ dut.X_OT, cell.robot.q_home)
    dut.set_holding((0.194, 0.092, 0.057))
    dut.set_as_built(AsBuiltWall(), None)
    return X_WO, q


def test_held_brick_is_filtered_only_while_empty(ur_scene):
    cell, wall, dut = ur_scene
    # Holding: the held brick sits on the pickup platform (touching, distance 0).
    X_WO, q = _gripped_at_pickup(cell, dut)
    c = dut.clearance(q, max_distance=0.01)
    assert {c.body_a, c.body_b} == {"held_brick", "pickup_platform"}
    assert c.distance == pytest.approx(0.0, abs=1e-9)
    # Empty gripper: the held-brick body does not exist for the queries.
    dut.set_holding(None)
    c = dut.clearance(q, max_distance=0.01)
    assert "held_brick" not in (c.body_a, c.body_b)


def test_bricks_do_not_collide_with_each_other_or_the_zone(ur_scene):
    cell, wall, dut = ur_scene
    dut.set_holding(None)
    as_built = AsBuiltWall.from_design(wall)
    # Move one brick into its neighbour and into the safety zone: still no collision.
    b = as_built.bricks[0]
    as_built.bricks[0] = PlacedBrick(b.id, as_built.bricks[1].X_WO, b.size)
    as_built.bricks.append(PlacedBrick(
        "c1b2", cell.safety_zone.X_WC.to_rigid_transform(), b.size))
    dut.set_as_built(as_built)
    assert not dut.in_collision(cell.robot.q_home)


def test_unknown_brick_rejected(ur_scene):
    _, _, dut = ur_scene
    with pytest.raises(ValueError, match=r"\['nope'\] are not part of this scene's wall"):
        dut.set_as_built(AsBuiltWall([PlacedBrick("nope", RigidTransform(),
                                                          np.ones(3))]))


def test_ray_blocked_by_held_brick(ur_scene):
    cell, wall, dut = ur_scene
    X_WO, q = _gripped_at_pickup(cell, dut)
    p_top = X_WO.translation()
    # A ray straight down through the held brick's top (between the fingers), and one
    # 0.5 m away that meets nothing before its end.
    A = np.array([p_top + [0.0, 0.0, 0.05], p_top + [0.5, 0.0, 0.05]])
    B = np.array([p_top + [0.0, 0.0, -0.2], p_top + [0.5, 0.0, -0.02]])
    blocked = dut.ray_blockers(A, B, q)
    names = dict(blocked)
    assert names.get(0) == "held_brick"
    assert 1 not in names


def test_irb4600_scene_home_free():
    cell = shipped_irb4600_cell()
    wall = running_bond(7, 3)
    dut = Scene(cell, wall)
    dut.set_as_built(AsBuiltWall.from_design(wall))
    assert not dut.in_collision(cell.robot.q_home)


def test_bricks_take_their_own_sizes_and_keep_their_filters():
    """Placed and held bricks are reshaped to their real sizes; the filters survive."""
    cell = shipped_ur10e_cell()
    wall = running_bond(1, 2)
    dut = Scene(cell, wall)
    X_WO = cell.pickup_pose(0.057)
    q = _q_at(dut, cell, X_WO @ dut.X_OT, cell.robot.q_home)
    # Held brick 2 mm lower than nominal: its bottom clears the pickup platform by 2 mm.
    dut.set_holding((0.194, 0.092, 0.055))
    dut.set_as_built(AsBuiltWall(), None)
    c = dut.clearance(q, max_distance=0.01)
    assert {c.body_a, c.body_b} == {"held_brick", "pickup_platform"}
    assert c.distance == pytest.approx(0.002, abs=1e-9)
    # A placed brick 8 mm wider than nominal where the fingers straddle it: 4 mm left.
    dut.set_holding(None)
    wide = PlacedBrick("c0b0", X_WO, np.array([0.194, 0.100, 0.057]))
    dut.set_as_built(AsBuiltWall([wide]))
    c = dut.clearance(q, max_distance=0.05)
    assert {c.body_a, c.body_b} & {"finger_left", "finger_right"}
    assert "brick_c0b0" in (c.body_a, c.body_b)
    assert c.distance == pytest.approx(cell.tool.gripper.opening_clearance - 0.004, abs=1e-6)
    # Bricks still never collide with the platforms or each other after a reshape.
    twin = PlacedBrick("c0b1", X_WO, np.array([0.2, 0.2, 0.06]))
    dut.set_as_built(AsBuiltWall([wide, twin]))
    pairs = dut.collision_pairs(q)
    assert all("pickup_platform" not in p[:2] or not any(x.startswith("brick_")
                                                         for x in p[:2]) for p in pairs)
    assert not any(p[0].startswith("brick_") and p[1].startswith("brick_") for p in pairs)
    # The held-brick body of an empty gripper stays filtered.
    assert not any("held_brick" in p[:2] for p in pairs)


def _posed_in_context(dut):
    """Brick id -> pose [m] of every free brick out of the park in the active context."""
    return {bid: dut.plant.GetFreeBodyPose(dut.plant_context, body).GetAsMatrix34()
            for bid, body in dut.brick_bodies.items()
            if dut.plant.GetFreeBodyPose(dut.plant_context, body).translation()[2] > -50.0}


def test_as_built_changes_move_only_what_changed_and_park_the_rest(ur_scene):
    """Placing, re-posing, resizing and removing bricks leaves every body where the as-built
    state says (the others parked), and the present geometry is that of is_present."""
    cell, wall, dut = ur_scene
    bricks = wall.in_build_order()
    built = AsBuiltWall.from_design(wall, before_order=4)
    dut.set_as_built(built)
    assert set(_posed_in_context(dut)) == {b.id for b in bricks[:4]}
    moved = PlacedBrick(bricks[1].id, RigidTransform([0.1, 0.9, 0.3]), np.array([0.2, 0.1, 0.05]))
    dut.set_as_built(AsBuiltWall([built.bricks[0], moved]),
                     PlacedBrick("pickup", cell.pickup_pose(0.057), np.array(wall.bricks[0].size)))
    posed = _posed_in_context(dut)
    assert set(posed) == {bricks[0].id, bricks[1].id, "pickup_brick"}
    np.testing.assert_allclose(posed[bricks[1].id][:, 3], [0.1, 0.9, 0.3], atol=1e-12)
    c = dut.clearance(cell.robot.q_home, max_distance=10.0)  # a query sees the new box
    assert np.isfinite(c.distance)
    dut.set_holding(tuple(wall.bricks[0].size))  # another context: same bricks but the pickup
    assert set(_posed_in_context(dut)) == {bricks[0].id, bricks[1].id}
    qo = dut.query_object()
    inspector = dut.scene_graph.model_inspector()
    ids = list(inspector.GetGeometryIds(GeometrySet(inspector.GetAllGeometryIds()),
                                        Role.kProximity))
    assert dut.present_ids(ids) == [g for g in ids if dut.is_present(g, qo)]
    dut.set_holding(None)
    dut.set_as_built(AsBuiltWall())
    assert _posed_in_context(dut) == {}
    qo = dut.query_object()
    assert dut.present_ids(ids) == [g for g in ids if dut.is_present(g, qo)]


def test_present_ids_leave_out_only_bricks_outside_the_region(ur_scene):
    """A region around one placed brick keeps that brick and the robot, drops the others."""
    cell, wall, dut = ur_scene
    built = AsBuiltWall.from_design(wall)
    dut.set_as_built(built)
    inspector = dut.scene_graph.model_inspector()
    ids = list(inspector.GetGeometryIds(GeometrySet(inspector.GetAllGeometryIds()),
                                        Role.kProximity))
    p = built.bricks[0].X_WO.translation()
    kept = {dut.geometry_name(g) for g in dut.present_ids(ids, (p - 1e-3, p + 1e-3))}
    every = {dut.geometry_name(g) for g in dut.present_ids(ids)}
    assert {f"brick_{b.id}" for b in built.bricks} <= every
    assert f"brick_{built.bricks[0].id}" in kept
    def outside(b):  # the brick's box keeps > 1 mm from the 2 mm cube around p
        c, h = b.X_WO.translation() - [0, 0, b.size[2] / 2], np.asarray(b.size) / 2
        return bool(np.any(np.abs(c - p) - h > 2e-3))

    dropped = {f"brick_{b.id}" for b in built.bricks if outside(b)}
    assert len(dropped) == len(built.bricks) - 2  # c0b0 and c1b0 (1.5 mm off in x) stay
    assert every - kept == dropped
