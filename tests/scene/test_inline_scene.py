"""The sweep checker on a tiny inline scene: a one-link arm turning about z and two boxes,
given inline (URDF and SDF text), so each test says exactly what it checks.
Frames: W world, L link. Units: metres, radians.

The link is a box from x_L = 0.1 to 0.5 m (0.04 m square section) turning about the world
z axis. Box ``near`` has its inner face 0.55 m from the axis, square to the 45° direction:
the link's tip corners (radius √(0.5² + 0.02²)) pass it at 0.55 − √(0.5² + 0.02²) m.
Box ``wall`` (centre (0.3, −0.35) m, at −49.4°, 0.46 m from the axis) is in the way of a turn
from 0 to −90°.
"""

import math

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

import drake_masonry.scene.sweep as mut
from drake_masonry.scene.queries import SceneQueries

ONE_LINK_URDF = """<?xml version="1.0"?>
<robot name="one_link">
  <link name="link">
    <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision><origin xyz="0.3 0 0"/><geometry><box size="0.4 0.04 0.04"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="world"/><child link="link"/><axis xyz="0 0 1"/>
    <limit lower="-4" upper="4" effort="1" velocity="1"/>
  </joint>
</robot>
"""

#: Two 0.1 m cubes welded to the world (a static model); `near` 0.6 m along 45°.
OBSTACLES_SDF = """<?xml version="1.0"?>
<sdf version="1.9"><model name="obstacles"><static>true</static>
  <link name="near"><pose degrees="true">0.42426406871192851 0.42426406871192851 0 0 0 45</pose>
    <collision name="near"><geometry><box><size>0.1 0.1 0.1</size></box></geometry></collision>
  </link>
  <link name="wall"><pose>0.3 -0.35 0 0 0 0</pose>
    <collision name="wall"><geometry><box><size>0.1 0.1 0.1</size></box></geometry></collision>
  </link>
</model></sdf>
"""

R_TIP = math.hypot(0.5, 0.02)  # [m] farthest link point from the axis
NEAR_CLEARANCE = 0.55 - R_TIP  # [m] closest approach of the link to box `near`


class OneLinkScene(SceneQueries):
    """The smallest scene the checker runs on: queries of one diagram context."""

    holding = None  # no gripper

    def __init__(self):
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        parser = Parser(self.plant)
        parser.AddModelsFromString(ONE_LINK_URDF, "urdf")
        parser.AddModelsFromString(OBSTACLES_SDF, "sdf")
        self.plant.Finalize()
        self.diagram = builder.Build()
        context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyContextFromRoot(context)
        self.sg_context = self.scene_graph.GetMyContextFromRoot(context)

    def set_q(self, q):
        self.plant.SetPositions(self.plant_context, np.asarray(q, float))

    def geometry_name(self, geometry_id) -> str:
        name = self.scene_graph.model_inspector().GetName(geometry_id).split("::")[-1]
        return name if name in ("near", "wall") else "link"

    def is_present(self, geometry_id, query_object=None) -> bool:
        return True


@pytest.fixture
def dut_scene():
    return OneLinkScene()


def _checker(scene, step):
    return mut.PathChecker(scene, None, step=step, far=0.1, tight=False,
                           radii=lambda held: np.array([R_TIP]))


def test_the_inline_scene_is_what_the_docstring_says(dut_scene):
    c = dut_scene.clearance(np.array([math.atan2(0.02, 0.5) + math.pi / 4]), 0.1)
    assert {c.body_a, c.body_b} == {"link", "near"}
    assert c.distance == pytest.approx(NEAR_CLEARANCE, abs=1e-9)
    assert dut_scene.in_collision(np.array([math.atan2(-0.35, 0.3)]))
    assert not dut_scene.in_collision(np.array([0.0]))
    assert not dut_scene.in_collision(np.array([-math.pi / 2]))


def test_known_free_motion_passes(dut_scene):
    """0 → 90° passes box `near` at 49.6 mm: certified free at the 5 mm margin; no sample
    is closer than the true closest approach."""
    dut = _checker(dut_scene, 0.002)
    res = dut.check_polyline(np.array([[0.0], [math.pi / 2]]), required=0.005)
    assert res.ok
    assert {res.pair[0], res.pair[1]} == {"link", "near"}
    assert res.min_clearance >= NEAR_CLEARANCE - 1e-9
    assert res.n_samples == dut.n_queries


@pytest.mark.parametrize("step", [1e-5, 1e-4, 1e-3])
def test_clearance_is_decided_to_the_step(dut_scene, step):
    """The guarantee: ``ok`` ⇒ true minimum ≥ required − step. At ``step`` = 0.1×, 1× and
    10× the 0.1 mm tolerance, a required clearance ``step`` below the closest approach
    passes, one ``2 step`` above it fails, and the densely sampled minimum is within
    ``step`` of the truth."""
    dut = _checker(dut_scene, step)
    path = np.array([[0.0], [math.pi / 2]])
    assert dut.check_polyline(path, required=NEAR_CLEARANCE - step).ok
    res = dut.check_polyline(path, required=NEAR_CLEARANCE + 2 * step, stop_at_violation=False)
    assert not res.ok
    assert NEAR_CLEARANCE - 1e-9 <= res.min_clearance <= NEAR_CLEARANCE + step


def test_known_collision_is_found(dut_scene):
    """0 → −90° turns the link through box `wall` (both ends are free); the check stops at
    the first sample closer than the margin."""
    dut = _checker(dut_scene, 0.002)
    res = dut.check_polyline(np.array([[0.0], [-math.pi / 2]]), required=0.005)
    assert not res.ok
    assert {res.pair[0], res.pair[1]} == {"link", "wall"}
    assert res.min_clearance < 0.005
    full = dut.check_polyline(np.array([[0.0], [-math.pi / 2]]), required=0.005,
                              stop_at_violation=False)
    assert full.min_clearance < 0.0  # penetration is sampled when the check goes on
    assert full.n_samples > res.n_samples


def test_polyline_with_a_vertex_checks_both_segments(dut_scene):
    """0 → 30° → 90° meets `near` on its second segment; 0 → −60° → 0 meets `wall` on its
    first and comes back."""
    dut = _checker(dut_scene, 1e-4)
    on = dut.check_polyline(np.array([[0.0], [math.pi / 6], [math.pi / 2]]),
                            required=NEAR_CLEARANCE - 1e-4)
    assert on.ok and on.pair in (("link", "near"), ("near", "link"))
    off = dut.check_polyline(np.array([[0.0], [math.pi / 6], [math.pi / 2]]),
                             required=NEAR_CLEARANCE + 2e-4)
    assert not off.ok
    there_and_back = np.array([[0.0], [-math.pi / 3], [0.0]])
    assert not dut.check_polyline(there_and_back, required=0.005).ok
