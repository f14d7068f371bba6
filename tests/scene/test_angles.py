"""Tests of drake_masonry.scene.angles: per-angle lower bounds of the robot pairs that one joint
moves apart never exceed the certified distance, reach the query range where the pair keeps
clear of it, and let the far field certify samples on the IRB 4600 (whose upper arm beside the
base cylinder kept it from certifying any). Units: metres, radians (mm in comments)."""

import math

import numpy as np
import pytest
from test_farfield import _motions

from drake_masonry.scene.angles import MIN_WIDTH, angle_table
from drake_masonry.scene.bound import SweepBound
from drake_masonry.scene.diagram import Scene
from drake_masonry.scene.farfield import TOL, FarField
from drake_masonry.spec.cell import shipped_irb4600_cell

FAR = 0.05  # [m] the checker's query range


def test_table_bounds_a_known_function_and_reaches_beyond_where_it_can():
    # f = 60 mm + 20 mm cos θ (rate ≤ 20 mm/rad): above 50 mm except near θ = ±π
    f = lambda t: 0.06 + 0.02 * math.cos(t)  # noqa: E731
    table = angle_table(f, 0.02, FAR, joint=2)
    theta = np.linspace(-3 * math.pi, 3 * math.pi, 6001)  # any angle, taken modulo 2π
    true = 0.06 + 0.02 * np.cos(theta)
    assert (table.at(theta) <= true + 1e-15).all()
    assert table.edges[0] == -math.pi and table.edges[-1] == math.pi
    assert (np.diff(table.edges) >= MIN_WIDTH - 1e-15).all()
    # above the range wherever f keeps 1 mm above it, and below it where f is
    clear = true > FAR + 0.001
    assert (table.at(theta[clear]) >= FAR).all()
    assert (table.at(theta[true <= FAR]) < FAR).all()
    # refined only where that helps: far fewer cells than the finest grid
    assert len(table.lower) < 200


@pytest.fixture(scope="module")
def irb():
    return Scene(shipped_irb4600_cell(), None)


def _upper_arm_and_base(scene):
    """(id_A, id_B, joint, least) of the IRB 4600's link_2 and base cylinder."""
    bounds = scene.angle_bounds
    (pair,) = [v for v in bounds._pairs.values()
               if {scene.geometry_name(v[0]), scene.geometry_name(v[1])}
               == {"base_link", "link_2"}]
    return pair


def test_irb4600_upper_arm_table_is_below_the_certified_distance(irb):
    a, b, j, least = _upper_arm_and_base(irb)
    assert j == 1 and least < 0.0  # they collide at some angle beyond the joint's limits
    table = irb.angle_bounds.table(a, b, FAR + TOL)
    theta = np.linspace(-math.pi, math.pi, 1441)
    true = []
    for t in theta:
        q = np.zeros(6)
        q[j] = t
        qo = irb.query_object(q)
        true.append(qo.ComputeSignedDistancePairClosestPoints(a, b).distance)
    bound = table.at(theta)
    assert (bound <= np.array(true)).all()
    assert true[720] == pytest.approx(0.125, abs=1e-9)
    # upright (joint 2 at 0) the pair is 125 mm apart and the table says more than 50 mm
    # over most of the joint's range
    assert table.at(np.array([0.0]))[0] > FAR + TOL
    assert (bound > FAR + TOL).mean() > 0.5


def test_far_field_certifies_home_on_the_irb4600(irb):
    """At home, nothing within the query range but the fixed wrist pair: the far field's
    bound now says so (without the table, the upper arm's ball and slab bound was −0.16 m)."""
    field = FarField(SweepBound(irb))
    q = np.asarray(irb.cell.robot.q_home, float)[None]
    bricks = irb.present_bricks()
    assert field.lower_bounds(q, bricks, FAR + TOL)[0] > FAR + TOL
    assert field.lower_bounds(q, bricks, np.inf)[0] < 0.0  # the bounds without the table


def test_the_far_field_now_takes_most_samples_of_an_irb4600_transit():
    """The transit and descent of test_farfield on the IRB 4600: the same results as the
    plain check, 125 samples, 8 of them queried."""
    chk, motions = _motions("irb4600_cell")
    plain, _ = _motions("irb4600_cell")
    plain.far_field = False
    chk.FAR_FAILS = 10**6
    for c in (chk, plain):
        c.scene.set_holding(None)
    for path, req in motions:
        assert chk.check_polyline(path, req) == plain.check_polyline(path, req)
    assert chk.n_queries + chk.n_far == plain.n_queries == 125
    assert chk.n_queries == 8


def test_far_field_bound_stays_below_the_upper_arm_distance(irb):
    """Joint 2 swept over every angle from home: the far field's bound never exceeds the
    upper arm's certified distance to the base, it exceeds the range at a quarter of the
    angles, and there SceneGraph's query finds no pair (a table read at another joint's
    angle would certify some angle at which the two are within range)."""
    a, b, j, _ = _upper_arm_and_base(irb)
    field = FarField(SweepBound(irb))
    Q = np.repeat(np.asarray(irb.cell.robot.q_home, float)[None], 2001, axis=0)
    Q[:, j] = np.linspace(-math.pi, math.pi, len(Q))
    true = []
    for q in Q:
        qo = irb.query_object(q)
        true.append(qo.ComputeSignedDistancePairClosestPoints(a, b).distance)
    bound = field.lower_bounds(Q, irb.present_bricks(), FAR + TOL)
    assert (bound <= np.array(true)).all(), (bound - np.array(true)).max()
    certified = bound > FAR + TOL
    assert certified.mean() > 0.2
    # where it certifies, SceneGraph finds nothing within range but the fixed pairs
    fixed = len(irb.fixed_within(FAR))
    assert all(len(irb.distance_pairs(q, FAR)[1]) == fixed for q in Q[certified])
    assert any(len(irb.distance_pairs(q, FAR)[1]) > fixed for q in Q[~certified])
