"""A joint-space polyline, the cumulative sums that bound its sweep, and the advancement along
it with configuration-dependent radii.

Frames: none (joint space). Units: radians; the static increments in metres.

Positions on a polyline are ``t = (segment, fraction)``; the collision check of
:mod:`drake_masonry.scene.sweep` walks along it by these sums.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Polyline:
    """A joint-space polyline ``(k, 6)`` and per-segment increments of the cumulative sums
    that bound its sweep (Python floats: the walks below are scalar).

    A position on it is ``t = (segment, fraction)``; tuples order positions.
    """

    path_q: np.ndarray
    r_static: np.ndarray  # static radii (6,) [m]
    seg: np.ndarray = field(init=False)
    absseg: np.ndarray = field(init=False)
    inc_static: list = field(init=False)  # Σ |Δq_i| r_i per segment [m]
    inc_sig: list = field(init=False)  # σ = Σ_{i≤5} |Δq_i| per segment [rad]
    inc_all: list = field(init=False)  # Σ_i |Δq_i| per segment [rad]
    #: bound on any robot point's distance from the chord of its path per segment [m]:
    #: ``3/8 Σ_i |Δq_i| · Σ_i |Δq_i| r_i`` (:mod:`drake_masonry.scene.slab`)
    inc_dev: np.ndarray = field(init=False)

    def __post_init__(self):
        path = np.asarray(self.path_q, float)
        self.path_q = np.vstack([path, path]) if len(path) == 1 else path
        self.seg = np.diff(self.path_q, axis=0)
        self.absseg = np.abs(self.seg)
        self.inc_static = (self.absseg @ self.r_static).tolist()
        self.inc_sig = self.absseg[:, :5].sum(axis=1).tolist()
        all_ = self.absseg.sum(axis=1)
        self.inc_all = all_.tolist()
        self.inc_dev = 0.375 * all_ * (self.absseg @ self.r_static)

    @property
    def end(self) -> tuple[int, float]:
        return len(self.seg) - 1, 1.0

    def at_end(self, t: tuple[int, float]) -> bool:
        return t[0] == len(self.seg) - 1 and t[1] >= 1.0

    def at(self, t: tuple[int, float]) -> np.ndarray:
        return self.path_q[t[0]] + t[1] * self.seg[t[0]]

    def normalised(self, t: tuple[int, float]) -> tuple[int, float]:
        """The end of a segment (but the last) as the start of the next one."""
        k, fr = t
        return (k + 1, 0.0) if fr >= 1.0 and k < len(self.seg) - 1 else t

    def walk(self, t, budget: float, inc, inc_b=None, cb: float = 0.0, cc: float = 0.0,
             stop=None):
        """The farthest position from ``t`` with the Σ over the way of the per-segment slope
        ``inc[j] + cb inc_b[j] + cc inc_sig[j]`` ≤ ``budget``; with ``stop`` (a position), that
        position or one past it on its segment, or ``stop`` once the walk passes its segment
        (for a caller taking the minimum with ``stop``)."""
        k, fr = t
        last = len(self.seg) if stop is None else stop[0] + 1
        while k < last:
            sl = inc[k] if inc_b is None else inc[k] + cb * inc_b[k] + cc * self.inc_sig[k]
            avail = (1.0 - fr) * sl
            if budget <= avail:
                return k, fr + budget / sl
            budget -= avail
            k, fr = k + 1, 0.0
        return self.end if stop is None else stop

    @staticmethod
    def span(inc, t0, t1) -> float:
        """Σ of the increments ``inc`` from position ``t0`` to ``t1``."""
        (k0, f0), (k1, f1) = t0, t1
        if k0 == k1:
            return (f1 - f0) * inc[k0]
        return (1.0 - f0) * inc[k0] + sum(inc[k0 + 1:k1]) + f1 * inc[k1]


class TightAdvance:
    """The configuration-dependent advancement of one polyline check
    (:meth:`~drake_masonry.scene.sweep.PathChecker.check_polyline`) with the radii of a
    :class:`~drake_masonry.scene.bound.SweepBound` ``sweep``: radii evaluated at a reference
    sample, reused inflated by the travel bound accumulated since, re-evaluated past
    ``refresh`` [m]. ``far`` [m]: the query range. ``gap``: ``(GapBound, present bricks)``
    (:class:`~drake_masonry.scene.broadphase.GapBound`) to give the unreported pairs of a
    robot geometry of level ``k`` and a static geometry or brick the budget ``max(far, L_k) −
    required`` under that level's radii, and the unreported pairs of two moving robot
    geometries ``far − required`` under the radii of joints 2..6 (joint 1 moves neither
    relative to the other); None: ``far − required`` for every unreported pair under the radii
    of the whole robot."""

    def __init__(self, sweep, line: Polyline, step: float, refresh: float, far: float,
                 gap: tuple | None = None):
        self.sweep, self.line, self.step = sweep, line, step
        self.refresh, self.far = refresh, far
        self.gap = gap
        self.cache: dict | None = None  # row key -> (Σ V_i R_i, Σ V_i) per segment
        self.R = self.Rg = None
        self.L = None  # (groups,) [m]: the group bounds at the radii's reference sample
        self.inflate = 0.0  # [m] bound on the travel since the radii's reference sample

    def _increments(self, key):
        """Per-segment increments of ``Σ V_i R_i`` and ``Σ V_i`` over the joints of a pair of
        levels ``key = (lo, hi, slot)`` (the rows of the unreported pairs are computed with
        the radii, :meth:`_refresh`)."""
        if key not in self.cache:
            if key == ("robot",):  # pairs of two moving geometries: joints 2..6
                a = self.line.absseg[:, 1:]
                self.cache[key] = ((a @ self.R[1:]).tolist(), a.sum(axis=1).tolist())
                return self.cache[key]
            lo, hi, s = key
            a = self.line.absseg[:, lo:hi]
            self.cache[key] = ((a @ self.Rg[s, lo:hi]).tolist(), a.sum(axis=1).tolist())
        return self.cache[key]

    def _refresh(self, X_WC) -> None:
        """Evaluate the radii at the current sample (carrier poses ``X_WC`` or None), and with
        ``gap`` the group bounds there and the increments of the rows of the unreported pairs:
        ``("robot",)`` (joints ``1..5``, radii ``R``) and ``("group", j)`` (joints ``0..k−1``
        for the highest level ``k`` of group ``j`` of :attr:`GapBound.GROUPS
        <drake_masonry.scene.broadphase.GapBound.GROUPS>`, its radii ``Rk[j]``)."""
        line = self.line
        self.inflate = 0.0
        if self.gap is None:
            self.R, self.Rg = self.sweep.radii_by_geometry(X_WC)
            self.cache = {None: ((line.absseg @ self.R).tolist(), line.inc_all)}
            return
        bound, bricks = self.gap
        self.R, self.Rg, boxes, slots = self.sweep.radii_by_geometry(X_WC, boxes=True)
        self.L = bound.bounds_of(boxes, slots, bricks, by_group=True)[0].tolist()
        Rk = np.maximum.reduceat(self.Rg[bound.by_group], bound.group_starts, axis=0)
        J = bound.row_joints  # (1 + groups, 6) the joints of each row
        incR = (line.absseg @ (np.vstack([self.R, Rk]) * J).T).T.tolist()
        incS = (line.absseg @ J.T).T.tolist()
        self.cache = {None: ((line.absseg @ self.R).tolist(), line.inc_all)}
        self.cache.update(zip(bound.row_keys, zip(incR, incS, strict=True), strict=True))

    def _far_rows(self, d_required: float) -> list:
        """The budget rows ``(key, budget [m])`` of the pairs not reported at the sample."""
        if self.gap is None:
            return [(None, self.far - d_required)]
        # a point travels at most ``inflate`` since the reference sample: L_j − inflate here
        far = self.far + self.inflate
        return [(("robot",), self.far - d_required)] + [
            (("group", j), max(far, L) - self.inflate - d_required)
            for j, L in enumerate(self.L)]

    @property
    def refresh_due(self) -> bool:
        """Whether the next :meth:`advance` evaluates the radii again (at its sample)."""
        return self.cache is None or self.inflate > self.refresh

    def state(self) -> tuple:
        """The state :meth:`advance` changes (for :meth:`restore`)."""
        return self.cache, self.R, self.Rg, self.L, self.inflate

    def restore(self, state: tuple) -> None:
        """Back to a :meth:`state` (the advancement continues from there)."""
        self.cache, self.R, self.Rg, self.L, self.inflate = state

    def advance(self, t, t_static, combos: dict, d_required: float, X_WC=None,
                slabs: tuple | None = None) -> tuple[int, float]:
        """The next sample from ``t``: the farther of the static advancement ``t_static`` and
        the nearest position where a per-pair budget (``combos``: pair key → distance [m];
        ``d_required``: the required clearance [m]) or a budget of the unreported pairs would
        be exceeded. ``X_WC``: the carrier poses (6, 3, 4) at ``t`` if known (else read from
        the scene). ``slabs``: ``(SlabAdvance, pair key → reported pairs with a fixed
        geometry, QueryObject)``: a row of such pairs that would limit the advance goes as far
        as their separating slabs allow if that is farther
        (:mod:`drake_masonry.scene.slab`)."""
        line = self.line
        if self.refresh_due:
            self._refresh(X_WC)
        # the reported pairs' (small) budgets first: each walk stops at the nearest so far
        rows = [(key, max(self.step, d - d_required)) for key, d in combos.items()]
        rows += self._far_rows(d_required)
        t_tight = line.end
        pending = []  # rows that slabs may take farther than their budget
        for key, budget in rows:
            incR, incS = self._increments(key)
            # Σ_S V_i (R_i + inflation) ≤ budget (1 − σ)
            t_key = line.walk(t, budget, incR, incS, self.inflate, budget, stop=t_tight)
            if slabs is not None and t_key < t_tight and (key is None or key in slabs[1]):
                pending.append((t_key, budget, key))
                continue
            t_tight = min(t_tight, t_key)
        # the slabs where they can matter: a row below the other rows' limit and the static
        # advancement, the lowest first (a row left out cannot lower the result)
        for t_key, budget, key in sorted(pending, key=lambda row: row[0]):
            if t_key >= t_tight or t_tight <= t_static:
                break
            if key is None:  # the unreported pairs, split by kind
                t_key = self._far_split(t, t_key, budget, slabs[0], t_tight)
            else:
                t_key = max(t_key, slabs[0].advance(t, slabs[1][key], slabs[2], d_required))
            t_tight = min(t_tight, t_key)
        t_new = max(t_static, t_tight)
        self.inflate += self._travel_bound(t, t_new)
        return t_new

    def _far_split(self, t, t_far, budget: float, slab, stop) -> tuple[int, float]:
        """How far from ``t`` the pairs not reported at the sample (distance > ``far``) keep
        ``budget`` [m] (``far − required``): the farther of ``t_far`` (their budget under the
        radii of the whole robot) and the nearer of their two kinds bounded apart — pairs of
        two moving geometries by the radii of joints 2..6 (joint 1 turns both bodies alike),
        pairs with a fixed geometry by the chord travel of the moving one
        (:meth:`SlabAdvance.far_advance <drake_masonry.scene.slab.SlabAdvance.far_advance>`;
        not computed when the first kind allows no more than ``t_far``). ``stop``: the
        position beyond which the caller takes nothing."""
        incR, incS = self._increments(("robot",))
        t_robot = self.line.walk(t, budget, incR, incS, self.inflate, budget, stop=stop)
        if t_robot <= t_far:
            return t_far
        return max(t_far, min(t_robot, slab.far_advance(t, budget)))

    def _travel_bound(self, t0, t1) -> float:
        """Bound [m] on the travel of any robot point from ``t0`` to ``t1`` (the smaller of
        the static and the configuration-dependent bound)."""
        line = self.line
        bound = line.span(line.inc_static, t0, t1)
        dsig = line.span(line.inc_sig, t0, t1)
        if dsig < 1.0:
            num = (line.span(self.cache[None][0], t0, t1)
                   + self.inflate * line.span(line.inc_all, t0, t1))
            bound = min(bound, num / (1.0 - dsig))
        return bound
