"""A certified lower bound on the distance of the robot's geometry to the static geometry and
the bricks, per group of robot geometries, from axis-aligned boxes (the broad phase of
:class:`~drake_masonry.scene.sweep.PathChecker`).

Frames: W world, C carrier (the child body of a revolute arm joint). Units: metres.

**The bound.** A moving robot geometry ``g`` of level ``k`` (:attr:`SweepBound.level
<drake_masonry.scene.bound.SweepBound.level>`: carried by link ``k``, moved by joints
``0..k−1``) lies in the box ``A_g`` of :meth:`SweepBound.moving_aabbs
<drake_masonry.scene.bound.SweepBound.moving_aabbs>` (the box around the balls that cover
it). Its *partners* here are

* every static geometry (level 0: floor, platforms, pedestal, safety zone, the robot's base
  link, a track's carriage) that SceneGraph's model does not filter against ``g`` and whose
  distance to ``g`` changes with joint 1 (``lo = 0 < hi`` in :meth:`ArmChain.pair_range
  <drake_masonry.scene.chain.ArmChain.pair_range>`), in the box of
  :func:`~drake_masonry.scene.bound.shape_aabb` at its pose now;
* every free brick taking part in queries (the placed bricks, the pickup brick while the
  gripper is empty: :meth:`Scene.present_bricks
  <drake_masonry.scene.diagram.Scene.present_bricks>`) in its box
  (:func:`~drake_masonry.scene.recheck.brick_aabbs`); bricks in the park wait 100 m below
  the floor, farther than ``CAP``.

For points ``p ∈ A`` and ``q ∈ B`` of two boxes, ``|p − q|`` is at least the box gap
``‖max(0, lo_B − hi_A, lo_A − hi_B)‖`` (per axis the coordinates differ by at least that
component), so the distance of two disjoint geometries in those boxes — their signed
distance — is ≥ the gap. Hence

    ``L_k = min(CAP, min over the geometries g of level k and their partners of the gap)``

is ≤ ``max(0, d)`` for the distance ``d`` of every such pair; pairs the check ignores are
counted too (a smaller bound), and filters a context adds only remove pairs. The levels are
grouped (:attr:`GapBound.GROUPS`; a group's bound is the smallest of its levels').

**Use in the advancement** (:class:`~drake_masonry.scene.polyline.TightAdvance`). The radii
are evaluated at a reference sample ``q_ref``; the bounds too, at the same carrier poses.
At a later sample every robot point has moved at most ``inflate`` (the travel bound
accumulated since ``q_ref``, step (1) of the derivation in :mod:`drake_masonry.scene.sweep`),
so each partner pair of a geometry of group ``G`` has distance ``≥ L_G(q_ref) − inflate``
there, and ``> far`` if the query did not report it. Along the next step its distance falls by
at most ``Σ_{i<k} V_i R_i(g) / (1 − σ)`` (only joints ``0..k−1`` move ``g``; ``k`` the group's
highest level), ``≤ Σ_{i<k} V_i RG_i / (1 − σ)`` with ``RG_i`` the largest radius of the
group's geometries (each inflated as in the module docstring of
:mod:`~drake_masonry.scene.sweep`). Every unreported partner pair therefore gets the budget
``max(far, L_G − inflate) − required`` under ``RG`` and keeps ``≥ required`` over the step.
The remaining unreported pairs — two moving robot geometries, or a static geometry that is a
body of revolution about joint 1's axis (``lo ≥ 1``) — change only through joints ``1..5``
(joint 1 moves neither relative to the other), ``≤ Σ_{1≤i} V_i R_i / (1 − σ)``, and keep the
budget ``far − required``. Every row admits at least the step of the single row ``far −
required`` under the radii ``R`` of the whole robot that it replaces (``RG ≤ R``, fewer
joints, a budget ≥ ``far − required``), and every unreported pair is under one of them: the
guarantee of :mod:`~drake_masonry.scene.sweep` is unchanged.
"""

from __future__ import annotations

import numpy as np

from drake_masonry.scene.bound import SweepBound, shape_aabb
from drake_masonry.scene.recheck import brick_aabbs


def box_gaps(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``(..., a, b)`` [m]: the gap between every box of ``A`` (..., a, 2, 3) and every box of
    ``B`` (..., b, 2, 3) (lower and upper corners), 0 where they overlap."""
    return np.sqrt(_box_gaps2(A, B))


def _box_gaps2(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The squared gaps of :func:`box_gaps`."""
    out = None
    for k in range(3):  # per axis: fewer and smaller temporaries than one (..., a, b, 3) array
        d = np.maximum(B[..., None, :, 0, k] - A[..., :, None, 1, k],
                       A[..., :, None, 0, k] - B[..., None, :, 1, k])
        np.maximum(d, 0.0, out=d)
        d *= d
        out = d if out is None else np.add(out, d, out=out)
    return out


class PartnerBoxes:
    """The partners of the robot's geometry in box bounds: called with the free bricks
    present, the axis-aligned boxes in W ``(m, 2, 3)`` [m] of the static geometry ``static``
    (GeometryIds of ``scene``) at the scene's track position, then of those bricks
    (:func:`~drake_masonry.scene.recheck.brick_aabbs`); both kept until the track position or
    the bricks change."""

    def __init__(self, scene, static: list):
        self.scene, self.static = scene, static
        self._static_boxes = (None, None)  # (track position [m], boxes (m, 2, 3))
        self._partners = (None, None, None)  # (present bricks, static boxes, all boxes)

    def __call__(self, bricks: frozenset) -> np.ndarray:
        s = self.scene.s_track
        if self._static_boxes[0] != s:
            qo = self.scene.query_object()
            insp = qo.inspector()
            boxes = [shape_aabb(insp.GetShape(g), qo.GetPoseInWorld(g), insp.GetName(g))
                     for g in self.static]
            self._static_boxes = (s, np.array(boxes).reshape(-1, 2, 3))
        if self._partners[0] is not bricks or self._partners[1] is not self._static_boxes[1]:
            self._partners = (bricks, self._static_boxes[1],
                              np.concatenate([self._static_boxes[1], brick_aabbs(bricks)]))
        return self._partners[2]


class GapBound:
    """The level bounds ``L_k`` (module docstring) of the robot geometry of a
    :class:`~drake_masonry.scene.bound.SweepBound` ``sweep`` in its scene (vectorised over
    configurations)."""

    CAP = 1.0  # [m] largest bound returned (the park is 100 m away)
    # levels: shoulder (1, 2), upper arm, forearm, wrist, last link with tool and held brick
    GROUPS = ((1, 2), (3,), (4,), (5,), (6,))

    def __init__(self, sweep: SweepBound):
        scene, chain = sweep.scene, sweep.scene.chain
        self.sweep, self.scene = sweep, scene
        inspector, plant = chain.inspector, scene.plant
        free = {b.index() for b in scene.brick_bodies.values()}
        by_slot = sorted(sweep.slot, key=sweep.slot.get)
        self.static = [gid for gid, lvl in chain.level.items() if lvl == 0
                       and plant.GetBodyFromFrameId(inspector.GetFrameId(gid)).index()
                       not in free]
        # _no_partner[s, j]: inf where static geometry j is no partner of slot s's, else 0
        self._no_partner = np.array(
            [[0.0 if _varies(chain, g, h) else np.inf for h in self.static]
             for g in by_slot]).reshape(len(by_slot), -1)
        self.level = np.array([chain.level[g] for g in by_slot], int)  # by slot
        # group[s]: index in GROUPS of slot s's level (groups are runs of ascending levels)
        self.group = np.array([next(j for j, g in enumerate(self.GROUPS) if k in g)
                               for k in self.level], int)
        self.by_group = np.argsort(self.group, kind="stable")  # slots, group by group
        self.group_starts = np.flatnonzero(np.r_[True, np.diff(self.group[self.by_group]) != 0])
        if len(self.group_starts) != len(self.GROUPS):
            raise ValueError("GapBound: every group of levels needs robot geometry")
        # the advancement's rows of the unreported pairs and their joints (module docstring):
        # the robot's own pairs (joints 1..5), each group (joints 0..k−1, k its highest level)
        self.row_keys = [("robot",)] + [("group", j) for j in range(len(self.GROUPS))]
        self.row_joints = np.array([np.arange(6) >= 1] + [np.arange(6) < max(g)
                                                          for g in self.GROUPS], float)
        self._partner_boxes = PartnerBoxes(scene, self.static)
        self._masks: dict = {}  # slots present (bytes) -> (mask, level starts, levels)

    def _mask(self, slots: np.ndarray, n_bricks: int) -> tuple:
        """``(mask (g, m), (starts, columns) by level, (starts, columns) by group)``: 0 for
        the partners of each present geometry (rows ``slots``), inf for the others; the first
        row of each level and of each group (the rows are in level order) and its column in
        the output of :meth:`bounds_of` (level − 1, group index)."""
        key = (slots.tobytes(), n_bricks)
        if key not in self._masks:
            mask = np.hstack([self._no_partner[slots], np.zeros((len(slots), n_bricks))])
            runs = []
            for labels in (self.level[slots] - 1, self.group[slots]):
                starts = np.flatnonzero(np.r_[True, np.diff(labels) != 0])
                runs.append((starts, labels[starts]))
            self._masks[key] = (mask, *runs)
        return self._masks[key]

    def bounds(self, X_WC: np.ndarray, bricks: frozenset) -> np.ndarray:
        """``(n, 6)`` [m]: ``L_k`` for levels ``k = 1..6`` (column ``k − 1``) at ``n``
        configurations given by their carrier poses ``X_WC`` (n, 6, 3, 4), with the free
        bricks ``bricks`` (:meth:`Scene.present_bricks`) in the scene."""
        return self.bounds_of(*self.sweep.moving_aabbs(X_WC), bricks)

    def bounds_of(self, boxes: np.ndarray, slots: np.ndarray, bricks: frozenset,
                  by_group: bool = False) -> np.ndarray:
        """:meth:`bounds` from the robot's boxes ``(boxes (n, g, 2, 3), slots (g,))`` of
        :meth:`SweepBound.moving_aabbs <drake_masonry.scene.bound.SweepBound.moving_aabbs>`
        (rows in level order); with ``by_group`` ``(n, len(GROUPS))``: the smallest bound of
        the levels of each group of :attr:`GROUPS`."""
        partners = self._partner_boxes(bricks)
        mask, by_level, by_grp = self._mask(slots, len(partners) - len(self.static))
        starts, columns = by_grp if by_group else by_level
        per_geometry = (_box_gaps2(boxes, partners) + mask).min(axis=2)  # (n, g) squared
        out = np.full((len(boxes), len(self.GROUPS) if by_group else 6), self.CAP)
        out[:, columns] = np.minimum(np.sqrt(np.minimum.reduceat(per_geometry, starts, axis=1)),
                                     self.CAP)
        return out

    def certified_free(self, X_WC: np.ndarray, bricks: frozenset, required: float
                       ) -> np.ndarray:
        """``(n,)`` bool: configurations (carrier poses ``X_WC`` (n, 6, 3, 4)) at which every
        level bound exceeds ``required`` [m]: the robot keeps more than ``required`` from the
        static geometry and ``bricks`` (the pairs of the module docstring; the robot's own
        pairs are not judged)."""
        return self.bounds(X_WC, bricks).min(axis=1) > required


def _varies(chain, g, h) -> bool:
    """Whether the pair of the robot geometry ``g`` and the static geometry ``h`` takes part
    in queries (SceneGraph's model does not filter it) with a distance that changes with
    joint 1 (``lo = 0 < hi``, :meth:`~drake_masonry.scene.chain.ArmChain.pair_range`; a pair
    with ``lo ≥ 1`` changes only through joints 2..6, as a pair of two moving geometries)."""
    lo, hi, _ = chain.pair_range(g, h)
    return lo == 0 < hi and not chain.inspector.CollisionFiltered(g, h)
