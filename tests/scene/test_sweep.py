"""Tests of drake_masonry.motion: the sweep (displacement) bounds, conservative advancement,
and the straight-line IK. Frames: W world, B base. Units: metres, radians."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CELLS, shipped
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform

from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.line_ik import line_ik
from drake_masonry.scene.bound import sweep_displacement
from drake_masonry.scene.diagram import Scene
from drake_masonry.scene.exact import CERT_TOL, certify
from drake_masonry.scene.sweep import PathChecker
from drake_masonry.state import AsBuiltWall


def checker(cell: str) -> PathChecker:
    """A fresh checker on its own scene (scenes hold state: never shared between tests)."""
    wall, c = shipped("nonstandard_28", cell)
    scene = Scene(c, wall)
    return PathChecker(scene, arm_kinematics(c.robot.model), step=0.002, far=0.05)


def robot_points_by_level(chk: PathChecker, q, by_geometry=False
                          ) -> dict[int, np.ndarray]:
    """World points (box corners, 16 points on each cylinder rim) of every moving robot
    collision geometry that is active in queries, grouped by geometry level (1..6) or, with
    ``by_geometry``, by the geometry's row in ``radii_by_geometry``."""
    scene = chk.scene
    qo = scene.query_object(q)
    inspector = qo.inspector()  # the context's shapes (a held brick may be reshaped)
    out: dict[int, list] = {}
    for gid, level in chk.sweep.level.items():
        if level == 0 or not scene.is_present(gid, qo):
            continue
        shape = inspector.GetShape(gid)
        if isinstance(shape, Box):
            h = np.array([shape.width(), shape.depth(), shape.height()]) / 2
            local = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
        elif isinstance(shape, Cylinder):
            a = np.linspace(0, 2 * math.pi, 16, endpoint=False)
            rim = np.stack([shape.radius() * np.cos(a), shape.radius() * np.sin(a),
                            np.zeros_like(a)], axis=1)
            local = np.vstack([rim + [0, 0, -shape.length() / 2],
                               rim + [0, 0, shape.length() / 2]])
        else:
            raise AssertionError(type(shape))
        key = chk.sweep.slot[gid] if by_geometry else level
        out.setdefault(key, []).append((qo.GetPoseInWorld(gid) @ local.T).T)
    return {k: np.vstack(v) for k, v in out.items()}


def true_travel(chk, q_a, dq, n=120) -> dict[int, float]:
    """Max over points and over the step of |p(s) − p(0)|, per level (dense sampling)."""
    p0 = robot_points_by_level(chk, q_a)
    worst = {k: 0.0 for k in p0}
    for s in np.linspace(0.0, 1.0, n + 1)[1:]:
        p = robot_points_by_level(chk, q_a + s * dq)
        for k in p0:
            worst[k] = max(worst[k], float(np.linalg.norm(p[k] - p0[k], axis=1).max()))
    return worst


def random_q(chk, rng):
    arm = chk.arm
    lo = np.maximum(arm.lower, -math.pi)
    hi = np.minimum(arm.upper, math.pi)
    return rng.uniform(lo, hi)


def planned_cycle(cell: str):
    """``(brick, as-built wall before it, its planned BrickTask)``: brick 14 of nonstandard_28
    on ``cell`` (a transit above the wall, a descent beside placed bricks, scan passes)."""
    from drake_masonry.planner.planner import Planner

    wall, c = shipped("nonstandard_28", cell)
    brick = wall.in_build_order()[14]
    as_built = AsBuiltWall.from_design(wall, before_order=brick.order)
    task = Planner(wall, c).plan_brick(brick, as_built, c.robot.q_home,
                                       c.pickup_pose(brick.size[2]), brick.X_WOdesign)
    assert task.ok
    return brick, as_built, task


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("holding", [False, True])
def test_sweep_bound_covers_every_geometry_point(cell, holding, rng):
    """The configuration-dependent bound (global and per carrier) is ≥ the true travel of
    every box corner / cylinder rim point on random steps, and tighter than the static one."""
    chk = checker(cell)
    scene = chk.scene
    scene.set_holding(scene.brick_sizes[0] if holding else None)
    ratios = []
    try:
        for trial in range(12):
            q_a = random_q(chk, rng)
            scale = [0.02, 0.1, 0.4][trial % 3]
            dq = rng.normal(size=6) * scale
            scene.set_q(q_a)
            R, Rc = chk.sweep.radii_by_carrier()
            V = np.abs(dq)
            bound = float(sweep_displacement(V, R))
            static = float(V @ chk.static_radii())
            travel = true_travel(chk, q_a, dq)
            worst = max(travel.values())
            assert worst <= static + 1e-12
            if np.isfinite(bound):
                assert worst <= bound + 1e-12, (trial, worst, bound)
                if scale <= 0.02:  # advancement-sized steps (a few cm of travel)
                    ratios.append(bound / static)
            sigma = V[:5].sum()
            for level, t in travel.items():
                k = level - 1
                per = float(V[:level] @ Rc[k, :level]) / (1 - sigma) if sigma < 1 else np.inf
                assert t <= per + 1e-12, (trial, level, t, per)
            assert np.all(R <= chk.static_radii() + 1e-9)  # never looser than the static radii
    finally:
        scene.set_holding(None)
    assert np.median(ratios) < 0.8  # the point of the exercise


@pytest.mark.parametrize("cell", CELLS)
def test_relative_bound_of_robot_pairs(cell, rng):
    """The relative travel of a distal geometry in the frame of a proximal link only uses the
    joints between them (the per-pair budget of check_polyline)."""
    chk = checker(cell)
    scene, plant = chk.scene, chk.scene.plant
    carriers = chk.sweep.carriers
    for _ in range(6):
        q_a = random_q(chk, rng)
        dq = rng.normal(size=6) * 0.1
        if np.abs(dq[:5]).sum() >= 1.0:
            continue
        scene.set_q(q_a)
        _, Rc = chk.sweep.radii_by_carrier()
        V = np.abs(dq)
        sigma = V[:5].sum()
        p0 = robot_points_by_level(chk, q_a)
        X0 = [plant.EvalBodyPoseInWorld(scene.plant_context, b) for b in carriers]
        worst = np.zeros((7, 7))
        for s in np.linspace(0, 1, 61)[1:]:
            p = robot_points_by_level(chk, q_a + s * dq)
            X = [plant.EvalBodyPoseInWorld(scene.plant_context, b) for b in carriers]
            for hi, pts in p.items():
                for lo in range(1, hi):
                    # positions in the frame of carrier lo - 1 (level lo)
                    a = (X0[lo - 1].inverse() @ p0[hi].T).T
                    b = (X[lo - 1].inverse() @ pts.T).T
                    worst[lo, hi] = max(worst[lo, hi], np.linalg.norm(b - a, axis=1).max())
        for hi in range(2, 7):
            for lo in range(1, hi):
                bound = float(V[lo:hi] @ Rc[hi - 1, lo:hi]) / (1 - sigma)
                assert worst[lo, hi] <= bound + 1e-12, (lo, hi, worst[lo, hi], bound)


@pytest.mark.parametrize("cell", CELLS)
def test_query_matches_scene_clearance(cell, rng):
    chk = checker(cell)
    scene = chk.scene
    ignore = frozenset({frozenset({"held_brick", "pickup_platform"}),
                        frozenset({"base_link", "link_2"})})
    for _ in range(25):
        q = random_q(chk, rng)
        for ign in (frozenset(), ignore):
            a = scene.clearance(q, chk.far, ign)
            b, combos = chk._query(q, ign)
            assert (a.distance, a.body_a, a.body_b) == (b.distance, b.body_a, b.body_b)
            if np.isfinite(a.distance):
                np.testing.assert_allclose(a.p_WA, b.p_WA, atol=1e-12)
                np.testing.assert_allclose(a.p_WB, b.p_WB, atol=1e-12)
                assert min(combos.values(), default=np.inf) >= a.distance - 1e-15 or \
                    a.body_a == a.body_b


def _static(chk: PathChecker) -> PathChecker:
    return PathChecker(chk.scene, chk.arm, chk.step, chk.far, tight=False)


def _home_and_grasp(cell):
    wall, c = shipped("nonstandard_28", cell)
    chk = checker(cell)
    arm = chk.arm
    X_WO = c.pickup_pose(wall.bricks[0].size[2])
    X_WT = X_WO @ c.tool.X_OT.to_rigid_transform()
    X_BF = (c.robot.X_WBase.inverse() @ X_WT
            @ c.tool.X_FT.to_rigid_transform().inverse())
    q_home = c.robot.q_home.copy()
    sols = arm.ik_all(RigidTransform(X_BF.rotation(), X_BF.translation() + [0, 0, 0.06]),
                      q_ref=q_home)
    return chk, arm, q_home, sols[0].q, X_BF


@pytest.mark.parametrize("cell", CELLS)
def test_tight_advancement_same_verdict_fewer_queries(cell):
    chk, arm, q_home, q_pre, X_BF = _home_and_grasp(cell)
    chk.scene.set_holding(None)
    static = _static(chk)
    # a joint move and the straight descent onto the brick (close to obstacles)
    line = line_ik(arm, arm.fk(q_pre), X_BF, q_pre)
    for path, req in ((np.vstack([q_home, q_pre]), 0.005), (line, 0.0005)):
        a = chk.check_polyline(path, req)
        b = static.check_polyline(path, req)
        assert a.ok == b.ok
        assert a.n_samples < b.n_samples, (a.n_samples, b.n_samples)
        # both are samples of the same clearance function, each within `step` of its min
        assert abs(a.min_clearance - b.min_clearance) <= chk.step + 1e-12


@pytest.mark.parametrize("cell", CELLS)
def test_collision_is_found(cell):
    """A joint move through the floor / platform is rejected by both advancements."""
    chk, arm, q_home, q_pre, X_BF = _home_and_grasp(cell)
    chk.scene.set_holding(None)
    below = arm.ik_all(RigidTransform(X_BF.rotation(), X_BF.translation() - [0, 0, 0.15]),
                       q_ref=q_pre)
    assert below
    path = np.vstack([q_pre, below[0].q])
    for c in (chk, _static(chk)):
        res = c.check_polyline(path, 0.005)
        assert not res.ok and res.min_clearance < 0.005


def test_line_ik_follows_the_line_and_polyline_deviation_is_small():
    arm = arm_kinematics("ur10e")
    q0 = np.array([0.3, -1.9, 1.6, -1.3, -1.57, 0.2])
    X0 = arm.fk(q0)
    X1 = RigidTransform(X0.rotation(), X0.translation() + [0.25, -0.15, -0.2])
    path = line_ik(arm, X0, X1, q0)
    np.testing.assert_array_equal(path[0], q0)
    p0, p1 = X0.translation(), X1.translation()
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    for q in path:
        p = arm.fk(q).translation()
        assert np.linalg.norm((p - p0) - ((p - p0) @ u) * u) < 1e-9
    mid = 0.5 * (path[1:] + path[:-1])
    dev = max(np.linalg.norm((arm.fk(q).translation() - p0)
                             - ((arm.fk(q).translation() - p0) @ u) * u)
              for q in mid)
    assert dev < 3e-5
    assert np.linalg.norm(arm.fk(path[-1]).translation() - p1) < 1e-9


@pytest.mark.parametrize("name", ["ur10e", "irb4600"])
def test_fk_batch_and_fk_jacobian_match_the_chain(name, rng):
    arm = arm_kinematics(name)
    Q = rng.uniform(-3, 3, (50, 6))
    T = arm.fk_batch(Q)
    for q, Tq in zip(Q, T, strict=True):
        np.testing.assert_allclose(Tq, arm.fk(q).GetAsMatrix4(), atol=1e-12)
        X, J = arm.fk_jacobian(q)
        np.testing.assert_allclose(X, arm.fk(q).GetAsMatrix4(), atol=1e-12)
        np.testing.assert_allclose(J, arm.jacobian(q), atol=1e-12)


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("grow", [1.0, 1.3])
def test_per_geometry_bound_covers_its_points(cell, grow, rng):
    """``radii_by_geometry``: the bound of one geometry alone covers its points' travel (the
    budget of a pair between it and a static or proximal body), also when the held brick is
    reshaped to a (larger) measured size in the context."""
    chk = checker(cell)
    scene = chk.scene
    scene.set_holding(np.asarray(scene.brick_sizes[0]) * grow)
    try:
        for trial in range(8):
            q_a = random_q(chk, rng)
            dq = rng.normal(size=6) * [0.02, 0.1][trial % 2]
            sigma = np.abs(dq[:5]).sum()
            if sigma >= 1.0:
                continue
            scene.set_q(q_a)
            R, Rg = chk.sweep.radii_by_geometry()
            R2, Rc = chk.sweep.radii_by_carrier()
            np.testing.assert_allclose(R, R2)
            assert np.all(Rg.max(axis=0) <= R + 1e-15)
            p0 = robot_points_by_level(chk, q_a, by_geometry=True)
            worst = dict.fromkeys(p0, 0.0)
            for s in np.linspace(0, 1, 81)[1:]:
                p = robot_points_by_level(chk, q_a + s * dq, by_geometry=True)
                for g in p0:
                    worst[g] = max(worst[g], float(np.linalg.norm(p[g] - p0[g], axis=1).max()))
            for g, t in worst.items():
                bound = float(np.abs(dq) @ Rg[g]) / (1 - sigma)
                assert t <= bound + 1e-12, (trial, g, t, bound)
    finally:
        scene.set_holding(None)


def _centre_and_axis(X) -> np.ndarray:
    """Origin and z axis of a pose (the centre and axis of a cylinder, capsule or sphere)."""
    M = X.GetAsMatrix4()
    return np.concatenate([M[:3, 3], M[:3, 2]])


@pytest.mark.parametrize("cell", CELLS)
def test_bodies_of_revolution_keep_their_place_when_their_joint_turns(cell, rng):
    """Every geometry flagged as turning about the last joint that moves it keeps its centre
    and axis in W when that joint alone turns; every one flagged as turning about the next
    joint keeps them in the frame of that joint's child (the carrier it is seen from)."""
    chk = checker(cell)
    scene, plant, sweep = chk.scene, chk.scene.plant, chk.sweep
    flagged = [(g, sweep.level[g], v) for g, v in sweep.revolves.items() if any(v)]
    assert len(flagged) >= 5
    for _ in range(4):
        q = random_q(chk, rng)
        for gid, level, (after, before) in flagged:
            for joint, flag in ((level - 1, before), (level, after)):
                if not flag:
                    continue
                seen = []
                for turn in (0.0, rng.uniform(0.3, 3.0)):
                    qt = q.copy()
                    qt[joint] += turn
                    qo = scene.query_object(qt)
                    X_WG = qo.GetPoseInWorld(gid)
                    if joint == level:  # seen from the child of the joint it turns about
                        X_WG = plant.EvalBodyPoseInWorld(
                            scene.plant_context, sweep.carriers[joint]).inverse() @ X_WG
                    seen.append(_centre_and_axis(X_WG))
                np.testing.assert_allclose(seen[1], seen[0], atol=1e-9)


def test_pairs_of_revolution_need_no_budget_and_others_keep_their_joints():
    """UR10e: the four robot pairs always within range turn about the joints between them
    (no budget); the base and the upper-arm tube keep joint 2 only (reported at a lower bound:
    no budget); the held brick and a wall brick keep all six joints."""
    chk = checker("ur10e_cell")
    sweep = chk.sweep
    insp = chk.scene.scene_graph.model_inspector()
    gid = {insp.GetName(g).split("::")[-1]: g for g in sweep.revolves}  # the robot's
    constant = [("base_link_collision_0", "link_2_collision_0"),
                ("link_3_collision_2", "link_5_collision_0"),
                ("link_4_collision_1", "link_6_collision_0"),
                ("gripper_housing", "link_5_collision_1")]
    for a, b in constant:
        assert sweep.pair_key(gid[a], gid[b]) is None
        assert sweep.pair_key(gid[b], gid[a]) is None
    tube = gid["link_2_collision_1"]
    # joint 2 only moves the base and the tube apart; they are reported at a lower bound of
    # their distance over that joint (20.9 mm, above every clearance the cell requires), so
    # they need no budget either (scene.chain.exclude_fixed_pairs)
    assert chk.scene.chain.pair_range(gid["base_link_collision_0"], tube)[:2] == (1, 2)
    assert sweep.pair_key(gid["base_link_collision_0"], tube) is None
    assert [p.joint for p in chk.scene.fixed_pairs
            if {p.id_A, p.id_B} == {gid["base_link_collision_0"], tube}] == [1]
    held = gid["held_brick"]
    wall_brick = next(g for g in sweep.level if chk.scene.geometry_name(g) == "brick_c0b1")
    assert sweep.pair_key(wall_brick, held) == (0, 6, sweep.slot[held])


def test_fixed_pairs_are_reported_at_their_one_distance_and_not_computed(rng):
    """UR10e: the pairs of one distance are filtered out of SceneGraph's pairwise query and
    reported by ``distance_pairs`` once each at that distance — base and shoulder at
    ``hypot(20 mm, 0.7 mm)`` (shoulder cylinder r 90 mm on the joint-2 axis 180.7 mm up, its
    end 115 mm from the joint-1 axis; base cylinder r 95 mm, 90 mm tall), certified
    (:mod:`drake_masonry.scene.exact`: at most the true distance, within ``CERT_TOL``)."""
    scene = checker("ur10e_cell").scene
    insp = scene.scene_graph.model_inspector()
    fixed = {(insp.GetName(p.id_A).split("::")[-1], insp.GetName(p.id_B).split("::")[-1]):
             (p.id_A, p.id_B, p.distance) for p in scene.fixed_pairs if p.joint is None}
    bounded = [(p.id_A, p.id_B, p.distance) for p in scene.fixed_pairs if p.joint is not None]
    assert {("base_link_collision_0", "link_2_collision_0"),
            ("link_3_collision_2", "link_5_collision_0"),
            ("link_4_collision_1", "link_6_collision_0"),
            ("link_5_collision_1", "gripper_housing")} <= set(fixed)
    d_shoulder = fixed[("base_link_collision_0", "link_2_collision_0")][2]
    true = math.hypot(0.020, 0.1807 - 0.09 - 0.09)
    assert true - CERT_TOL <= d_shoulder <= true + 1e-9  # certified: never above the truth
    ids = {frozenset((a, b)) for a, b, _ in [*fixed.values(), *bounded]}
    for _ in range(20):
        q = scene.cell.robot.q_home + rng.uniform(-2.0, 2.0, 6)
        qo, pairs = scene.distance_pairs(q, 0.05)
        raw = qo.ComputeSignedDistancePairwiseClosestPoints(0.05)
        assert not [r for r in raw if frozenset((r.id_A, r.id_B)) in ids]
        reported = [frozenset((r.id_A, r.id_B)) for r in pairs if frozenset((r.id_A, r.id_B))
                    in ids]
        assert sorted(map(sorted, reported)) == sorted(
            sorted((a, b)) for a, b, d in [*fixed.values(), *bounded] if d <= 0.05)
        for a, b, d in fixed.values():
            drake = qo.ComputeSignedDistancePairClosestPoints(a, b).distance
            assert d - 1e-6 <= drake <= d + 1e-4
        for a, b, d in bounded:  # one joint moves them: reported at a lower bound
            assert certify(qo, qo.ComputeSignedDistancePairClosestPoints(a, b)).distance >= d
    c = scene.clearance(scene.cell.robot.q_home, 0.05)
    assert (c.body_a, c.body_b, c.distance) == ("base_link", "link_2", d_shoulder)
    assert np.linalg.norm(c.p_WA - c.p_WB) == pytest.approx(d_shoulder, abs=1e-4)
