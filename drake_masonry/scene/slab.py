"""Separating-slab advancement: how far a robot geometry can move along a joint-space
polyline while it stays beyond a fixed one, from the polyline's own kinematics.

Frames: W world, C carrier (:mod:`drake_masonry.scene.bound`), F a fixed geometry (a brick,
the cell, the robot's base), M a moving robot geometry. Units: metres, radians.

The per-pair budget of :class:`~drake_masonry.scene.polyline.TightAdvance` bounds a pair's
distance change by the travel of the moving geometry's points, ``Σ V_i R_i / (1 − σ)``. Along
a straight tool line that bound is several times the true travel (joints 2–4 turn in
opposite senses and their terms add), and it does not see the direction of the travel: a
brick lowered beside its neighbour 3 mm away keeps that gap, yet each sample may advance
only by the ≈ 2.5 mm budget of the gap divided by that overestimate. This module bounds
the pair's distance instead by a **separating slab** carried along the path.

**The bound.** Let ``n`` be a unit vector from F towards M (SceneGraph's ``nhat_BA_W`` of the
pair, oriented). For any ``n`` the distance of convex sets satisfies ``d(M, F) ≥ min_{p ∈ M}
n·p − h_F(n)`` (``h_F`` F's support function, exact for a box, cylinder, capsule or sphere:
:func:`~drake_masonry.scene.exact.support`). M lies in the convex hull of its covering balls
(centres ``c_k`` fixed in its carrier, radii ``r_k``; a box's corners with radius 0,
:meth:`~drake_masonry.scene.bound.SweepBound.covering_points`), so at every configuration

    ``d(M, F) ≥ g = min_k (n·c_k − r_k) − h_F(n)``.

F does not move, so only the centres change along the path.

**Between vertices.** On one segment the joints move linearly, ``q(s) = q_a + s Δq``, ``s ∈
[0, 1]``. A point ``p`` fixed in a carrier has ``p' = Σ_i Δq_i a_i × (p − o_i)`` (axes ``a_i``
through ``o_i``). Differentiating once more, with ``o_i`` the foot of the perpendicular from
``p`` (fixed in link ``i − 1`` at that instant) and ``ω_{i−1} = Σ_{m<i} Δq_m a_m``:
``|d/ds (a_i × (p − o_i))| ≤ 2 |ω_{i−1}| ρ_i + Σ_{j≥i} |Δq_j| ρ_j``, so

    ``|p''| ≤ Σ_i |Δq_i| (2 S ρ_i + δ) ≤ 3 S δ``,  ``S = Σ_i |Δq_i|``, ``δ = Σ_i |Δq_i| r_i``

(``ρ_i ≤ r_i`` the static radii, :func:`~drake_masonry.scene.bound.joint_radii`). The error
``e`` of ``p`` from its chord vanishes at both ends with ``|e''| = |p''|``, hence ``|e| ≤
|p''|/8``: every point stays within ``dev = 3/8 · S · δ`` of its chord
(:attr:`~drake_masonry.scene.polyline.Polyline.inc_dev`), also on any part of the segment. A
linear function along a chord takes its minimum at an end, so on a segment (or part of one)
from ``s_a`` to ``s_b``

    ``g(s) ≥ min(g(s_a), g(s_b)) − dev``.

**Use.** After a query at position ``t`` that reported the pair at distance ``d``, the pair
may lose ``max(step, d − required)`` before the next sample (the rule of
:mod:`drake_masonry.scene.sweep`); :meth:`SlabAdvance.advance` finds the farthest vertex up to
which the bound above stays ≥ ``min(d − step, required)`` on every segment — ``g`` at the
sample from its configuration, at the vertices from theirs (closed-form kinematics,
:meth:`~drake_masonry.scene.chain.ArmChain.carrier_poses`) — for every reported pair of a
budget row at once. The advancement takes the farther of this and the row's own budget, so
the guarantee of the check is unchanged: every pair keeps ≥ ``required`` or loses at most
``step`` between samples. Pairs of two robot geometries and the pairs beyond the query range
keep their budgets.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box

from drake_masonry.scene.exact import support
from drake_masonry.scene.polyline import Polyline


class SlabAdvance:
    """The separating-slab advancement (module docstring) along one polyline ``line`` of a
    check by :class:`~drake_masonry.scene.sweep.PathChecker`, with the covering balls of a
    :class:`~drake_masonry.scene.bound.SweepBound` ``sweep`` (the scene's held brick and the
    fixed geometry do not change during the check) and the check's ``step`` [m].

    The bounds are evaluated at the vertices of the polyline with every segment cut into
    ``m`` equal parts (the same joint-linear path; a part's chord deviation is ``dev / m²``),
    ``m`` the smallest that brings every part's deviation to :attr:`DEV` (at most
    :attr:`MAX_PARTS`); the kinematics at the part vertices are computed :attr:`CHUNK` at a
    time, as far along the line as an advance looks, and a slab is followed over at most
    :attr:`WINDOW` parts at a time."""

    DEV = 2e-5  # [m] deviation from the chords aimed at by the subdivision
    MAX_PARTS = 16  # parts per segment at most
    CHUNK = 64  # part vertices whose kinematics are computed at once
    WINDOW = 128  # parts looked ahead by one slab advance at most

    def __init__(self, sweep, line: Polyline, step: float):
        self.sweep, self.line, self.step = sweep, line, step
        worst = float(line.inc_dev.max())
        self.m = min(self.MAX_PARTS, max(1, int(np.ceil(np.sqrt(worst / self.DEV)))))
        #: deviation bound [m] of each part (part ``u`` from vertex ``u`` to ``u + 1``)
        self.dev = np.repeat(line.inc_dev / self.m ** 2, self.m)
        #: Σ_i |Δq_i| [rad] of each part: bounds the turn of every carrier over it
        self.turn = np.repeat(np.asarray(line.inc_all) / self.m, self.m)
        self._chunks: dict = {}  # chunk -> (centres (n + 1, 3, m) [m], part travel (n,) [m])
        self._rad, self._cols = None, None  # radii (m,) [m]; slot -> columns
        self._fixed: dict = {}  # GeometryId -> (shape, X_WF, box terms or None)

    def _chunk(self, c: int) -> tuple[np.ndarray, np.ndarray]:
        """``(centres (n + 1, 3, m) [m], travel (n,) [m])`` of the parts ``c·CHUNK`` to
        ``c·CHUNK + n − 1``: the covering-ball centres at their vertices (the closed-form
        kinematics of every vertex at once) and a bound on any moving point's travel over
        each part — the largest over the covering balls of the centre's chord plus the radius
        times the part's turn, plus the part's ``dev`` (a ball's points move with its
        carrier; a geometry's points are convex combinations of its balls' points)."""
        if c not in self._chunks:
            line, m, parts = self.line, self.m, len(self.dev)
            lo = c * self.CHUNK
            u = np.arange(lo, min(lo + self.CHUNK, parts) + 1)
            k = np.minimum(u // m, len(line.seg) - 1)
            Q = line.path_q[k] + ((u - k * m) / m)[:, None] * line.seg[k]
            P, self._rad, self._cols = self.sweep.covering_points(
                self.sweep.carrier_poses_at(Q))
            chord = np.sqrt((np.diff(P, axis=0) ** 2).sum(axis=1))  # (n, balls)
            n = len(u) - 1
            travel = ((chord + self._rad[None, :] * self.turn[lo:lo + n, None]).max(axis=1)
                      + self.dev[lo:lo + n])
            self._chunks[c] = (P, travel)
        return self._chunks[c]

    def _centres(self, u_lo: int, u_hi: int) -> np.ndarray:
        """``(u_hi − u_lo + 1, 3, m)`` [m]: the covering-ball centres at part vertices
        ``u_lo`` to ``u_hi``."""
        pieces, u = [], u_lo
        while u <= u_hi:
            c = u // self.CHUNK
            lo, P = c * self.CHUNK, self._chunk(c)[0]
            end = u_hi if u_hi <= lo + len(P) - 1 else lo + self.CHUNK - 1
            pieces.append(P[u - lo:end - lo + 1])
            u = end + 1
        return pieces[0] if len(pieces) == 1 else np.concatenate(pieces)

    def _position(self, u: int) -> tuple[int, float]:
        """The position of part vertex ``u`` (the end of segment ``k`` as ``(k, 1.0)``)."""
        k, i = divmod(u, self.m)
        return (k - 1, 1.0) if i == 0 else (k, i / self.m)

    def _part(self, t: tuple[int, float]) -> int:
        """The part vertex at or before position ``t``."""
        return t[0] * self.m + int(np.floor(t[1] * self.m))

    def far_advance(self, t: tuple[int, float], budget: float) -> tuple[int, float]:
        """The farthest part vertex from ``t`` up to which no point of a moving geometry
        travels more than ``budget`` [m] from where it is at ``t`` (the travel bounds summed
        over the parts from the one holding ``t``, :meth:`_chunk`): the bound on every pair of
        a moving geometry and a fixed one not reported at the sample (distance > ``far``;
        ``budget = far − required``). ``t`` itself if not past the next part vertex."""
        u0 = self._part(t)
        parts, u, spent = len(self.dev), u0, 0.0
        while u < parts:
            c = u // self.CHUNK
            travel = self._chunk(c)[1][u - c * self.CHUNK:]
            total = spent + np.cumsum(travel)
            fit = int(np.searchsorted(total, budget, side="right"))
            if fit < len(travel):
                u += fit
                break
            spent, u = float(total[-1]), u + len(travel)
        return t if u <= u0 else self._position(u)

    def _support(self, query_object, id_F, n_FM: np.ndarray) -> np.ndarray:
        """``h_F(n)`` [m] of the fixed geometry ``id_F`` for the unit rows ``n_FM`` (k, 3)."""
        if id_F not in self._fixed:
            shape = query_object.inspector().GetShape(id_F)
            X_WF = query_object.GetPoseInWorld(id_F)
            self._fixed[id_F] = (shape, X_WF, None if not isinstance(shape, Box) else (
                X_WF.rotation().matrix(), X_WF.translation(),
                0.5 * np.array([shape.width(), shape.depth(), shape.height()])))
        shape, X_WF, box = self._fixed[id_F]
        if box is not None:
            R, p, half = box
            return n_FM @ p + np.abs(n_FM @ R) @ half
        return np.array([support(shape, X_WF, n) for n in n_FM])

    def advance(self, t: tuple[int, float], pairs: list, query_object, required: float
                ) -> tuple[int, float]:
        """The farthest part vertex from ``t`` up to which the slab bound of each pair in
        ``pairs`` (SignedDistancePairs of one moving robot geometry and fixed ones, reported
        at the sample at ``t``; ``query_object`` there) stays ≥ ``min(d − step, required)`` on
        every part (module docstring); ``t`` itself if not past the next part vertex, or if a
        fixed geometry has no support function or a pair no normal."""
        step = self.step
        u0 = self._part(t)  # the part vertex at or before t
        dev = self.dev[u0:u0 + self.WINDOW]  # the part holding t, then the parts after it
        d = np.array([r.distance for r in pairs])
        # the sample's own part already costs more than the tightest pair's budget
        if dev[0] >= max(step, float(d.min()) - required):
            return t
        PV = self._centres(u0, u0 + len(dev))
        moving = self.sweep.slot
        a_fixed = [r.id_A not in moving for r in pairs]
        N = np.array([r.nhat_BA_W for r in pairs], float)  # from B towards A
        N[a_fixed] *= -1.0  # from the fixed geometry towards the moving one
        if not np.isfinite(N).all():
            return t
        h = np.zeros(len(pairs))
        for i, (r, af) in enumerate(zip(pairs, a_fixed, strict=True)):
            id_F = r.id_A if af else r.id_B
            try:
                h[i] = self._support(query_object, id_F, N[i:i + 1])[0]
            except TypeError:  # a shape without a support function
                return t
        id_M = pairs[0].id_B if a_fixed[0] else pairs[0].id_A
        c = self._cols[moving[id_M]]  # every pair of a row has the same moving geometry
        g = (np.einsum("kj,vjm->kvm", N, PV[:, :, c]) - self._rad[c]).min(axis=2) - h[:, None]
        thr = np.minimum(d - step, required)
        ok = ((np.minimum(g[:, :-1], g[:, 1:]) - dev) >= thr[:, None]).all(axis=0)
        n_ok = len(ok) if ok.all() else int(np.argmin(ok))
        return t if n_ok == 0 else self._position(u0 + n_ok)
