"""Tests of drake_masonry.scene.broadphase: the level bounds from box gaps never exceed Drake's
distance of a pair they bound, and the advancement that uses them keeps its verdicts and its
guarantee with fewer queries. Frames: W world. Units: metres, radians."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CELLS, shipped
from test_sweep import _home_and_grasp, checker, planned_cycle, random_q

from drake_masonry.scene.exact import CERT_TOL
from drake_masonry.scene.broadphase import GapBound, box_gaps
from drake_masonry.state import AsBuiltWall


def _bounded_distances(chk, q) -> np.ndarray:
    """``(6,)`` [m]: per level ``k`` of the distal geometry, the smallest distance
    ``max(d, 0)`` (Drake, range 3 m) of the pairs the level bound covers — a moving robot
    geometry against a static geometry or a brick whose distance turns with joint 1
    (``lo = 0``); inf for a level without such a pair."""
    scene, chain = chk.scene, chk.scene.chain
    _, pairs = scene.distance_pairs(q, 3.0)
    out = np.full(6, np.inf)
    for r in pairs:
        lo, hi, dist = chain.pair_range(r.id_A, r.id_B)
        other = r.id_B if dist == r.id_A else r.id_A
        if lo == 0 < hi and chain.level.get(other, 0) == 0:
            k = chain.level[dist]
            out[k - 1] = min(out[k - 1], max(float(r.distance), 0.0))
    return out


def _bounds_at(chk, gap: GapBound, q) -> np.ndarray:
    chk.scene.set_q(q)
    return gap.bounds(chk.sweep.carrier_poses()[None], chk.scene.present_bricks())[0]


def _slack(chk, configs) -> np.ndarray:
    """``(n, 6)`` [m]: Drake's distance minus the bound, per configuration and level."""
    gap = GapBound(chk.sweep)
    return np.array([_bounded_distances(chk, q) - _bounds_at(chk, gap, q) for q in configs])


def _half_built(cell: str, holding: bool):
    chk = checker(cell)
    chk.gap_bound = True
    wall, c = shipped("nonstandard_28", cell)
    chk.scene.set_as_built(AsBuiltWall.from_design(wall, before_order=14),
                           None if holding else _pickup(wall, c))
    chk.scene.set_holding(wall.bricks[0].size if holding else None)
    return chk


def _pickup(wall, c):
    from drake_masonry.state import PlacedBrick

    return PlacedBrick(wall.bricks[0].id, c.pickup_pose(wall.bricks[0].size[2]),
                       wall.bricks[0].size)


def test_box_gaps_are_the_distance_of_boxes():
    A = np.array([[[0.0, 0, 0], [1, 1, 1]]])
    B = np.array([[[2.0, 0, 0], [3, 1, 1]], [[2.0, 3, 0], [3, 4, 1]], [[0.5, 0.5, 0.5],
                                                                      [2, 2, 2]]])
    np.testing.assert_allclose(box_gaps(A, B), [[1.0, np.hypot(1.0, 2.0), 0.0]], atol=1e-12)


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("holding", [False, True])
def test_level_bounds_never_exceed_drake_distance(cell, holding, rng):
    """On random configurations (some in collision) and a half-built wall: every level bound
    ≤ Drake's distance of every pair it covers, and close to it somewhere (a bound 10 mm too
    large fails, so this test can fail)."""
    chk = _half_built(cell, holding)
    configs = [random_q(chk, rng) for _ in range(60)]
    slack = _slack(chk, configs)
    finite = np.isfinite(slack)
    assert finite[:, 1:].all(axis=0).any()  # the levels are compared, not skipped
    # the query's cylinder distances are certified lower bounds, within CERT_TOL below the
    # true distance, which the box gaps never exceed
    assert slack[finite].min() >= -CERT_TOL - 1e-9, slack[finite].min()
    assert slack[finite].min() < 0.01, slack[finite].min()
    assert (slack[finite] - 0.011 < 0).any()  # a bound 11 mm larger would fail the first test


@pytest.mark.parametrize("cell", CELLS)
def test_level_bounds_below_drake_distance_along_a_planned_cycle(cell):
    """The same on the samples of a planned brick cycle of the shipped wall (the transit
    above the wall, the descent next to the placed bricks)."""
    brick, as_built, task = planned_cycle(cell)
    path = np.vstack([m.path_q for m in task.motions()])
    chk = checker(cell)
    chk.scene.set_as_built(as_built, _pickup(*shipped("nonstandard_28", cell)))
    slack = _slack(chk, path[:: max(1, len(path) // 80)])
    finite = np.isfinite(slack)
    assert slack[finite].min() >= -CERT_TOL - 1e-9, slack[finite].min()  # certified distances


@pytest.mark.parametrize("cell", CELLS)
def test_gap_bound_same_verdicts_fewer_queries_and_collisions_found(cell):
    """Transit from home to above the pickup and the descent: the same verdict as without the
    bound, fewer queries on the transit, the clearances within ``step`` (samples of one
    function); a move through the platform is still rejected."""
    chk, arm, q_home, q_pre, X_BF = _home_and_grasp(cell)
    chk.gap_bound = True
    chk.scene.set_holding(None)
    plain = checker(cell)
    assert not plain.gap_bound  # off by default
    far_q = q_home + np.array([1.2, -0.3, 0.4, 0.5, -0.6, 0.7])
    for path, req, fewer in ((np.vstack([q_home, far_q, q_pre]), 0.005, True),
                             (np.vstack([q_home, q_pre]), 0.005, False)):
        a, b = chk.check_polyline(path, req), plain.check_polyline(path, req)
        assert a.ok == b.ok
        assert abs(a.min_clearance - b.min_clearance) <= chk.step + 1e-12
        assert a.n_samples <= b.n_samples, (a.n_samples, b.n_samples)
        if fewer:
            assert a.n_samples < 0.8 * b.n_samples, (a.n_samples, b.n_samples)
    from pydrake.math import RigidTransform

    below = arm.ik_all(RigidTransform(X_BF.rotation(), X_BF.translation() - [0, 0, 0.15]),
                       q_ref=q_pre)
    res = chk.check_polyline(np.vstack([q_home, q_pre, below[0].q]), 0.005)
    assert not res.ok and res.min_clearance < 0.005


@pytest.mark.parametrize("cell", CELLS)
def test_guarantee_holds_with_the_gap_bound(cell):
    """Dense ground truth along a transit that passes the placed bricks and ends above the
    pickup brick: the densely sampled minimum clearance ≥ min(required, reported minimum) −
    step."""
    chk = _half_built(cell, holding=False)
    wall, c = shipped("nonstandard_28", cell)
    _, arm, q_home, q_pre, _ = _home_and_grasp(cell)
    far_q = q_home + np.array([1.2, -0.3, 0.4, 0.5, -0.6, 0.7])
    path = np.vstack([q_home, far_q, q_pre])
    req = 0.03
    res = chk.check_polyline(path, req, stop_at_violation=False)
    s = np.linspace(0.0, 2.0, 1500)
    k = np.minimum(s.astype(int), 1)
    dense = path[k] + (s - k)[:, None] * (path[k + 1] - path[k])
    truth = min(chk.scene.clearance(q, 3.0).distance for q in dense)
    assert not res.ok  # the descent comes within ``req`` of the pickup brick
    assert truth >= min(req, res.min_clearance) - chk.step - 1e-9


@pytest.mark.parametrize("cell", CELLS)
def test_certified_free_configurations_are_free(cell, rng):
    """A configuration certified free by box gaps keeps more than ``required`` from the static
    geometry and the bricks in Drake's query; random configurations give both verdicts."""
    chk = _half_built(cell, holding=True)
    gap = GapBound(chk.sweep)
    configs = [random_q(chk, rng) for _ in range(80)]
    X_WC = []
    for q in configs:
        chk.scene.set_q(q)
        X_WC.append(chk.sweep.carrier_poses())
    required = 0.005
    free = gap.certified_free(np.array(X_WC), chk.scene.present_bricks(), required)
    assert 0 < free.sum() < len(free), free.sum()
    for q in np.array(configs)[free]:
        assert _bounded_distances(chk, q).min() > required
