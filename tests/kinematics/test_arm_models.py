"""Arm models in models/: Drake FK of every shipped URDF vs the analytic FK, the generated URDFs
up to date, and self-collision in working poses.

Frames: B arm base (``base_link``), F flange (``flange``). Units: m, rad.
"""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    PackageMap,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

import drake_masonry.kinematics.arm as kin
import drake_masonry.scene.models as mut
from drake_masonry import MODELS_DIR
from drake_masonry.kinematics.urdf import GENERATED, write_models
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import pose_error

ARMS = sorted(kin.ARMS)
# Flange pose at q = 0 in the base frame, as stated by the manufacturers' conventions.
X_BF_ZERO = {
    # UR tool0 at zero: x along +x, z along -y of the Base frame.
    "ur10e": RigidTransform(RotationMatrix(np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])),
                            [-1.18425, -0.2907, 0.06085]),
    # ABB tool0 at zero: z along +x, x along -z of the base frame.
    "irb4600": RigidTransform(RotationMatrix(np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])),
                              [1.581, 0.0, 1.765]),
}
UR_POSES_DEG = [[0, -90, 90, -90, -90, 0], [0, -60, 60, -90, -90, 0],
                [45, -120, 100, -70, -90, 30]]
WORKING_POSES_DEG = {
    **{name: UR_POSES_DEG for name in kin.UR_SPEEDS_DEG},
    "irb4600": [[0, 30, 0, 0, 60, 0], [0, 20, -10, 0, 80, 0], [30, 40, 20, 0, 30, 0],
                [0, 0, -60, 0, 90, 0]],
    # KUKA home (A2 -90°, A3 +90°) and poses around it
    "kr120_r2700": [[0, -90, 90, 0, 0, 0], [0, -90, 90, 0, 45, 0], [30, -70, 80, 0, 60, 0],
                    [0, -100, 110, 0, -40, 0], [0, -45, 30, 0, 90, 0]],
}


def load_arm(name):
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    mut.add_package(parser.package_map())
    (model,) = parser.AddModels(url=mut.arm_model_url(name))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", model))
    plant.Finalize()
    return plant, model


def test_package_registration():
    package_map = PackageMap.MakeEmpty()
    mut.add_package(package_map)
    mut.add_package(package_map)  # idempotent
    assert package_map.GetPath(mut.PACKAGE_NAME).rstrip("/") == str(MODELS_DIR)
    assert (MODELS_DIR / "package.xml").read_text().count("<name>drake_masonry_models</name>") == 1
    assert mut.arm_model_url("ur10e") == "package://drake_masonry_models/ur10e/ur10e.urdf"
    for name in ARMS:
        assert package_map.ResolveUrl(mut.arm_model_url(name))
    with pytest.raises(InputError, match="unknown arm model 'kr6'"):
        mut.arm_model_url("kr6")


@pytest.mark.parametrize("name", ARMS)
def test_urdf_structure_and_limits(name):
    plant, model = load_arm(name)
    arm = kin.arm_kinematics(name)
    assert plant.num_positions(model) == 6
    for i, joint_name in enumerate(arm.joint_names):
        joint = plant.GetJointByName(joint_name, model)
        assert joint.type_name() == "revolute"
        assert joint.position_lower_limits()[0] == pytest.approx(arm.lower[i], abs=1e-12)
        assert joint.position_upper_limits()[0] == pytest.approx(arm.upper[i], abs=1e-12)
        assert joint.velocity_upper_limits()[0] == pytest.approx(arm.velocity_limits[i], abs=1e-12)
    for body_index in plant.GetBodyIndices(model):
        body = plant.get_body(body_index)
        if body.name() != "flange":
            assert body.default_mass() > 0.0


@pytest.mark.parametrize("name", ARMS)
def test_drake_fk_matches_numpy_fk(name):
    plant, model = load_arm(name)
    arm = kin.arm_kinematics(name)
    context = plant.CreateDefaultContext()
    frame_B = plant.GetFrameByName("base_link", model)
    frame_F = plant.GetFrameByName("flange", model)

    if name in X_BF_ZERO:
        plant.SetPositions(context, model, np.zeros(6))
        X_BF = plant.CalcRelativeTransform(context, frame_B, frame_F)
        assert X_BF.IsNearlyEqualTo(X_BF_ZERO[name], 1e-12)
        assert arm.fk(np.zeros(6)).IsNearlyEqualTo(X_BF_ZERO[name], 1e-12)

    rng = np.random.default_rng(0)
    for _ in range(60):
        q = rng.uniform(arm.lower, arm.upper)
        plant.SetPositions(context, model, q)
        X_BF_drake = plant.CalcRelativeTransform(context, frame_B, frame_F)
        X_BF_numpy = arm.fk(q)
        dp, angle = pose_error(X_BF_drake, X_BF_numpy)
        assert dp < 1e-9 and angle < 1e-9


def test_generated_models_are_up_to_date(tmp_path):
    written = write_models(tmp_path)
    assert len(written) == 2 * len(GENERATED)
    for path in written:
        shipped = MODELS_DIR / path.relative_to(tmp_path)
        assert shipped.read_text() == path.read_text(), f"{shipped} is stale: regenerate it"
    assert set(GENERATED) | {"ur10e", "irb4600"} == set(kin.ARMS)


@pytest.mark.parametrize("name", ARMS)
def test_no_self_collision_in_normal_poses(name):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    mut.add_package(parser.package_map())
    directives = LoadModelDirectives(parser.package_map().ResolveUrl(mut.arm_directives_url(name)))
    ProcessModelDirectives(directives, plant, parser)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    sg_context = scene_graph.GetMyContextFromRoot(context)
    model = plant.GetModelInstanceByName(name)
    inspector = scene_graph.model_inspector()
    assert inspector.num_geometries() >= 7
    for q_deg in [[0] * 6] + WORKING_POSES_DEG[name]:
        plant.SetPositions(plant_context, model, np.deg2rad(q_deg))
        query = scene_graph.get_query_output_port().Eval(sg_context)
        assert not query.HasCollisions(), q_deg
        # Non-adjacent links keep a visible clearance (not grazing) in these poses.
        distances = query.ComputeSignedDistancePairwiseClosestPoints(0.015)
        assert not distances, [(inspector.GetName(d.id_A), inspector.GetName(d.id_B), d.distance)
                               for d in distances]


def test_folded_pose_collides():
    """The collision geometry is not empty: folding the UR10e forearm onto the upper arm hits."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    mut.add_package(parser.package_map())
    ProcessModelDirectives(
        LoadModelDirectives(parser.package_map().ResolveUrl(mut.arm_directives_url("ur10e"))),
        plant, parser)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyContextFromRoot(context), np.deg2rad([0, -90, 170, 0, 0, 0]))
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    assert query.HasCollisions()
