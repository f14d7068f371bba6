"""Robot families: every shipped arm's FK against an independent DH / OPW computation and its
published dimensions, FK → IK → FK over every solution, ``robot.model: ur5e`` in a scene and a
small validated wall, and OPW arms from a cell's ``robot.opw`` block.

Frames: W world, B arm base, F flange, T TCP. Units: m, rad (tables in degrees).
"""

import math
import typing
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drake_masonry.kinematics.arm import ARMS, UR_SPEEDS_DEG, arm_kinematics, robot_arm
from drake_masonry.kinematics.common import wrap_pi
from drake_masonry.kinematics.drake_ik import solve_pose_ik
from drake_masonry.spec.cell import RobotModel, Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import pose_error

HERE = Path(__file__).parent
UR_ARMS = sorted(UR_SPEEDS_DEG)
OPW_ARMS = ["irb4600", "kr120_r2700"]

# Published tables, typed in again here (not imported), for the independent computations:
# UR: (d1, a2, a3, d4, d5, d6) [m]; OPW: (a1, a2, b, c1, c2, c3, c4) [m], offsets [rad], signs.
UR_TABLE = {
    "ur3e": (0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921),
    "ur5e": (0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996),
    "ur10e": (0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655),
    "ur16e": (0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655),
    "ur20": (0.2363, -0.862, -0.7287, 0.201, 0.1593, 0.1543),
    "ur30": (0.2363, -0.637, -0.5037, 0.201, 0.1593, 0.1543),
}
OPW_TABLE = {
    "irb4600": ((0.175, -0.175, 0.0, 0.495, 1.095, 1.271, 0.135),
                (0, 0, -math.pi / 2, 0, 0, 0), (1, 1, 1, 1, 1, 1)),
    "kr120_r2700": ((0.350, -0.041, 0.0, 0.675, 1.150, 1.200, 0.215),
                    (0, -math.pi / 2, 0, 0, 0, 0), (-1, 1, 1, -1, 1, -1)),
}


def _rot(axis: int, t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    T = np.eye(4)
    T[i, i], T[i, j], T[j, i], T[j, j] = c, -s, s, c
    return T


def _trans(x, y, z) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def dh_fk(q, table) -> np.ndarray:
    """Standard DH product Rz(θ) Tz(d) Tx(a) Rx(α), θ = q (UR: no offsets)."""
    d1, a2, a3, d4, d5, d6 = table
    rows = [(d1, 0, math.pi / 2), (0, a2, 0), (0, a3, 0), (d4, 0, math.pi / 2),
            (d5, 0, -math.pi / 2), (d6, 0, 0)]
    T = np.eye(4)
    for qi, (d, a, alpha) in zip(q, rows):
        T = T @ _rot(2, qi) @ _trans(0, 0, d) @ _trans(a, 0, 0) @ _rot(0, alpha)
    return T


def opw_fk(q, table) -> np.ndarray:
    """OPW chain as elementary transforms: Rz(θ1) T(a1, b, c1) Ry(θ2) T(0, 0, c2) Ry(θ3)
    T(a2, 0, c3) Rz(θ4) Ry(θ5) Rz(θ6) T(0, 0, c4), θ = sign · q − offset."""
    (a1, a2, b, c1, c2, c3, c4), offsets, signs = table
    t = np.asarray(signs) * np.asarray(q) - np.asarray(offsets)
    return (_rot(2, t[0]) @ _trans(a1, b, c1) @ _rot(1, t[1]) @ _trans(0, 0, c2)
            @ _rot(1, t[2]) @ _trans(a2, 0, c3) @ _rot(2, t[3]) @ _rot(1, t[4]) @ _rot(2, t[5])
            @ _trans(0, 0, c4))


def test_every_shipped_arm_is_a_robot_model():
    assert set(typing.get_args(RobotModel)) == set(ARMS) | {"opw"}


@pytest.mark.parametrize("name", UR_ARMS + OPW_ARMS)
def test_fk_matches_independent_computation(name):
    dut = arm_kinematics(name)
    rng = np.random.default_rng(11)
    for q in rng.uniform(dut.lower, dut.upper, size=(50, 6)):
        T = dh_fk(q, UR_TABLE[name]) if name in UR_TABLE else opw_fk(q, OPW_TABLE[name])
        dp, angle = pose_error(RigidTransform(T), dut.fk(q))
        assert dp < 1e-12 and angle < 1e-12


def reference_fk(name, q) -> np.ndarray:
    return dh_fk(q, UR_TABLE[name]) if name in UR_TABLE else opw_fk(q, OPW_TABLE[name])


@pytest.mark.parametrize("name", UR_ARMS + OPW_ARMS)
def test_batch_fk_points_and_jacobian_match_independent_computation(name):
    """The closed-form chain on batches (fk_batch, fk_points) agrees with the independent
    products to 1e-12 m / 1e-12; the Jacobian with central differences of them."""
    dut = arm_kinematics(name)
    Q = np.random.default_rng(12).uniform(-2 * math.pi, 2 * math.pi, size=(200, 6))
    T_ref = np.array([reference_fk(name, q) for q in Q])
    np.testing.assert_allclose(dut.fk_batch(Q), T_ref, rtol=0, atol=1e-12)
    p_FQ = np.array([0.03, -0.02, 0.25])
    np.testing.assert_allclose(dut.fk_points(Q, p_FQ), T_ref[:, :3, :3] @ p_FQ + T_ref[:, :3, 3],
                               rtol=0, atol=1e-12)
    h = 1e-6
    for q, T_q in zip(Q[:20], T_ref[:20], strict=True):
        T, J = dut.fk_jacobian(q)
        np.testing.assert_allclose(T, T_q, rtol=0, atol=1e-12)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            T_a, T_b = reference_fk(name, q + dq), reference_fk(name, q - dq)
            W = (T_a[:3, :3] - T_b[:3, :3]) / (2 * h) @ T_q[:3, :3].T  # [ω]×
            np.testing.assert_allclose(J[:3, i], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)
            np.testing.assert_allclose(J[3:, i], (T_a[:3, 3] - T_b[:3, 3]) / (2 * h), atol=1e-8)


@pytest.mark.parametrize("name", UR_ARMS)
def test_ur_zero_pose_and_peer_fk(name):
    d1, a2, a3, d4, d5, d6 = UR_TABLE[name]
    dut = arm_kinematics(name)
    # At q = 0 UR arms stretch along -x of Base, tool0 at (a2 + a3, -(d4 + d6), d1 - d5).
    assert np.allclose(dut.fk(np.zeros(6)).translation(), [a2 + a3, -(d4 + d6), d1 - d5],
                       atol=1e-15)
    peer = pytest.importorskip("ur_analytic_ik")
    for q in np.random.default_rng(4).uniform(-np.pi, np.pi, size=(20, 6)):
        T = getattr(peer, name).forward_kinematics(*q)
        assert np.allclose(T, dut.fk(q).GetAsMatrix4(), atol=1e-12)


def test_kuka_home_and_reach_from_published_dimensions():
    dut = arm_kinematics("kr120_r2700")
    # Home A2 = -90° (lower arm vertical), A3 = +90° (forearm horizontal): the flange sits
    # a1 + c3 + c4 in front of axis 1 and c1 + c2 + 41 mm up, tool axis along +x.
    X_BF = dut.fk(np.deg2rad([0, -90, 90, 0, 0, 0]))
    assert np.allclose(X_BF.translation(), [0.350 + 1.200 + 0.215, 0.0, 0.675 + 1.150 + 0.041],
                       atol=1e-12)
    assert np.allclose(X_BF.rotation().matrix()[:, 2], [1.0, 0.0, 0.0], atol=1e-12)
    # KUKA: positive A1 turns the arm clockwise seen from above (towards -y).
    assert dut.fk(np.deg2rad([10, -90, 90, 0, 0, 0])).translation()[1] < 0.0
    # Published reach 2701 mm is to the wrist point: a1 + c2 + sqrt(c3² + a2²).
    assert 0.350 + 1.150 + math.hypot(1.200, 0.041) == pytest.approx(2.701, abs=1e-3)
    assert dut.reach == pytest.approx(2.701 + 0.215, abs=1e-3)


@pytest.mark.parametrize("name", UR_ARMS + OPW_ARMS)
def test_fk_ik_fk_round_trip_every_solution(name):
    dut = arm_kinematics(name)
    rng = np.random.default_rng(8)
    for q in rng.uniform(np.maximum(dut.lower, -np.pi), np.minimum(dut.upper, np.pi),
                         size=(30, 6)):
        X_BF = dut.fk(q)
        solutions = dut.ik_raw(X_BF)
        assert len(solutions) >= 2
        assert min(float(np.max(np.abs(wrap_pi(s.q - q)))) for s in solutions) < 1e-8
        for sol in solutions:
            dp, angle = pose_error(X_BF, dut.fk(sol.q))
            assert dp < 1e-9 and angle < 1e-9
            assert sol.branch == dut.branch_of(sol.q)


def test_ur5e_cell_builds_a_scene_and_solves_ik():
    from drake_masonry.scene.diagram import Scene

    cell = Workcell.load(HERE / "ur5e_cell.yaml")
    arm = robot_arm(cell.robot)
    assert arm.name == "ur5e" and arm.reach == pytest.approx(
        math.hypot(0.425 + 0.3922, 0.1333) + math.hypot(0.0997, 0.0996))
    scene = Scene(cell)
    assert scene.plant.num_positions(scene.arm) == 6
    X_FT = cell.tool.X_FT.to_rigid_transform()
    # A TCP 0.3 m in front of the base, 0.15 m above the platform, pointing down.
    X_WT = RigidTransform(cell.pickup_pose(0.057).rotation(),
                          cell.robot.X_WBase.translation() + [0.0, 0.3, -0.05])
    X_BF = cell.robot.X_WBase.inverse() @ X_WT @ X_FT.inverse()
    solutions = arm.ik_all(X_BF, q_ref=cell.robot.q_home)
    assert solutions
    q = solutions[0].q
    scene.set_q(q)
    X_WT_scene = scene.plant.CalcRelativeTransform(scene.plant_context,
                                                   scene.plant.world_frame(), scene.frame_T)
    dp, angle = pose_error(X_WT, X_WT_scene)
    assert dp < 1e-9 and angle < 1e-9
    result = solve_pose_ik(scene.plant, scene.plant_context, scene.frame_T, X_WT, q + 0.02,
                           scene.arm, arm=arm)
    assert result is not None and result.pos_error < 1e-6 and result.same_branch


def test_ur5e_cell_validates_a_small_wall():
    from drake_masonry.planner.planner import Planner
    from drake_masonry.spec.wall import running_bond

    cell = Workcell.load(HERE / "ur5e_cell.yaml")
    wall = running_bond(2, 3, origin=(0.25, 0.0, 0.4), name="ur5e_wall_6")
    plan = Planner(wall, cell).plan()
    assert plan.robot == "ur5e"
    assert [t.brick_id for t in plan.failed()] == []
    assert len(plan.tasks) == 6 and all(t.min_clearance >= 0.0005 for t in plan.tasks)


def _opw_cell(tmp_path, block: str) -> Path:
    text = (HERE / "ur5e_cell.yaml").read_text().replace("  model: ur5e\n", block)
    path = tmp_path / "opw_cell.yaml"
    path.write_text(text)
    return path


IRB4600_BLOCK = """  model: opw
  opw:
    name: my_irb4600
    a1: 0.175
    a2: -0.175
    c1: 0.495
    c2: 1.095
    c3: 1.271
    c4: 0.135
    offsets_deg: [0, 0, -90, 0, 0, 0]
    lower_deg: [-180, -90, -180, -400, -125, -400]
    upper_deg: [180, 150, 75, 400, 120, 400]
    velocity_deg: [175, 175, 175, 250, 250, 360]
    mass: 435
"""


def test_opw_arm_from_a_parameter_block(tmp_path):
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from drake_masonry.scene.models import robot_model_url

    cell = Workcell.load(_opw_cell(tmp_path, IRB4600_BLOCK))
    dut, ref = robot_arm(cell.robot), arm_kinematics("irb4600")
    assert dut.name == "my_irb4600"
    assert np.allclose(dut.lower, ref.lower) and np.allclose(dut.velocity_limits,
                                                             ref.velocity_limits)
    plant = MultibodyPlant(0.0)
    (model,) = Parser(plant).AddModels(url=robot_model_url(cell.robot))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", model))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    for q in np.random.default_rng(2).uniform(ref.lower, ref.upper, size=(20, 6)):
        assert dut.fk(q).IsNearlyEqualTo(ref.fk(q), 1e-15)
        plant.SetPositions(context, q)
        X_BF = plant.CalcRelativeTransform(context, plant.GetFrameByName("base_link"),
                                           plant.GetFrameByName("flange"))
        assert max(pose_error(X_BF, dut.fk(q))) < 1e-9


def test_opw_block_bad_input(tmp_path):
    with pytest.raises(InputError, match="'opw'.*required with model 'opw'"):
        Workcell.load(_opw_cell(tmp_path, "  model: opw\n"))
    with pytest.raises(InputError, match="velocity_deg needs 6 positive numbers"):
        Workcell.load(_opw_cell(tmp_path, IRB4600_BLOCK.replace("[175, 175, 175, 250, 250, 360]",
                                                                "[175, 175]")))
    with pytest.raises(InputError, match="not allowed with model 'ur5e'"):
        Workcell.load(_opw_cell(tmp_path, "  model: ur5e\n" + IRB4600_BLOCK.split("\n", 1)[1]))
    with pytest.raises(InputError, match=r"opw_cell.yaml: field 'robot.model': Input should be "
                                         r"'ur3e', 'ur5e'"):
        Workcell.load(_opw_cell(tmp_path, "  model: kr6\n"))
