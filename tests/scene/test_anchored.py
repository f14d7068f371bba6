"""The scene of a large wall with its bricks as anchored geometry (drake_masonry.scene.local):
the same pairs, distances, collisions and blocked rays as the scene with a body per brick, in
every state, with bricks placed, moved and removed; and it is the planner's scene of a wall of
more than ANCHOR_ABOVE bricks.

Frames: W world. Units: metres, radians.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drake_masonry import PLANNING_DIR
from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.line_ik import line_ik
from drake_masonry.planner.planner import Planner
from drake_masonry.planner.relocation import check_relocation
from drake_masonry.scene.diagram import PICKUP_BRICK, Scene
from drake_masonry.scene.local import ANCHOR_ABOVE, AnchoredScene, wall_scene
from drake_masonry.scene.sweep import PathChecker
from drake_masonry.spec.bonds import WallSpec, generate
from drake_masonry.spec.cell import Workcell
from drake_masonry.state import AsBuiltWall, PlacedBrick

S = 2.0  # [m] the station of the tests


@pytest.fixture(scope="module")
def both():
    """A 4 m wall of four courses (more bricks than ANCHOR_ABOVE) on the IRB 4600 track cell:
    its scene with a body per brick and its anchored scene."""
    cell = Workcell.load(PLANNING_DIR / "cells" / "irb4600_track_cell.yaml")
    wall = generate(WallSpec(name="long_4", courses=4, length=4.0))
    assert len(wall.bricks) > ANCHOR_ABOVE
    return cell, wall, Scene(cell, wall), AnchoredScene(cell, wall)


def _set(scenes, as_built, pickup=None, holding=None, s=S):
    """The same state in every scene of ``scenes``."""
    for scene in scenes:
        scene.set_holding(holding)
        scene.set_as_built(as_built, pickup)
        scene.set_track(s)


def _pickup(cell, wall):
    size = wall.bricks[0].size
    return PlacedBrick("pickup", cell.pickup_pose(size[2], S), np.asarray(size))


def _nearest(cell, wall, top=True):
    """The brick of the top course (the bottom one if not ``top``) nearest the robot at S."""
    sign = 10.0 if top else -10.0
    return min(wall.bricks, key=lambda b: abs(b.X_WO.xyz[0] - cell.X_WB(S).translation()[0])
               - sign * b.course)


def _farthest(cell, wall):
    return max(wall.bricks, key=lambda b: abs(b.X_WO.xyz[0] - cell.X_WB(S).translation()[0]))


def _descent(cell, brick, dz=(0.15, 0.01)):
    """The straight descent of the TCP at station S onto ``brick``'s grasp pose (``dz`` [m]
    above it)."""
    arm = arm_kinematics(cell.robot.model)
    X_WT = brick.X_WOdesign @ cell.tool.X_OT.to_rigid_transform()
    X_BF = [cell.X_WB(S).inverse() @ RigidTransform(X_WT.rotation(), X_WT.translation()
                                                    + [0, 0, z])
            @ cell.tool.X_FT.to_rigid_transform().inverse() for z in dz]
    q0 = arm.ik_all(X_BF[0], q_ref=cell.robot.q_home)[0].q
    return arm, line_ik(arm, X_BF[0], X_BF[1], q0)


def _moved(wall, brick, X_WO: RigidTransform) -> AsBuiltWall:
    """Every brick of ``wall`` placed as designed, ``brick`` at ``X_WO`` instead."""
    return AsBuiltWall([b if b.id != brick.id else PlacedBrick(brick.id, X_WO,
                                                                np.asarray(brick.size))
                        for b in AsBuiltWall.from_design(wall).bricks])


def _pairs(scene, q, far=0.05):
    """``{(name, name): (distance, p_WA, p_WB)}`` of every pair within ``far`` at ``q``."""
    qo, pairs = scene.distance_pairs(q, far)
    out = {}
    for r in pairs:
        c = scene.clearance_of(qo, r)
        key, pts = (c.body_a, c.body_b), (c.p_WA, c.p_WB)
        if key[0] > key[1]:
            key, pts = key[::-1], pts[::-1]
        out[key] = (c.distance, *pts)
    return out


@pytest.mark.parametrize("holding", [False, True])
def test_the_same_pairs_and_distances_as_with_a_body_per_brick(both, rng, holding):
    """Configurations on and around descents onto bricks near the robot, gripper empty
    (pickup brick present) or holding, every brick placed: every pair within 5 cm, its
    distance and closest points as in the scene with a body per brick, to 1e-9 m."""
    cell, wall, scene, dut = both
    _set((scene, dut), AsBuiltWall.from_design(wall), _pickup(cell, wall),
         tuple(wall.bricks[0].size) if holding else None)
    names = set()
    near = [b for b in wall.bricks if abs(b.X_WO.xyz[0] - cell.X_WB(S).translation()[0]) < 1.0]
    for brick in near[::7]:
        _, path = _descent(cell, brick)
        for q in np.vstack([path, path[-1] + rng.normal(0.0, 0.02, (8, 6))]):
            want, got = _pairs(scene, q), _pairs(dut, q)
            assert got.keys() == want.keys()
            for key, (d, p_WA, p_WB) in want.items():
                assert got[key][0] == pytest.approx(d, abs=1e-9), key
                np.testing.assert_allclose(got[key][1], p_WA, atol=1e-9)
                np.testing.assert_allclose(got[key][2], p_WB, atol=1e-9)
            assert dut.in_collision(q) == scene.in_collision(q)
            names |= {n for key in want for n in key}
    assert sum(n.startswith("brick_c") for n in names) >= 3
    assert ("held_brick" in names) == holding


def test_bricks_placed_moved_and_removed_are_followed(both):
    """The farthest brick moved onto the gripper housing collides (and only in the context of
    the gripper state set); removed, nothing collides; only the present bricks are in the
    context, none left behind."""
    cell, wall, scene, dut = both
    _, path = _descent(cell, _nearest(cell, wall))
    q = path[-1]
    far = _farthest(cell, wall)
    _set((scene,), AsBuiltWall())
    X_WT = scene.X_WT(q)  # at station S
    moved = _moved(wall, far, RigidTransform(X_WT.translation() + [0.0, 0.0, 0.15]))
    for holding in (None, tuple(far.size)):
        _set((scene, dut), moved, _pickup(cell, wall), holding)
        assert [p[:2] for p in dut.collision_pairs(q)] == [p[:2] for p in
                                                           scene.collision_pairs(q)]
        assert any(f"brick_{far.id}" in p[:2] for p in dut.collision_pairs(q))
    without = AsBuiltWall([b for b in moved.bricks if b.id != far.id])
    _set((scene, dut), without, _pickup(cell, wall))
    assert not dut.in_collision(q) and not scene.in_collision(q)
    shown = {dut.geometry_name(g) for g in dut.present_ids([])}
    assert shown == {f"brick_{b.id}" for b in without.bricks} | {PICKUP_BRICK}
    # every other anchored brick of the context is a design brick not placed, filtered
    # against every geometry of the model (registered once, shown by its filters)
    insp = dut.query_object().inspector()
    present = set(dut.present_ids([]))
    model_insp = dut.scene_graph.model_inspector()
    model = [g for g in model_insp.GetAllGeometryIds()
             if model_insp.GetProximityProperties(g) is not None]
    anchored = [g for g in insp.GetAllGeometryIds() if insp.GetName(g).startswith("anchored_")]
    assert len(present) == len(without.bricks) + 1
    assert present <= set(anchored)
    hidden = [g for g in anchored if g not in present]
    assert len(hidden) == len(wall.bricks) - len(without.bricks)
    assert all(insp.CollisionFiltered(g, m) for g in hidden for m in model)
    assert not any(insp.GetName(g).startswith(f"anchored_{far.id}_as_built")
                   for g in anchored)  # the moved brick removed
    with pytest.raises(ValueError, match="not part of this scene's wall"):
        dut.set_as_built(AsBuiltWall([PlacedBrick("nope", X_WT, np.asarray(far.size))]))


def test_a_collision_with_a_far_brick_is_found_by_the_check(both):
    """The farthest brick in the way of a descent: the path checker in the anchored scene
    fails the descent naming it, with the clearance, pair and samples of the check in the
    scene with a body per brick; and the same for the configuration check."""
    cell, wall, scene, dut = both
    arm, path = _descent(cell, _nearest(cell, wall), (0.3, 0.01))
    far = _farthest(cell, wall)
    _set((scene,), AsBuiltWall())
    X_WT = scene.X_WT(path[len(path) // 2])
    moved = _moved(wall, far, RigidTransform(X_WT.translation() + [0.0, 0.0, 0.15]))
    _set((scene, dut), moved, _pickup(cell, wall))
    results = [(chk.check_polyline(path, 0.005), chk.check_config(path[len(path) // 2], 0.005))
               for chk in (PathChecker(s, arm, step=0.002, far=0.05) for s in (scene, dut))]
    assert results[0] == results[1]
    assert not results[1][0].ok and f"brick_{far.id}" in results[1][0].pair
    assert not results[1][1].ok and f"brick_{far.id}" in results[1][1].pair


def test_the_same_rays_are_blocked(both, rng):
    """Rays from above the wall at station S down to random points, gripper holding: the same
    blocked rays and blockers as with a body per brick."""
    cell, wall, scene, dut = both
    _set((scene, dut), AsBuiltWall.from_design(wall), _pickup(cell, wall),
         tuple(wall.bricks[0].size))
    q = cell.robot.q_home
    x0 = cell.X_WB(S).translation()[0]
    top = max(b.X_WO.xyz[2] for b in wall.bricks)
    A = np.column_stack([rng.uniform(x0 - 1.5, x0 + 1.5, 300), rng.uniform(-1.0, 1.0, 300),
                         np.full(300, top + 1.0)])
    B = A + rng.uniform([-0.5, -1.0, -2.0], [0.5, 1.0, -1.0], (300, 3))
    got = dut.ray_blockers(A, B, q)
    assert got == scene.ray_blockers(A, B, q)
    assert sum(name.startswith("brick_") for _, name in got) >= 10
    hit = {name for _, name in got if name.startswith("brick_")}
    fewer = AsBuiltWall([b for b in AsBuiltWall.from_design(wall).bricks
                         if f"brick_{b.id}" not in hit])  # every brick that blocked removed
    _set((scene, dut), fewer, _pickup(cell, wall), tuple(wall.bricks[0].size))
    again = dut.ray_blockers(A, B, q)
    assert again == scene.ray_blockers(A, B, q)
    assert not {name for _, name in again} & hit


def test_the_relocation_along_the_wall(both):
    """The carriage travel 0 → S with the arm at home: clear, as with a body per brick (the
    same clearance, pair and samples); with the farthest brick put on the gripper housing at
    the end of the travel, it stops there naming it."""
    cell, wall, scene, dut = both
    q = cell.robot.q_home
    req = cell.motion.clearance_margin
    _set((scene, dut), AsBuiltWall.from_design(wall))
    clear = [check_relocation(s, q, 0.0, S, req, 0.002, 0.05) for s in (scene, dut)]
    assert clear[0] == clear[1] and clear[1].ok and clear[1].n_samples > 1
    assert dut.s_track == S
    far = _farthest(cell, wall)
    X_WT = dut.X_WT(q)  # at station S
    _set((scene, dut), _moved(wall, far, RigidTransform(X_WT.translation() + [0, 0, 0.15])))
    hit = check_relocation(dut, q, 0.0, S, req, 0.002, 0.05)
    assert not hit.ok and f"brick_{far.id}" in hit.pair


def test_the_planner_of_a_large_wall_plans_in_an_anchored_scene(both):
    """wall_scene: anchored above ANCHOR_ABOVE bricks, a body per brick up to it; the
    planner's default scene is wall_scene's."""
    cell, wall, _, _ = both
    assert isinstance(Planner(wall, cell).scene, AnchoredScene)
    small = generate(WallSpec(name="short", courses=2, length=1.0))
    assert len(small.bricks) <= ANCHOR_ABOVE
    assert type(wall_scene(cell, small)) is Scene


def test_bricks_not_placed_stay_filtered_after_the_held_brick_is_reshaped(both):
    """A new anchored scene: every brick not placed yet is filtered against every geometry of
    the model; holding a brick of another size reshapes the held brick (ChangeShape drops its
    filters): every brick not placed stays filtered against it, in both gripper states."""
    cell, wall, _, _ = both
    dut = AnchoredScene(cell, wall)  # not the module's: its bricks have all been placed
    model_insp = dut.scene_graph.model_inspector()
    model = [g for g in model_insp.GetAllGeometryIds()
             if model_insp.GetProximityProperties(g) is not None]
    insp = dut.query_object().inspector()
    never = [g for g in insp.GetAllGeometryIds() if insp.GetName(g).startswith("anchored_")]
    assert len(never) == len(wall.bricks)
    assert all(insp.CollisionFiltered(g, m) for g in never for m in model)
    half = AsBuiltWall.from_design(wall, wall.in_build_order()[len(wall.bricks) // 2].order)
    held = dut.plant.GetCollisionGeometriesForBody(dut.held_body)
    for size in ((0.30, 0.09, 0.06), tuple(wall.bricks[0].size), None):
        _set((dut,), half, None if size else _pickup(cell, wall), size)
        insp = dut.query_object().inspector()
        present = set(dut.present_ids([]))
        hidden = [g for g in insp.GetAllGeometryIds()
                  if insp.GetName(g).startswith("anchored_") and g not in present]
        assert len(hidden) == len(wall.bricks) - len(half.bricks)
        assert all(insp.CollisionFiltered(g, h) for g in hidden for h in held)
        if size is not None:  # the placed bricks do collide with the held brick
            assert not any(insp.CollisionFiltered(g, h) for g in present for h in held)
