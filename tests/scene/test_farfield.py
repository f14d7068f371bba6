"""Tests of drake_masonry.scene.farfield: its lower bound never exceeds Drake's distance of any
unfiltered pair, the checker that skips the queries it certifies takes the same samples and
returns the same results with fewer queries, and an unsound bound would be caught.
Frames: W world. Units: metres, radians."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CELLS, shipped
from test_sweep import _home_and_grasp, checker, planned_cycle, random_q

from drake_masonry.scene.chain import ArmChain
from drake_masonry.scene.exact import CERT_TOL
from drake_masonry.scene.farfield import FarField, segment_directions, slab_bounds, shape_terms
from drake_masonry.scene.queries import FixedPair
from drake_masonry.state import AsBuiltWall, PlacedBrick


def _half_built(cell: str, holding: bool):
    """A checker on nonstandard_28 with the first 14 bricks placed, holding brick 0 or with
    it waiting on the pickup platform."""
    chk = checker(cell)
    wall, c = shipped("nonstandard_28", cell)
    b0 = wall.bricks[0]
    pickup = None if holding else PlacedBrick(b0.id, c.pickup_pose(b0.size[2]), b0.size)
    chk.scene.set_as_built(AsBuiltWall.from_design(wall, before_order=14), pickup)
    chk.scene.set_holding(b0.size if holding else None)
    return chk


def _nearest(chk, q) -> float:
    """``max(0, d)`` [m] of the closest unfiltered pair that is not a fixed pair (Drake,
    range 3 m; cylinder pairs certified, never above the true distance)."""
    _, pairs = chk.scene.distance_pairs(q, 3.0)
    return max(0.0, min((float(r.distance) for r in pairs if not isinstance(r, FixedPair)),
                        default=np.inf))


def _slack(chk, configs) -> np.ndarray:
    """Drake's nearest distance minus the far field's bound, per configuration."""
    field = FarField(chk.sweep)
    bounds = field.lower_bounds(np.array(configs), chk.scene.present_bricks(), np.inf)
    return np.array([_nearest(chk, q) for q in configs]) - bounds


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("holding", [False, True])
def test_bound_never_exceeds_drake_distance(cell, holding, rng):
    """Random configurations (many in collision) and configurations near home: the bound ≤
    Drake's distance of every pair (cylinder distances certified: within CERT_TOL below the
    true one), and within 10 mm of it somewhere (a bound 10 mm larger fails)."""
    chk = _half_built(cell, holding)
    home = chk.scene.cell.robot.q_home
    configs = ([random_q(chk, rng) for _ in range(60)]
               + list(home + rng.uniform(-0.4, 0.4, (60, 6))))
    slack = _slack(chk, configs)
    assert slack.min() >= -CERT_TOL - 1e-9, slack.min()
    assert (slack < 0.01).sum() >= 5, np.sort(slack)[:5]


@pytest.mark.parametrize("cell", CELLS)
def test_bound_below_drake_distance_along_a_planned_cycle(cell):
    """The same on the samples of a planned brick cycle of the shipped wall (transit above
    the wall, the descent next to the placed bricks, the scan passes)."""
    brick, as_built, task = planned_cycle(cell)
    chk = checker(cell)
    chk.scene.set_as_built(as_built)
    chk.scene.set_holding(brick.size)
    path = np.vstack([m.path_q for m in task.motions()])
    slack = _slack(chk, path[:: max(1, len(path) // 120)])
    assert slack.min() >= -CERT_TOL - 1e-9, slack.min()


def test_slab_bound_is_the_distance_of_boxes_face_to_face():
    """Two unit cubes 0.5 m apart along x: the slab bound along x is 0.5 m, along a tilted
    direction less (a lower bound for every direction), and the segment direction is x."""
    from pydrake.geometry import Box, Cylinder

    t = np.array([shape_terms(Box(1, 1, 1)), shape_terms(Box(1, 1, 1))])
    R = np.broadcast_to(np.eye(3), (2, 3, 3))
    c = np.array([[0.0, 0, 0], [1.5, 0, 0]])
    x = np.array([1.0, 0, 0])
    tilted = np.array([1.0, 0.2, 0]) / np.hypot(1.0, 0.2)
    assert slab_bounds(t[0], R[0], c[0], t[1], R[1], c[1], x) == pytest.approx(0.5, abs=1e-12)
    assert slab_bounds(t[0], R[0], c[0], t[1], R[1], c[1], tilted) < 0.5
    n = segment_directions(c[0], np.array([0.5, 0, 0]), c[1], np.array([0, 0.5, 0]))
    np.testing.assert_allclose(n, x, atol=1e-12)
    # a cylinder of radius 0.1 and length 1 along z, 0.3 m beside the cube's face
    tc = shape_terms(Cylinder(0.1, 1.0))
    d = slab_bounds(t[0], R[0], c[0], tc, np.eye(3), np.array([0.9, 0, 0]), x)
    assert d == pytest.approx(0.3, abs=1e-12)


@pytest.mark.parametrize("cell", CELLS)
def test_closed_form_carrier_poses_match_the_plant(cell, rng):
    chk = checker(cell)
    chain: ArmChain = chk.scene.chain
    Q = np.array([random_q(chk, rng) for _ in range(20)])
    ref = []
    for q in Q:
        chk.scene.set_q(q)
        ref.append(chk.sweep.carrier_poses())
    got = chain.carrier_poses(Q, chain.base_pose(chk.scene.plant_context))
    np.testing.assert_allclose(got, np.array(ref), atol=1e-12)


def _motions(cell):
    """A transit far from everything and back to above the pickup, and the straight descent
    onto the pickup brick (near obstacles)."""
    from drake_masonry.kinematics.line_ik import line_ik

    chk, arm, q_home, q_pre, X_BF = _home_and_grasp(cell)
    far_q = q_home + np.array([1.2, -0.3, 0.4, 0.5, -0.6, 0.7])
    return chk, [(np.vstack([q_home, far_q, q_pre]), 0.005),
                 (line_ik(arm, arm.fk(q_pre), X_BF, q_pre), 0.0005)]


@pytest.mark.parametrize("cell", CELLS)
def test_far_field_same_results_fewer_queries(cell):
    """The same samples and results with and without the far field, with fewer queries
    (on the IRB 4600 most samples are certified: test_angles); a move through the platform
    is still rejected."""
    chk, motions = _motions(cell)
    plain, _ = _motions(cell)
    plain.far_field = False
    assert chk.far_field  # on by default
    chk.FAR_FAILS = 10**6  # the far field itself, without backing off (next test)
    for c in (chk, plain):
        c.scene.set_holding(None)
    for path, req in motions:
        n0, m0 = chk.n_queries, plain.n_queries
        a, b = chk.check_polyline(path, req), plain.check_polyline(path, req)
        assert a == b
        assert chk.n_queries - n0 <= plain.n_queries - m0
    assert chk.n_queries + chk.n_far == plain.n_queries  # every sample: a query or certified
    assert chk.n_queries < plain.n_queries - 10, (chk.n_queries, plain.n_queries)
    _, arm, q_home, q_pre, X_BF = _home_and_grasp(cell)
    from pydrake.math import RigidTransform

    below = arm.ik_all(RigidTransform(X_BF.rotation(), X_BF.translation() - [0, 0, 0.15]),
                       q_ref=q_pre)
    res = chk.check_polyline(np.vstack([q_home, q_pre, below[0].q]), 0.005)
    assert not res.ok and res.min_clearance < 0.005


def test_an_unsound_far_field_changes_results(monkeypatch):
    """Along the motions of a planned brick cycle, a bound 40 mm too large lets the check
    skip queries that find pairs: some result differs from the plain check's (so the
    comparison above can fail), while the sound bound gives the plain results. (A bound only
    10 mm too large fails test_bound_never_exceeds_drake_distance; on this cycle the samples
    jump past that band.)"""
    from drake_masonry.planner.planner import Planner

    wall, c = shipped("nonstandard_28", "ur10e_cell")
    brick = wall.in_build_order()[14]
    as_built = AsBuiltWall.from_design(wall, before_order=brick.order)
    task = Planner(wall, c).plan_brick(brick, as_built, c.robot.q_home,
                                       c.pickup_pose(brick.size[2]), brick.X_WOdesign)
    checkers = [checker("ur10e_cell") for _ in range(3)]
    checkers[2].far_field = False
    for chk in checkers:
        chk.scene.set_as_built(as_built)
        chk.scene.set_holding(brick.size)
    sound = FarField.lower_bounds
    runs = []
    for k, chk in enumerate(checkers):
        if k == 1:
            monkeypatch.setattr(FarField, "lower_bounds",
                                lambda self, *a, **kw: sound(self, *a, **kw) + 0.04)
        runs.append([chk.check_polyline(m.path_q, m.check.required) for m in task.motions()
                     if len(m.path_q) > 1])
    assert runs[0] == runs[2]
    assert runs[1] != runs[2]


@pytest.mark.parametrize("cell", CELLS)
def test_compiled_batch_certifies_only_free_configurations(cell, rng, monkeypatch):
    """The compiled batch (freebatch) on random configurations and configurations near home:
    every configuration it certifies keeps more than the clearance in Drake's query (every
    pair, the fixed ones included); it certifies every configuration the numpy bound does
    (its bounding balls can only add) and both verdicts occur. Run at a clearance 10 mm
    smaller — what a bound 10 mm too large amounts to — it certifies a configuration that
    Drake finds within the clearance, so the first assertion can fail."""
    chk = _half_built(cell, holding=True)
    field = FarField(chk.sweep)
    monkeypatch.setattr(FarField, "JIT_BATCH", 1)
    home = chk.scene.cell.robot.q_home
    Q = np.array([random_q(chk, rng) for _ in range(150)]
                 + list(home + rng.uniform(-0.5, 0.5, (150, 6))))
    bricks = chk.scene.present_bricks()
    clearance = 0.015  # below the UR10e's fixed pairs (20 mm)
    free = field.certified_free(Q, bricks, clearance)
    nearest = np.array([min([_nearest(chk, q)] + [p.distance for p in chk.scene.fixed_pairs])
                        for q in Q])
    assert 0 < free.sum() < len(Q), free.sum()
    assert (nearest[free] > clearance - CERT_TOL).all(), nearest[free].min()
    assert (free | ~(field.lower_bounds(Q, bricks, np.inf) > clearance)).all()
    # and every one the bound with the per-angle tables of one-joint pairs does
    assert (free | ~(field.lower_bounds(Q, bricks, clearance) > clearance)).all()
    loose = field.certified_free(Q, bricks, clearance - 0.01)
    assert (nearest[loose] <= clearance).any()


@pytest.mark.parametrize("cell", CELLS)
def test_far_field_backs_off_after_failing_and_keeps_the_results(cell):
    """After FAR_FAILS attempts in a row that certify nothing, the far field skips attempts
    (exponentially more): the same samples and results as without it, never more queries."""
    chk, motions = _motions(cell)
    eager, _ = _motions(cell)
    plain, _ = _motions(cell)
    chk.FAR_FAILS, eager.FAR_FAILS, plain.far_field = 0, 10**6, False
    for c in (chk, eager, plain):
        c.scene.set_holding(None)
    for path, req in motions * 3:
        results = [c.check_polyline(path, req) for c in (chk, eager, plain)]
        assert results[0] == results[1] == results[2]
    for c in (chk, eager):
        assert c.n_queries + c.n_far == plain.n_queries
    assert chk.n_queries <= plain.n_queries


def test_geometry_kept_per_held_size_stays_that_size(rng):
    """The far field keeps the robot's geometry per held size (and track position): bounds
    taken while the gripper changes between two brick sizes and empty equal a fresh far
    field's at each state, and the held brick's box is the size held at each state (a stale
    size would show)."""
    chk = _half_built("ur10e_cell", holding=True)
    kept = FarField(chk.sweep)
    home = chk.scene.cell.robot.q_home
    Q = home + rng.uniform(-0.3, 0.3, (40, 6))
    small, large = (0.2, 0.1, 0.05), (0.4, 0.2, 0.1)
    seen = {}
    for size in (small, None, large, small, large, None):
        chk.scene.set_holding(size)
        bricks = chk.scene.present_bricks()
        np.testing.assert_array_equal(kept.lower_bounds(Q, bricks, np.inf),
                                      FarField(chk.sweep).lower_bounds(Q, bricks, np.inf))
        if size is not None:
            terms = kept._geometry_now()[1]
            np.testing.assert_allclose(terms[kept.held[0], :3], np.array(size) / 2, atol=1e-12)
            seen[size] = terms
    assert len(kept._geometry) == 3
    assert seen[small] is kept._geometry[(small, chk.scene.s_track)][1]  # computed once
