"""Walls of several brick sizes: every check uses each brick's own size (the shipped
``running_bond_halves``: whole bricks 194 mm and half bats 95.5 mm long).

Frames: W world, T TCP, O brick (top-face centre). Units: metres.
"""

import math

import numpy as np
import pytest
from conftest import shipped
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.planner.planner import Planner
from drake_masonry.scene.diagram import PICKUP_BRICK, Scene
from drake_masonry.state import AsBuiltWall, PlacedBrick

WALL = "running_bond_halves"
LONG = (0.194, 0.092, 0.057)
SHORT = (0.0955, 0.092, 0.057)


def _q_at(scene, cell, X_WT):
    arm = arm_kinematics(cell.robot.model)
    X_BF = cell.robot.X_WBase.inverse() @ X_WT @ scene.X_FT.inverse()
    return arm.ik_all(X_BF, q_ref=cell.robot.q_home)[0].q


@pytest.fixture
def mixed():
    wall, cell = shipped(WALL, "ur10e_cell")
    return wall, cell, Scene(cell, wall)


def test_the_mixed_wall_has_two_sizes(mixed):
    wall, _, scene = mixed
    assert scene.brick_sizes == [SHORT, LONG]
    assert sum(tuple(b.size) == SHORT for b in wall.bricks) == 6  # 2 per odd course


def _turned_pregrasp(cell, scene):
    """(X_WO, q): the gripper turned 90° about the brick's z, its fingertips 20 mm below the
    top face of the brick on the pickup platform. Its fingers stand 54–66 mm from the brick's
    centre along the brick's length: inside a whole brick (half length 97 mm), 6.25 mm off
    the end of a half bat (half length 47.75 mm)."""
    X_WO = cell.pickup_pose(LONG[2])
    X_WT = X_WO @ RigidTransform(RotationMatrix.MakeZRotation(math.pi / 2)) @ scene.X_OT
    return X_WO, _q_at(scene, cell, X_WT)


@pytest.mark.parametrize("order", [(LONG, SHORT), (SHORT, LONG)])
def test_pickup_brick_has_the_size_of_the_brick_being_picked(mixed, order):
    """The same pose against the long brick collides with a finger and against the short one
    keeps 6.25 mm, whichever was on the platform before."""
    _, cell, scene = mixed
    X_WO, q = _turned_pregrasp(cell, scene)
    scene.set_holding(None)
    for size in order:
        scene.set_as_built(AsBuiltWall(), PlacedBrick("c1b0", X_WO, np.array(size)))
        c = scene.clearance(q, max_distance=0.05)
        assert PICKUP_BRICK in (c.body_a, c.body_b)
        assert {c.body_a, c.body_b} & {"finger_left", "finger_right"}
        if size == LONG:
            assert scene.in_collision(q)
            assert c.distance < -0.005
        else:
            assert not scene.in_collision(q)
            assert c.distance == pytest.approx(0.054 - SHORT[0] / 2, abs=1e-6)


def _pair_distance(scene, q, a: str, b: str) -> float:
    """Signed distance [m] between the geometries named ``a`` and ``b`` (inf beyond 0.1 m)."""
    _, pairs = scene.distance_pairs(q, 0.1)
    names = scene.geometry_name
    return min((r.distance for r in pairs if {names(r.id_A), names(r.id_B)} == {a, b}),
               default=math.inf)


@pytest.mark.parametrize("order", [(LONG, SHORT), (SHORT, LONG)])
def test_held_brick_has_the_size_of_the_brick_held(mixed, order):
    """A placed whole brick 5 mm below the held brick's bottom, its end 60 mm from the held
    brick's centre: the long held brick (half length 97 mm) passes 5 mm over it, the short one
    (47.75 mm) keeps √(12.25² + 5²) mm."""
    _, cell, scene = mixed
    X_WO = cell.pickup_pose(LONG[2])
    q = _q_at(scene, cell, X_WO @ scene.X_OT)
    X_WOother = RigidTransform(X_WO.rotation(), X_WO @ np.array([0.06 + 0.097, 0.0, -0.062]))
    other = PlacedBrick("c0b0", X_WOother, np.array(LONG))
    for size in order:
        scene.set_holding(size)
        scene.set_as_built(AsBuiltWall([other]), None)
        d = _pair_distance(scene, q, "held_brick", "brick_c0b0")
        expected = 0.005 if size == LONG else math.hypot(0.06 - SHORT[0] / 2, 0.005)
        assert d == pytest.approx(expected, abs=1e-6)
    scene.set_holding(None)
    scene.set_as_built(AsBuiltWall([other]), None)
    assert _pair_distance(scene, q, "held_brick", "brick_c0b0") == math.inf  # empty gripper


class _RecordingScene(Scene):
    """A scene that records, at every clearance query, the size of each brick box that takes
    part in it (read from the query context's inspector)."""

    def __init__(self, cell, wall):
        super().__init__(cell, wall)
        self.seen: set = set()

    def distance_pairs(self, q=None, max_distance=0.05, ignore=frozenset()):
        qo, pairs = super().distance_pairs(q, max_distance, ignore)
        inspector = qo.inspector()
        state = []
        for gid in inspector.GetAllGeometryIds():
            shape = inspector.GetShape(gid)
            name = self.geometry_name(gid)
            if (isinstance(shape, Box) and inspector.GetProximityProperties(gid) is not None
                    and self.is_present(gid, qo)
                    and (name.startswith("brick_") or name in ("held_brick", PICKUP_BRICK))):
                state.append((name, (shape.width(), shape.depth(), shape.height())))
        self.seen.add(tuple(sorted(state)))
        return qo, pairs


@pytest.mark.parametrize("brick_id", ["c1b0", "c1b1", "c1b3"])
@pytest.mark.parametrize("measured", [False, True])
def test_every_check_of_a_cycle_uses_each_bricks_own_size(brick_id, measured):
    """One brick cycle on the mixed wall: in every clearance query the pickup brick and the
    held brick have the size of the brick being laid (nominal, or measured in an adaptive
    re-check) and every placed brick its own."""
    wall, cell = shipped(WALL, "ur10e_cell")
    scene = _RecordingScene(cell, wall)
    brick = wall.brick(brick_id)
    own = np.asarray(brick.size) + ([0.002, -0.001, 0.0005] if measured else 0.0)
    as_built = AsBuiltWall.from_design(wall, before_order=brick.order)
    placed = {f"brick_{b.id}": tuple(b.size) for b in as_built.bricks}
    # the corrected target keeps the adhesive bed under a taller measured brick
    X_WOtarget = RigidTransform(brick.X_WOdesign.rotation(), brick.X_WOdesign.translation()
                                + [0.0, 0.0, own[2] - brick.size[2]])
    task = Planner(wall, cell, scene=scene).plan_brick(
        brick, as_built, cell.robot.q_home, cell.pickup_pose(own[2]), X_WOtarget,
        size_measured=own if measured else None)
    assert task.ok, task.failure
    seen_pickup = seen_held = False
    for state in scene.seen:
        for name, size in state:
            if name in ("held_brick", PICKUP_BRICK):
                np.testing.assert_allclose(size, own, atol=1e-12, err_msg=name)
                seen_pickup |= name == PICKUP_BRICK
                seen_held |= name == "held_brick"
            elif name == f"brick_{brick_id}":  # placed at the end of the cycle
                np.testing.assert_allclose(size, own, atol=1e-12)
            else:
                np.testing.assert_allclose(size, placed[name], atol=1e-12, err_msg=name)
        names = [n for n, _ in state]
        assert not (PICKUP_BRICK in names and "held_brick" in names)
    assert seen_pickup and seen_held
