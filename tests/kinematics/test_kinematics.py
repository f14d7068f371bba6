"""drake_masonry.kinematics: analytic IK round trips over every branch, limits, Drake IK wrapper.

Frames: B arm base, F flange, W world (= B here), T flange or an offset TCP. Units: m, rad.
"""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import FixedOffsetFrame
from pydrake.systems.framework import DiagramBuilder

from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.common import wrap_pi, wrap_to_limits
from drake_masonry.kinematics.drake_ik import solve_pose_ik
from drake_masonry.kinematics.ur import DHParameters, URKinematics
from drake_masonry.scene.models import add_package, arm_model_url
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import pose_error

ARMS = ["ur10e", "irb4600"]
GENERIC_POSES_DEG = {
    "ur10e": [[0, -90, 90, -90, -90, 0], [30, -110, 80, -60, -95, 20],
              [-60, -70, 120, -140, 80, 5]],
    "irb4600": [[0, 30, 0, 0, 60, 0], [20, 10, -20, 30, 50, -40], [-45, 40, 10, -60, 70, 90]],
}


def angle_distance(q_a, q_b):
    """Largest joint difference modulo 2π [rad]."""
    return float(np.max(np.abs(wrap_pi(np.asarray(q_a) - np.asarray(q_b)))))


@pytest.mark.parametrize("name", ARMS)
def test_ik_round_trip_every_branch(name):
    dut = arm_kinematics(name)
    rng = np.random.default_rng(0)
    counts = []
    for _ in range(60):
        q = rng.uniform(dut.lower, dut.upper)
        X_BF = dut.fk(q)
        solutions = dut.ik_raw(X_BF)
        counts.append(len(solutions))
        assert 2 <= len(solutions) <= 8 and len(solutions) % 2 == 0
        for sol in solutions:
            dp, angle = pose_error(X_BF, dut.fk(sol.q))
            assert dp < 1e-6 and angle < 1e-6
            assert sol.branch == dut.branch_of(sol.q)
        assert len({s.branch for s in solutions}) == len(solutions)  # one solution per branch
        distances = [angle_distance(s.q, q) for s in solutions]
        best = int(np.argmin(distances))
        assert distances[best] < 1e-6
        assert solutions[best].branch == dut.branch_of(q)
        # Within limits, the original q is found again (modulo 2π) and every result is legal.
        limited = dut.ik_all(X_BF, q_ref=q)
        assert np.max(np.abs(limited[0].q - q)) < 1e-6
        assert all(dut.within_limits(s.q) for s in limited)
    # Some random poses cannot be reached over the back; most have all 8 branches.
    assert np.mean(np.array(counts) == 8) > 0.6


@pytest.mark.parametrize("name", ARMS)
def test_generic_poses_have_eight_branches(name):
    dut = arm_kinematics(name)
    for q_deg in GENERIC_POSES_DEG[name]:
        solutions = dut.ik_raw(dut.fk(np.deg2rad(q_deg)))
        assert len(solutions) == 8
        assert {s.branch for s in solutions} == {
            f"{s}/{e}/{w}" for s in ("front", "back") for e in ("up", "down")
            for w in ("noflip", "flip")}


def test_known_branches_and_signs():
    ur, abb = arm_kinematics("ur10e"), arm_kinematics("irb4600")
    q = np.deg2rad([0, -90, 90, -90, -90, 0])
    assert any(angle_distance(s.q, q) < 1e-9 for s in ur.ik_raw(ur.fk(q)))
    assert ur.branch_of(q) == "front/up/flip"
    q_abb = np.deg2rad([0, 30, 0, 0, 60, 0])
    assert any(angle_distance(s.q, q_abb) < 1e-9 for s in abb.ik_raw(abb.fk(q_abb)))
    assert abb.branch_of(q_abb) == "front/up/noflip"
    # ABB signs: q2 > 0 moves the flange forward (+x) and down; q3 > 0 moves it down.
    p0 = abb.fk(np.zeros(6)).translation()
    p2 = abb.fk(np.deg2rad([0, 10, 0, 0, 0, 0])).translation()
    p3 = abb.fk(np.deg2rad([0, 0, 10, 0, 0, 0])).translation()
    assert p2[0] > p0[0] - 1e-3 and p2[2] < p0[2] and p3[2] < p0[2]
    # Unreachable poses give no solutions.
    far = RigidTransform([5.0, 0.0, 0.0])
    assert ur.ik_raw(far) == [] and abb.ik_raw(far) == []


@pytest.mark.parametrize("name", ARMS)
def test_reach_bounds_sampled_flange_distances(name):
    dut = arm_kinematics(name)
    rng = np.random.default_rng(2)
    d = [np.linalg.norm(dut.fk(rng.uniform(-np.pi, np.pi, 6)).translation() - dut.p_B_shoulder)
         for _ in range(2000)]
    assert max(d) <= dut.reach
    assert max(d) > 0.97 * dut.reach
    if name == "irb4600":  # attained with the arm stretched horizontally
        psi3 = math.atan2(-0.175, 1.271)
        X_BF = dut.fk([0, math.pi / 2, -psi3 - math.pi / 2, 0, psi3, 0])
        assert np.linalg.norm(X_BF.translation() - dut.p_B_shoulder) == pytest.approx(dut.reach)


def test_wrist_singularity_uses_reference():
    dut = arm_kinematics("irb4600")
    q = np.deg2rad([10, 20, -30, 40, 0, 25])  # q5 = 0: only q4 + q6 is determined
    X_BF = dut.fk(q)
    solutions = dut.ik_raw(X_BF, q_ref=q)
    for sol in solutions:
        dp, angle = pose_error(X_BF, dut.fk(sol.q))
        assert dp < 1e-9 and angle < 1e-9
    assert min(angle_distance(s.q, q) for s in solutions) < 1e-9


def test_wrap_to_limits():
    lower, upper = np.array([-2 * math.pi, -math.pi]), np.array([2 * math.pi, math.pi / 2])
    q = np.array([3.0, 2.0])
    lower[1], upper[1] = -5.0, 1.5
    assert wrap_to_limits(q, lower, upper) == pytest.approx([3.0, 2.0 - 2 * math.pi])
    assert wrap_to_limits(q, lower, upper, q_ref=[-3, 0]) == pytest.approx(
        [3.0 - 2 * math.pi, 2.0 - 2 * math.pi])
    assert wrap_to_limits([0.0, 2.0], [-0.5, -0.5], [0.5, 0.5]) is None
    dut = arm_kinematics("ur10e")
    q_ref = np.deg2rad([350, 0, 0, -350, 0, 0])
    q_wrapped = dut.wrap_to_limits(np.deg2rad([-10, 0, 0, 10, 0, 0]), q_ref)
    assert q_wrapped == pytest.approx(np.deg2rad([350, 0, 0, -350, 0, 0]))


@pytest.mark.parametrize("name", ARMS)
def test_limits_margin_and_manipulability(name):
    dut = arm_kinematics(name)
    for limits in (dut.velocity_limits, dut.acceleration_limits, dut.jerk_limits):
        assert limits.shape == (6,) and np.all(limits > 0)
    assert np.all(dut.jerk_limits == 10 * dut.acceleration_limits)
    q_mid = 0.5 * (dut.lower + dut.upper)
    assert dut.joint_limit_margin(q_mid) == pytest.approx(np.min(0.5 * (dut.upper - dut.lower)))
    q_out = q_mid.copy()
    q_out[1] = dut.upper[1] + 0.1
    assert dut.joint_limit_margin(q_out) == pytest.approx(-0.1)
    assert not dut.within_limits(q_out)
    # Jacobian against central differences of the FK.
    rng = np.random.default_rng(1)
    q = rng.uniform(dut.lower, dut.upper)
    J = dut.jacobian(q)
    h = 1e-6
    X_BF = dut.fk(q)
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        X_plus, X_minus = dut.fk(q + dq), dut.fk(q - dq)
        v = (X_plus.translation() - X_minus.translation()) / (2 * h)
        dR = (X_plus.rotation().matrix() - X_minus.rotation().matrix()) / (2 * h)
        W = dR @ X_BF.rotation().matrix().T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        assert np.allclose(J[:, i], np.concatenate([w, v]), atol=1e-7)
    assert dut.manipulability(q) > 0.0
    # Wrist singularity (q5 = 0) has zero manipulability.
    q_singular = q.copy()
    q_singular[4] = 0.0
    assert dut.manipulability(q_singular) < 1e-9 * dut.manipulability(q)
    J = dut.jacobian(q)
    assert dut.manipulability(q) == pytest.approx(math.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)


def test_bad_input():
    dut = arm_kinematics("ur10e")
    with pytest.raises(InputError, match="6 entries"):
        dut.fk([0.0, 0.0])
    with pytest.raises(InputError, match="finite"):
        dut.fk([0.0, math.nan, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="unknown arm 'kr6'"):
        arm_kinematics("kr6")
    with pytest.raises(InputError, match="UR-type"):
        URKinematics(name="bad", joint_names=dut.joint_names, lower=dut.lower, upper=dut.upper,
                     velocity_limits=dut.velocity_limits,
                     acceleration_limits=dut.acceleration_limits, jerk_limits=dut.jerk_limits,
                     params=DHParameters(d=(0.1,) * 6, a=(0.1,) * 6, alpha=(0.0,) * 6))
    with pytest.raises(InputError, match=r"X_BF\[0\] is not finite"):
        dut.ik_raw(RigidTransform([math.nan, 0.0, 0.0]))


@pytest.fixture(scope="module")
def ur_scene():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    add_package(parser.package_map())
    (model,) = parser.AddModels(url=arm_model_url("ur10e"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", model))
    frame_F = plant.GetFrameByName("flange", model)
    # A TCP 0.2 m out of the flange, as a tool would add.
    frame_T = plant.AddFrame(FixedOffsetFrame("tcp", frame_F, RigidTransform([0.0, 0.0, 0.2])))
    plant.Finalize()
    diagram = builder.Build()
    return diagram, plant, model, frame_T


@pytest.mark.parametrize("min_distance", [None, 0.005])
def test_solve_pose_ik_from_nearby_seed(ur_scene, min_distance):
    diagram, plant, model, frame_T = ur_scene
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    q_goal = np.deg2rad([10, -100, 95, -85, -90, 15])
    plant.SetPositions(plant_context, model, q_goal)
    X_WT_target = plant.CalcRelativeTransform(plant_context, plant.world_frame(), frame_T)
    q_before = np.deg2rad([0, -90, 90, -90, -90, 0])
    plant.SetPositions(plant_context, model, q_before)
    q_seed = q_goal + np.deg2rad([3, -2, 2, 3, -3, 2])
    result = solve_pose_ik(plant, plant_context, frame_T, X_WT_target, q_seed, model,
                               min_distance=min_distance)
    assert result is not None
    assert result.pos_error <= 1e-6 and result.rot_error <= 1e-6
    plant.SetPositions(plant_context, model, result.q)
    dp, angle = pose_error(X_WT_target,
                           plant.CalcRelativeTransform(plant_context, plant.world_frame(), frame_T))
    assert dp <= 1e-6 and angle <= 1e-6
    assert result.same_branch is True and result.branch == "front/up/flip"
    # The analytic IK of the flange pose agrees with the Drake solution's branch.
    X_TF = RigidTransform([0.0, 0.0, -0.2])
    arm = arm_kinematics("ur10e")
    analytic = arm.ik_all(X_WT_target @ X_TF, q_ref=result.q)
    assert analytic[0].branch == result.branch
    assert np.max(np.abs(analytic[0].q - result.q)) < 1e-4


def test_solve_pose_ik_unreachable_returns_none(ur_scene):
    diagram, plant, model, frame_T = ur_scene
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    q_seed = np.deg2rad([0, -90, 90, -90, -90, 0])
    result = solve_pose_ik(plant, plant_context, frame_T, RigidTransform([3.0, 0.0, 0.5]),
                               q_seed, model)
    assert result is None
    with pytest.raises(InputError, match="q_seed"):
        solve_pose_ik(plant, plant_context, frame_T, RigidTransform(), np.zeros(3), model)


def test_solve_pose_ik_keeps_other_instances_fixed():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    add_package(parser.package_map())
    (ur,) = parser.AddModels(url=arm_model_url("ur10e"))
    (abb,) = parser.AddModels(url=arm_model_url("irb4600"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", ur))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", abb),
                     RigidTransform([4.0, 0.0, 0.0]))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    q_abb = np.deg2rad([10, 20, -10, 5, 60, 0])
    plant.SetPositions(plant_context, abb, q_abb)
    frame_F = plant.GetFrameByName("flange", abb)
    q_goal = np.deg2rad([-20, 35, 5, 10, 50, 30])
    plant.SetPositions(plant_context, abb, q_goal)
    X_WF = plant.CalcRelativeTransform(plant_context, plant.world_frame(), frame_F)
    plant.SetPositions(plant_context, abb, q_abb)
    q_ur = plant.GetPositions(plant_context, ur).copy()
    result = solve_pose_ik(plant, plant_context, frame_F, X_WF, q_goal + 0.03, abb)
    assert result is not None and result.same_branch and result.branch == "front/up/noflip"
    assert np.max(np.abs(result.q - q_goal)) < 1e-6
    # plant_context is left as it was: the UR (fixed) and the IRB 4600 (restored).
    assert np.array_equal(plant.GetPositions(plant_context, abb), q_abb)
    assert np.array_equal(plant.GetPositions(plant_context, ur), q_ur)


@pytest.mark.parametrize("name", ["ur10e", "irb4600"])
def test_fk_batch_matches_fk(name):
    arm = arm_kinematics(name)
    rng = np.random.default_rng(7)
    Q = rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), size=(40, 6))
    T = arm.fk_batch(Q)
    assert T.shape == (40, 4, 4)
    for q, T_i in zip(Q, T):
        assert np.allclose(arm.fk(q).GetAsMatrix4(), T_i, atol=1e-12)
