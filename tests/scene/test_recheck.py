"""Incremental re-checking (drake_masonry.scene.recheck) and the ray tests of the scene (boxes
exactly, round shapes' meshes only inside their bounding capsules).

Frames: W world. Units: metres, radians.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shipped
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.line_ik import line_ik
from drake_masonry.scene import recheck
from drake_masonry.scene.diagram import Scene
from drake_masonry.scene.queries import ray_box_crossings, segment_axis_distances
from drake_masonry.scene.recheck import any_near, brick_aabbs, grown_items, near_mask
from drake_masonry.scene.sweep import PathChecker
from drake_masonry.state import AsBuiltWall, PlacedBrick


@pytest.fixture
def descent():
    """A UR10e checker with the pickup brick on its platform, and the straight descent of the
    empty gripper onto it (1.5 cm short of the grasp: near the pickup brick)."""
    wall, cell = shipped("nonstandard_28", "ur10e_cell")
    scene = Scene(cell, wall)
    arm = arm_kinematics(cell.robot.model)
    chk = PathChecker(scene, arm, step=0.002, far=0.05)
    X_WO = cell.pickup_pose(wall.bricks[0].size[2])
    pickup = PlacedBrick("pickup", X_WO, np.asarray(wall.bricks[0].size))
    scene.set_holding(None)
    scene.set_as_built(AsBuiltWall(), pickup)
    X_BW = cell.robot.X_WBase.inverse()
    X_TF = cell.tool.X_FT.to_rigid_transform().inverse()
    X_WT = X_WO @ cell.tool.X_OT.to_rigid_transform()

    def X_BF(dz):
        return X_BW @ RigidTransform(X_WT.rotation(), X_WT.translation() + [0, 0, dz]) @ X_TF

    q0 = arm.ik_all(X_BF(0.15), q_ref=cell.robot.q_home)[0].q
    path = line_ik(arm, X_BF(0.15), X_BF(0.015), q0)
    return wall, cell, scene, chk, pickup, path


def fresh(chk: PathChecker) -> PathChecker:
    """A checker on the same scene without stored results."""
    return PathChecker(chk.scene, chk.arm, step=chk.step, far=chk.far)


def test_far_brick_reuses_the_result_exactly(descent):
    wall, _, scene, chk, pickup, path = descent
    first = chk.check_polyline(path, 0.005)
    assert first.ok and "pickup_brick" in first.pair
    n = chk.n_queries
    far_brick = wall.in_build_order()[0]  # on the construction platform, metres away
    scene.set_as_built(AsBuiltWall([PlacedBrick(far_brick.id, far_brick.X_WOdesign,
                                                np.asarray(far_brick.size))]), pickup)
    again = chk.check_polyline(path, 0.005)
    assert chk.n_queries == n and chk.recheck.n_reused == 1
    assert again == first == fresh(chk).check_polyline(path, 0.005)


def test_brick_in_the_way_is_checked_again(descent):
    wall, _, scene, chk, pickup, path = descent
    assert chk.check_polyline(path, 0.005).ok
    n = chk.n_queries
    # a wall brick on top of the pickup brick, turned by 90°: the descending fingers meet it
    b = wall.in_build_order()[0]
    X_up = RigidTransform(pickup.X_WO.rotation() @ RotationMatrix.MakeZRotation(np.pi / 2),
                          pickup.X_WO.translation() + [0, 0, 0.06])
    scene.set_as_built(AsBuiltWall([PlacedBrick(b.id, X_up, np.asarray(b.size))]), pickup)
    again = chk.check_polyline(path, 0.005)
    assert chk.n_queries > n and chk.recheck.n_reused == 0
    assert not again.ok and again.min_clearance < 0.005
    assert again == fresh(chk).check_polyline(path, 0.005)


def test_removed_brick_is_checked_again(descent):
    _, _, scene, chk, _, path = descent
    first = chk.check_polyline(path, 0.005)
    scene.set_as_built(AsBuiltWall(), None)  # the pickup brick is gone
    again = chk.check_polyline(path, 0.005)
    assert chk.recheck.n_reused == 0
    assert again.min_clearance > first.min_clearance + 0.01
    assert again == fresh(chk).check_polyline(path, 0.005)


def test_same_config_check_reused_and_other_held_size_not(descent):
    _, _, scene, chk, _, path = descent
    a = chk.check_config(path[-1], 0.005)
    b = chk.check_config(path[-1], 0.005)
    assert a == b and chk.recheck.n_reused == 1 and chk.n_queries == 1
    scene.set_holding((0.2, 0.1, 0.05))  # another key: a new query
    chk.check_config(path[-1], 0.005)
    assert chk.n_queries == 2


def test_brick_aabbs_and_gap():
    X = RigidTransform(np.array([1.0, 2.0, 0.5])).GetAsMatrix34()
    box = brick_aabbs([("b", X.tobytes(), (0.2, 0.1, 0.05))])
    np.testing.assert_allclose(box, [[[0.9, 1.95, 0.45], [1.1, 2.05, 0.5]]], atol=1e-12)
    robot = np.array([[[1.1 + 0.0499, 1.9, 0.4], [1.5, 2.1, 0.6]]])  # 49.9 mm off in x
    assert any_near(box, robot, 0.05)
    assert not any_near(box, robot + [0.0002, 0.0, 0.0], 0.05)  # 50.1 mm off
    assert not any_near(brick_aabbs([]), robot, 0.05)


def test_brick_aabbs_kept_per_item_and_grown_items(rng):
    """Each item's box is computed once and is the one of the whole batch, bit for bit; an
    item with an array is computed and not kept; ``grown_items`` builds on the last set only
    when the list extends it with the same objects."""
    items = []
    for k in range(40):
        R = RotationMatrix.MakeZRotation(rng.uniform(-3, 3)) @ RotationMatrix.MakeXRotation(
            rng.uniform(-0.2, 0.2))
        X = RigidTransform(R, rng.uniform(-2, 2, 3)).GetAsMatrix34()
        items.append((f"b{k}", X.tobytes(), tuple(rng.uniform(0.05, 0.3, 3).tolist())))
    recheck._AABBS.clear()
    whole = recheck._compute_aabbs(items)
    assert np.array_equal(brick_aabbs(items[:7]), whole[:7])
    assert len(recheck._AABBS) == 7
    assert np.array_equal(brick_aabbs(items), whole)  # 7 kept, 33 computed
    assert len(recheck._AABBS) == 40
    unhashable = [(bid, pose, np.array(size)) for bid, pose, size in items[:3]]
    assert np.array_equal(brick_aabbs(unhashable), whole[:3])
    assert len(recheck._AABBS) == 40
    made = []

    def item_of(b):
        made.append(b)
        return (b.id,)

    bricks = [PlacedBrick(f"p{k}", RigidTransform(), np.ones(3)) for k in range(5)]
    state = grown_items(bricks[:3], ([], frozenset()), item_of)
    state = grown_items(bricks, state, item_of)
    assert state[1] == frozenset((f"p{k}",) for k in range(5)) and len(made) == 5
    state = grown_items([bricks[0], bricks[2]], state, item_of)  # not an extension: rebuilt
    assert state[1] == {("p0",), ("p2",)} and len(made) == 7


def test_ray_box_crossings_numbers():
    X = np.array([RigidTransform(np.array([0.0, 0.0, 1.0])).GetAsMatrix4()])
    half = np.array([[0.5, 0.25, 0.1]])
    o = np.array([[0.0, 0.0, 3.0], [0.0, 0.0, 1.0], [0.6, 0.0, 3.0], [-2.0, 0.25, 1.0]])
    u = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    t = ray_box_crossings(o, u, X, half)[:, 0]
    np.testing.assert_allclose(t[:2], [1.9, 0.1], atol=1e-12)  # entry; exit from inside
    assert t[2] == np.inf  # passes beside the box
    assert t[3] == pytest.approx(1.5)  # along a face (parallel slab, on its boundary)


def test_segment_axis_distances_numbers(rng):
    """Closed cases, then random segments against a dense sampling of both segments."""
    C = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    z = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    half = np.array([0.5, 0.0])  # an axis segment along z, and a point at (1, 0, 0)
    A = np.array([[-1.0, 0.3, 0.2], [0.2, 0.0, 2.0], [0.4, 0.0, -1.0], [3.0, 0.0, 0.0]])
    D = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.1], [0.0, 0.0, 0.0]])
    got = segment_axis_distances(A, D, C, z, half)
    np.testing.assert_allclose(got[:, 0], [0.3, np.hypot(0.2, 1.5), np.hypot(0.4, 0.4), 3.0],
                               atol=1e-12)  # crossing, parallel beyond the end, short, a point
    np.testing.assert_allclose(got[:, 1], [np.hypot(0.3, 0.2), np.hypot(0.8, 2.0),
                                           np.hypot(0.6, 0.9), 2.0], atol=1e-12)
    A, D = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    C, z = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    half = np.array([0.0, 0.3, 1.0])
    s = np.linspace(0.0, 1.0, 801)
    P = A[:, None, :] + s[None, :, None] * D[:, None, :]  # (50, 801, 3)
    got = segment_axis_distances(A, D, C, z, half)
    for j in range(3):
        Q = C[j] + np.linspace(-half[j], half[j], 401)[:, None] * z[j]
        ref = np.linalg.norm(P[:, :, None] - Q[None, None], axis=3).min(axis=(1, 2))
        assert np.all(got[:, j] <= ref + 1e-12) and np.all(ref - got[:, j] < 5e-3)


def _mesh_crossings(scene, p_WA, p_WB, q, end_gap=1e-3):
    """The reference: every shape as a trimesh in W; per segment, name -> its first crossing
    [m] before the end gap."""
    d = p_WB - p_WA
    length = np.linalg.norm(d, axis=1)
    out = [{} for _ in p_WA]
    for name, mesh in scene.solid_meshes(q):
        locs, i_ray, _ = mesh.ray.intersects_location(p_WA, d / length[:, None],
                                                      multiple_hits=True)
        for loc, r in zip(locs, i_ray, strict=True):
            dist = float(np.linalg.norm(loc - p_WA[r]))
            if dist < length[r] - end_gap:
                out[r][name] = min(dist, out[r].get(name, np.inf))
    return out


def test_ray_blockers_match_the_mesh_reference(rng):
    """Same segments blocked as by meshes of every shape, each by a shape it meets first (two
    link cylinders that share an end face tie)."""
    wall, cell = shipped("nonstandard_28", "ur10e_cell")
    scene = Scene(cell, wall)
    scene.set_as_built(AsBuiltWall.from_design(wall, before_order=14))
    scene.set_holding(tuple(wall.bricks[0].size))
    q = cell.robot.q_home
    p_WT, p_WO = scene.X_WT(q).translation(), wall.bricks[0].X_WOdesign.translation()
    lo, hi = np.minimum(p_WT, p_WO) - 0.5, np.maximum(p_WT, p_WO) + 0.5
    A, B = rng.uniform(lo, hi, size=(400, 3)), rng.uniform(lo, hi, size=(400, 3))
    got = scene.ray_blockers(A, B, q)
    assert len(got) > 40 and len({n for _, n in got}) > 3  # robot, held brick, wall, ...
    ref = _mesh_crossings(scene, A, B, q)
    assert [r for r, _ in got] == [r for r, hits in enumerate(ref) if hits]
    for r, name in got:
        assert ref[r][name] == pytest.approx(min(ref[r].values()), abs=1e-9)


def test_near_mask_equals_the_pairwise_overlap_test(rng):
    """The boxes found near are exactly those whose grown box overlaps some robot box."""
    lo = rng.uniform(-1.0, 1.0, size=(300, 3))
    boxes = np.stack([lo, lo + rng.uniform(0.01, 0.3, size=(300, 3))], axis=1)
    rlo = rng.uniform(-0.5, 0.5, size=(40, 3))
    robot = np.stack([rlo, rlo + rng.uniform(0.01, 0.2, size=(40, 3))], axis=1)
    ref = np.array([any(np.all(r[0] <= b[1] + 0.05) and np.all(r[1] >= b[0] - 0.05)
                        for r in robot) for b in boxes])
    got = near_mask(boxes, robot, 0.05)
    assert 20 < got.sum() < 280
    np.testing.assert_array_equal(got, ref)
    assert not near_mask(boxes, robot + 10.0, 0.05).any()
