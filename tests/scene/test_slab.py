"""Tests of drake_masonry.scene.slab: the chord deviation of joint-linear segments, the
separating-slab advancement of pairs with a fixed geometry and the chord travel bound of the
pairs beyond the query range, checked against dense sampling with Drake's distances.
Frames: W world. Units: metres, radians."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CELLS
from test_sweep import checker, planned_cycle, random_q, robot_points_by_level

from drake_masonry.scene.exact import certify
from drake_masonry.scene.polyline import Polyline
from drake_masonry.scene.slab import SlabAdvance


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("holding", [False, True])
def test_points_stay_within_dev_of_their_chords(cell, holding, rng):
    """On joint-linear segments of several lengths every box corner and cylinder rim point
    stays within ``inc_dev = 3/8 Σ|Δq| Σ|Δq| r`` of the chord between its end positions."""
    chk = checker(cell)
    scene = chk.scene
    scene.set_holding(scene.brick_sizes[0] if holding else None)
    ratios = []
    for trial in range(9):
        q_a = random_q(chk, rng)
        dq = rng.normal(size=6) * [0.01, 0.05, 0.3][trial % 3]
        line = Polyline(np.vstack([q_a, q_a + dq]), chk.static_radii())
        s = np.linspace(0.0, 1.0, 41)
        P = [robot_points_by_level(chk, q_a + si * dq, by_geometry=True) for si in s]
        worst = 0.0
        for g in P[0]:
            chord = P[0][g][None] + s[:, None, None] * (P[-1][g] - P[0][g])[None]
            path = np.array([p[g] for p in P])
            worst = max(worst, float(np.linalg.norm(path - chord, axis=2).max()))
        assert worst <= line.inc_dev[0] + 1e-12, (trial, worst, line.inc_dev[0])
        ratios.append(worst / line.inc_dev[0])
    assert max(ratios) > 1e-3  # the bound is not vacuous on these segments


def _place(cell: str = "ur10e_cell"):
    """A checker set up as during the planned brick's ``place`` line (holding it, beside and
    above placed bricks) and that line."""
    brick, as_built, task = planned_cycle(cell)
    place = next(m for m in task.motions() if m.label == "place")
    chk = checker(cell)
    chk.scene.set_as_built(as_built)
    chk.scene.set_holding(brick.size)
    return chk, place.path_q, place.check.required


def _fixed_pairs(chk, q):
    """``(QueryObject, pairs of a moving robot geometry and a fixed one within 50 mm)`` at
    ``q``, grouped by moving geometry."""
    qo, pairs = chk.scene.distance_pairs(q, 0.05)
    groups = {}
    for r in pairs:
        key = chk.sweep.pair_key(r.id_A, r.id_B) if hasattr(r, "p_ACa") else None
        if key is not None and key[0] == 0:
            groups.setdefault(key, []).append(r)
    return qo, groups


def _distance(chk, r, q) -> float:
    """The certified distance of the pair ``r`` at ``q`` [m]."""
    qo = chk.scene.query_object(q)
    return certify(qo, qo.ComputeSignedDistancePairClosestPoints(r.id_A, r.id_B)).distance


@pytest.mark.parametrize("required", [0.0005, 0.005])
def test_slab_advance_keeps_each_pair_and_is_tight(required):
    """Along the place line, from several samples, every pair of the held brick (or tool)
    and a fixed brick keeps ``min(d − step, required)`` at 12 points per part up to where
    the slab advance stops — and, where it stops before the end, the next part takes some
    pair below that plus 0.3 mm (the slab is close to the truth, not just safe)."""
    chk, path, _ = _place()
    line = Polyline(path, chk.static_radii())
    slab = SlabAdvance(chk.sweep, line, chk.step)
    advanced, tight = 0, 0
    for k in range(len(line.seg)):
        for f in (0.0, 0.4):
            t = (k, f)
            qo, groups = _fixed_pairs(chk, line.at(t))
            for pairs in groups.values():
                t1 = slab.advance(t, pairs, qo, required)
                thr = [min(r.distance - chk.step, required) for r in pairs]
                u0, u1 = slab._part(t), slab._part(t1) if t1 != line.end else len(slab.dev)
                for u in range(u0, u1):
                    for a in np.linspace(0.0, 1.0, 12):
                        kk, ff = divmod(u + a, slab.m)
                        pos = (int(kk), ff / slab.m) if kk < len(line.seg) else line.end
                        if pos < t:
                            continue
                        q = line.at(pos)
                        for r, lo in zip(pairs, thr, strict=True):
                            assert _distance(chk, r, q) >= lo - 1e-9, (t, pos, lo)
                advanced += t1 > t
                if t1 < line.end and t1 > t:
                    q_next = line.at(slab._position(min(slab._part(t1) + 1, len(slab.dev))))
                    tight += any(_distance(chk, r, q_next) < lo + 3e-4
                                 for r, lo in zip(pairs, thr, strict=True))
    assert advanced >= 5
    if required == 0.005:
        assert tight >= 1  # the brick below stops the slab where it comes within 5 mm


def test_far_advance_bounds_every_point_travel():
    """From several positions on the place line the chord travel bound's advance keeps every
    robot point (box corners, cylinder rims; dense samples) within the budget of where it
    was, and advances."""
    chk, path, _ = _place()
    line = Polyline(path, chk.static_radii())
    slab = SlabAdvance(chk.sweep, line, chk.step)
    for t in [(0, 0.0), (2, 0.3), (5, 0.7)]:
        for budget in (0.01, 0.045):
            t1 = slab.far_advance(t, budget)
            assert t1 > t
            P0 = robot_points_by_level(chk, line.at(t), by_geometry=True)
            k0, f0 = t
            k1, f1 = t1
            for k in range(k0, k1 + 1):
                for f in np.linspace(f0 if k == k0 else 0.0, f1 if k == k1 else 1.0, 15):
                    P = robot_points_by_level(chk, line.at((k, f)), by_geometry=True)
                    for g in P0:
                        assert np.linalg.norm(P[g] - P0[g], axis=1).max() <= budget + 1e-12


def test_slab_checks_keep_the_verdicts_with_fewer_queries_and_find_collisions():
    """The planned cycle's motions: with the slabs the same verdicts as without, far fewer
    queries on the place line, and a place line lowered 10 mm into the course below is
    rejected by both."""
    brick, as_built, task = planned_cycle("ur10e_cell")
    checkers = [checker("ur10e_cell") for _ in range(2)]
    checkers[1].slab = False
    for chk in checkers:
        chk.scene.set_as_built(as_built)
        chk.scene.set_holding(brick.size)
    place = next(m for m in task.motions() if m.label == "place")
    a, b = (chk.check_polyline(place.path_q, place.check.required) for chk in checkers)
    assert a.ok and b.ok
    assert abs(a.min_clearance - b.min_clearance) <= checkers[0].step
    assert checkers[0].n_queries * 3 <= checkers[1].n_queries, [c.n_queries for c in checkers]
    # lower the whole line by 10 mm (a brick pressed into the one below)
    arm = checkers[0].arm
    from drake_masonry.kinematics.line_ik import line_ik
    from pydrake.math import RigidTransform

    X0, X1 = arm.fk(place.path_q[0]), arm.fk(place.path_q[-1])
    down = RigidTransform(X1.rotation(), X1.translation() - [0, 0, 0.01])
    bad = line_ik(arm, X0, down, place.path_q[0])
    for chk in checkers:
        res = chk.check_polyline(bad, place.check.required)
        assert not res.ok and res.min_clearance < place.check.required
