"""Certified lower bounds on the distance of a robot pair that one joint alone moves apart, per
interval of that joint's angle (the far field's bound for such pairs,
:mod:`drake_masonry.scene.farfield`).

Frames: W world. Units: metres, radians.

A pair of :meth:`ArmChain.one_joint_pairs <drake_masonry.scene.chain.ArmChain.one_joint_pairs>`
has a distance ``f(θ)`` of the angle ``θ`` of its joint ``j`` alone, with rate at most the
distal geometry's largest distance ``ρ`` from that joint's axis (:meth:`ArmChain.turn_radius
<drake_masonry.scene.chain.ArmChain.turn_radius>`). On an interval ``[a, b]`` with certified
values ``f_a ≤ f(a)``, ``f_b ≤ f(b)`` (:func:`~drake_masonry.scene.exact.certify`: never above
the true distance) the function stays above both cones ``f_a − ρ (θ − a)`` and ``f_b − ρ (b −
θ)``, so above ``(f_a + f_b − ρ (b − a)) / 2`` (:func:`~drake_masonry.scene.chain.least_distance`
takes the smallest of these over the circle). :func:`angle_table` keeps them per interval:
starting from ``n`` intervals of ``[−π, π]`` it halves every interval whose bound is below
``beyond`` while both ends are at least ``beyond`` (where an end is nearer, no bound of that
interval can reach ``beyond``), down to a width of ``MIN_WIDTH``. The angle is taken modulo
``2π`` (a joint turned by a full turn poses the bodies the same), so the table holds at every
configuration.

Why the far field needs it: its ball and separating-slab bounds are loose for long boxes
beside a base (on the IRB 4600 the upper arm ``link_2`` next to the base cylinder: a bound of
−0.16 m where the pair is 0.074 m apart), and a pair that comes within range at some angle it
never reaches (that pair at joint 2 beyond its limits) keeps :func:`least_distance` below the
query range, so the far field certified no sample in that cell (``docs/safety.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

MIN_WIDTH = 2.0 * math.pi / 4096  # [rad] narrowest interval refined
MAX_CALLS = 4000  # distance evaluations per table at most


@dataclass(frozen=True)
class AngleTable:
    """Lower bounds ``lower[k]`` [m] on a pair's distance while the angle of ``joint`` (wrapped
    to ``[−π, π)``) lies in ``[edges[k], edges[k + 1]]`` [rad] (``edges`` from −π to π)."""

    joint: int
    edges: np.ndarray  # (k + 1,) [rad]
    lower: np.ndarray  # (k,) [m]

    def at(self, q_j: np.ndarray) -> np.ndarray:
        """The bound [m] (n,) at the angles ``q_j`` (n,) [rad] of the joint."""
        theta = np.mod(np.asarray(q_j, float) + math.pi, 2.0 * math.pi) - math.pi
        k = np.searchsorted(self.edges, theta, side="right") - 1
        return self.lower[np.clip(k, 0, len(self.lower) - 1)]


def angle_table(distance_at: Callable[[float], float], rate: float, beyond: float,
                joint: int, n: int = 64) -> AngleTable:
    """The :class:`AngleTable` of a pair of ``joint`` whose certified distance at an angle is
    ``distance_at(θ)`` [m] and whose rate is at most ``rate`` [m/rad], refined where that can
    lift an interval's bound to ``beyond`` [m] (module docstring)."""
    theta = np.linspace(-math.pi, math.pi, n + 1)
    f = [distance_at(float(t)) for t in theta]
    calls, cells = len(f), []
    stack = [(theta[k], theta[k + 1], f[k], f[k + 1]) for k in range(n)]
    while stack:
        a, b, fa, fb = stack.pop()
        bound = 0.5 * (fa + fb - rate * (b - a))
        if (bound >= beyond or min(fa, fb) < beyond or b - a < MIN_WIDTH
                or calls >= MAX_CALLS):
            cells.append((a, b, bound))
            continue
        m = 0.5 * (a + b)
        fm = distance_at(m)
        calls += 1
        stack += [(m, b, fm, fb), (a, m, fa, fm)]
    cells.sort()
    edges = np.array([c[0] for c in cells] + [cells[-1][1]])
    return AngleTable(joint, edges, np.array([c[2] for c in cells]))


class AngleBounds:
    """The one-joint robot pairs a scene still queries (``pairs``: ``(id_A, id_B, joint,
    least [m])``, :func:`~drake_masonry.scene.chain.exclude_fixed_pairs`) of the
    :class:`~drake_masonry.scene.chain.ArmChain` ``chain``, their least distance over every
    angle, and an :class:`AngleTable` per pair on demand (``probe(q, a, b)``: the certified
    distance [m] of the pair at the arm configuration ``q`` [rad],
    :class:`~drake_masonry.scene.chain.PairProbe`). Tables depend on the arm and tool models
    alone: with ``model_key`` (a text naming both) they are built once per process."""

    _TABLES: dict = {}  # (model key, names, joint, beyond) -> AngleTable

    def __init__(self, pairs: list, chain, probe, model_key: str | None = None):
        self._pairs = {frozenset((a, b)): (a, b, j, least) for a, b, j, least in pairs}
        self._chain, self._probe, self._key = chain, probe, model_key
        self._mine: dict = {}  # (pair, beyond) -> AngleTable (no model key)

    def least(self, id_A, id_B) -> float | None:
        """The pair's least distance [m] over every angle, None if it is no such pair."""
        got = self._pairs.get(frozenset((id_A, id_B)))
        return None if got is None else got[3]

    def joint(self, id_A, id_B) -> int | None:
        """The pair's joint, None if it is no such pair."""
        got = self._pairs.get(frozenset((id_A, id_B)))
        return None if got is None else got[2]

    def table(self, id_A, id_B, beyond: float) -> AngleTable:
        """The pair's :class:`AngleTable` refined towards ``beyond`` [m]."""
        a, b, j, _ = self._pairs[frozenset((id_A, id_B))]
        chain = self._chain
        names = tuple(sorted((chain.inspector.GetName(a), chain.inspector.GetName(b))))
        store = self._TABLES if self._key is not None else self._mine
        key = (self._key, names, j, beyond)
        if key not in store:
            distal = b if chain.level[b] > chain.level[a] else a
            store[key] = angle_table(self._probe.along(a, b, j), chain.turn_radius(distal, j),
                                     beyond, j)
        return store[key]
