"""Robot pairs that only one joint moves apart (scene/chain.py): reported at a certified
lower bound of their distance over that joint's angle, filtered out of SceneGraph's
queries, and only where no check of the cell can require more. Units: metres (mm in
comments)."""

import math

import numpy as np
import pytest

from drake_masonry.scene.chain import least_distance
from drake_masonry.scene.diagram import Scene
from drake_masonry.scene.exact import certify
from drake_masonry.spec.cell import shipped_irb4600_cell, shipped_ur10e_cell


def _names(scene, p):
    return scene.geometry_name(p.id_A), scene.geometry_name(p.id_B)


@pytest.fixture(scope="module")
def irb():
    return Scene(shipped_irb4600_cell(), None)


def test_least_distance_bounds_a_known_minimum():
    # f = 30 mm + 10 mm cos 3θ (rate ≤ 30 mm/rad): minimum 20 mm at θ = ±π/3, π
    f = lambda t: 0.03 + 0.01 * math.cos(3.0 * t)  # noqa: E731
    d = least_distance(f, 0.03, tol=1e-5)
    assert 0.02 - 2e-5 <= d <= 0.02
    # beyond the cut-off the intervals are not refined: still a lower bound, looser
    assert least_distance(f, 0.03, beyond=0.0) <= d


def test_the_irb4600_wrist_pair_is_reported_at_its_least_distance(irb, rng):
    (p,) = [p for p in irb.fixed_pairs if p.joint is not None]
    assert _names(irb, p) == ("link_5", "gripper_housing") and p.joint == 5
    # never above the certified distance at any angle of joint 6 (other joints random)
    ds = []
    for t in np.linspace(-math.pi, math.pi, 721):
        q = rng.uniform(-1.5, 1.5, 6)
        q[5] = t
        qo = irb.query_object(q)
        ds.append(certify(qo, qo.ComputeSignedDistancePairClosestPoints(p.id_A, p.id_B))
                  .distance)
    assert min(ds) >= p.distance
    assert min(ds) - p.distance < 3.5e-4  # and tight: within 0.35 mm of the least sampled
    assert p.distance == pytest.approx(0.01979, abs=5e-5)
    # filtered out of SceneGraph's queries, reported by the scene's
    qo, pairs = irb.distance_pairs(irb.cell.robot.q_home, 0.05)
    raw = {frozenset((r.id_A, r.id_B)) for r in qo.ComputeSignedDistancePairwiseClosestPoints(0.05)}
    assert frozenset((p.id_A, p.id_B)) not in raw
    assert p in pairs


def test_no_budget_for_a_bounded_pair(irb):
    from drake_masonry.scene.bound import SweepBound

    (p,) = [p for p in irb.fixed_pairs if p.joint is not None]
    sweep = SweepBound(irb)
    assert sweep.pair_key(p.id_A, p.id_B) is None
    assert irb.chain.pair_range(p.id_A, p.id_B)[1] - irb.chain.pair_range(p.id_A, p.id_B)[0] == 1


def test_a_pair_that_a_check_could_require_more_of_stays_in_scenegraph():
    # a cell requiring 20 mm of clearance: the 18.25 mm bound could fail checks the pair
    # passes, so the pair is computed at every query as before
    cell = shipped_irb4600_cell()
    strict = cell.model_copy(update={"motion": cell.motion.model_copy(
        update={"clearance_margin": 0.02})})
    scene = Scene(strict, None)
    assert not [p for p in scene.fixed_pairs if p.joint is not None]
    qo = scene.query_object(scene.cell.robot.q_home)
    names = {(scene.geometry_name(r.id_A), scene.geometry_name(r.id_B))
             for r in qo.ComputeSignedDistancePairwiseClosestPoints(0.05)}
    assert ("link_5", "gripper_housing") in names


def test_ur10e_bounded_pairs():
    scene = Scene(shipped_ur10e_cell(), None)
    got = sorted((_names(scene, p), p.joint, round(p.distance * 1e3, 2))
                 for p in scene.fixed_pairs if p.joint is not None)
    assert [(n, j) for n, j, _ in got] == [(("base_link", "link_2"), 1),
                                           (("link_3", "link_5"), 4)]
    assert [d for _, _, d in got] == pytest.approx([20.90, 29.59], abs=0.35)
