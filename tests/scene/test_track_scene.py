"""The track in the Drake scene: a prismatic joint under the robot base, held per station."""

import numpy as np
import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.kinematics.tcp import CellTcp
from drake_masonry.scene.diagram import Scene
from drake_masonry.spec.cell import Workcell


@pytest.fixture(scope="module")
def scene():
    return Scene(Workcell.load(PLANNING_DIR / "cells" / "irb4600_track_cell.yaml"))


def _geometry_pose(scene, name):
    qo = scene.query_object()
    insp = qo.inspector()
    gid = next(g for g in insp.GetAllGeometryIds() if scene.geometry_name(g) == name)
    return qo.GetPoseInWorld(gid)


def test_the_base_rides_on_a_prismatic_joint(scene):
    from pydrake.multibody.tree import PrismaticJoint

    joint = scene.plant.GetJointByName("track")
    assert isinstance(joint, PrismaticJoint)
    assert joint.child_body().name() == "carriage"
    np.testing.assert_allclose(joint.translation_axis(), [1.0, 0.0, 0.0])
    assert (joint.position_lower_limits()[0], joint.position_upper_limits()[0]) == (-0.5, 10.0)


@pytest.mark.parametrize("s", [0.0, 2.35, 9.9])
def test_tcp_in_the_scene_is_the_arm_fk_from_the_shifted_base(scene, s):
    cell = scene.cell
    rng = np.random.default_rng(7)
    scene.set_track(s)
    tcp = CellTcp.of(cell, s)
    for _ in range(5):
        q = cell.robot.q_home + rng.uniform(-0.5, 0.5, 6)
        assert scene.X_WT(q).IsNearlyEqualTo(tcp.X_WT(q), 1e-9)
    assert scene.X_WB.IsNearlyEqualTo(cell.X_WB(s), 0.0)
    # the pallet rides along, the construction platform stays
    np.testing.assert_allclose(_geometry_pose(scene, "pickup_platform").translation(),
                               np.asarray(cell.pickup_platform.X_WC.xyz) + [s, 0, 0],
                               atol=1e-12)
    np.testing.assert_allclose(_geometry_pose(scene, "construction_platform").translation(),
                               cell.construction_platform.X_WC.xyz, atol=1e-12)


def test_home_is_free_at_every_station_and_the_base_on_the_floor_is_filtered(scene):
    for s in (-0.5, 0.0, 5.0, 10.0):
        scene.set_track(s)
        assert not scene.in_collision(scene.cell.robot.q_home), s
    # the base stands on the floor (distance 0) without being reported
    names = {frozenset(p[:2]) for p in scene.collision_pairs(scene.cell.robot.q_home)}
    assert frozenset({"base_link", "floor"}) not in names


def test_a_cell_without_a_track_refuses_set_track():
    cell = Workcell.load(PLANNING_DIR / "cells" / "irb4600_cell.yaml")
    s = Scene(cell)
    assert s.carriage is None
    with pytest.raises(ValueError, match="has no track"):
        s.set_track(1.0)
