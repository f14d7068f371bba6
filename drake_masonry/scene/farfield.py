"""Certified far field of the collision check: configurations at which no pair of geometries
but the fixed robot pairs comes within the query range, where the check needs no
signed-distance query (the fast path of :class:`~drake_masonry.scene.sweep.PathChecker`).

Frames: W world, C carrier (the child body of a revolute arm joint), G a collision geometry.
Units: metres, radians.

**The claim.** If at a configuration ``q`` a lower bound ``L`` of the distance of every pair of
geometries that the scene's query context does not filter (:attr:`Scene.fixed_pairs
<drake_masonry.scene.diagram.Scene.fixed_pairs>` are filtered) gives ``L > far + TOL``, then
SceneGraph's ``ComputeSignedDistancePairwiseClosestPoints(far)`` at ``q`` returns no pair: its
distances are never below the true ones by more than ``TOL`` (box pairs are exact to rounding;
a cylinder's or capsule's GJK answer errs long, :mod:`drake_masonry.scene.exact`). Such a
query would answer with the fixed pairs alone, so the check may take that answer without
running it: every sample keeps its place and every result its value.

**Lower bounds at** ``q`` (carrier poses in closed form,
:meth:`~drake_masonry.scene.chain.ArmChain.carrier_poses`):

* a moving robot geometry against a static geometry of the cell or a free brick: the gap of
  their axis-aligned boxes in W (:func:`~drake_masonry.scene.broadphase.box_gaps`; every point
  of a set in a box, so the distance of two sets is at least the gap of their boxes). The
  robot geometry's box is exact: along axis ``k`` a box of half extents ``h`` spans
  ``Σ_j h_j |R_kj|``, a cylinder of half length ``l`` and radius ``r`` about the unit ``z``
  spans ``l |z_k| + r √(1 − z_k²)``, a capsule ``l |z_k| + r``, a sphere ``r``. Every free
  brick present counts, filtered or not (a smaller bound).
* two robot geometries: the distance of their bounding balls (centre ``c``, radius
  ``|h|`` for a box, ``√(l² + r²)`` for a cylinder, ``l + r`` for a capsule, ``r`` for a
  sphere) and, for the pairs whose balls come within range, the separating-slab bound
  ``−h_A(n) − h_B(−n)`` of :func:`~drake_masonry.scene.exact.lower_bound` (valid for every
  unit ``n``) for ``n`` from the closest points of the two geometries' core segments (a
  cylinder's or capsule's axis, a box's longest axis, a sphere's centre);
* a robot pair that one joint alone moves apart (:attr:`Scene.angle_bounds
  <drake_masonry.scene.diagram.Scene.angle_bounds>`): also its least distance over every angle
  of that joint and, where that is within range, the bound of its
  :class:`~drake_masonry.scene.angles.AngleTable` at the joint's angle (certified distances at
  a grid of angles less the joint's turn rate, :mod:`drake_masonry.scene.angles`). On the
  IRB 4600 the upper arm beside the base cylinder has a ball and slab bound of −0.16 m where
  it is 74 mm away, which kept the far field from certifying any sample in that cell.

Each bound at or below the range ``far`` given to :meth:`FarField.lower_bounds` is the one
above; a bound above it may be looser (each geometry's box over the whole batch against the
static geometry and the bricks first, so that only the partners near it are tested per
configuration), which certifies the same configurations.

"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Sphere

from drake_masonry.scene.bound import SweepBound
from drake_masonry.scene.broadphase import PartnerBoxes, box_gaps

TOL = 1e-5  # [m] margin above the query range (SceneGraph's distances err at most this short)


def shape_terms(shape, name: str = "") -> np.ndarray:
    """``(6,)``: the half extents ``h`` (3,) of a box, the half length ``l`` along G's z, the
    disc radius of a cylinder and the ball radius of a capsule or sphere — the terms of the
    support function ``h_G(n) = n·c + Σ_j h_j |n·R_j| + l |n·z| + r_disc √(1 − (n·z)²) +
    r_ball`` (G at ``(R, c)``, ``z = R_2``)."""
    if isinstance(shape, Box):
        return np.array([shape.width() / 2, shape.depth() / 2, shape.height() / 2, 0, 0, 0])
    if isinstance(shape, Cylinder):
        return np.array([0, 0, 0, shape.length() / 2, shape.radius(), 0])
    if isinstance(shape, Capsule):
        return np.array([0, 0, 0, shape.length() / 2, 0, shape.radius()])
    if isinstance(shape, Sphere):
        return np.array([0, 0, 0, 0, 0, shape.radius()])
    raise TypeError(f"FarField covers boxes, cylinders, capsules and spheres, not "
                    f"{type(shape).__name__} ({name})")


def _support(terms: np.ndarray, R: np.ndarray, c: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``h_G(n)`` (...,) [m] of geometries with :func:`shape_terms` ``terms`` (..., 6) at
    rotations ``R`` (..., 3, 3) and centres ``c`` (..., 3) along unit ``n`` (..., 3)."""
    nR = np.einsum("...k,...kj->...j", n, R)  # n expressed in G
    nz = nR[..., 2]
    return ((n * c).sum(axis=-1) + (np.abs(nR) * terms[..., :3]).sum(axis=-1)
            + terms[..., 3] * np.abs(nz)
            + terms[..., 4] * np.sqrt(np.maximum(1.0 - nz * nz, 0.0)) + terms[..., 5])


def slab_bounds(terms_A, R_A, c_A, terms_B, R_B, c_B, n) -> np.ndarray:
    """``−h_A(n) − h_B(−n)`` (...,) [m]: a lower bound on the distance of every pair of
    geometries A, B (:func:`_support` arguments) for unit ``n`` (..., 3) from A to B."""
    return -_support(terms_A, R_A, c_A, n) - _support(terms_B, R_B, c_B, -n)


def _extents(terms: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``(..., 3)`` [m]: half extents along W's axes of the geometries (:func:`shape_terms`
    ``terms`` (..., 6)) at rotations ``R`` (..., 3, 3) — their exact axis-aligned boxes."""
    z = R[..., :, 2]
    return ((np.abs(R) * terms[..., None, :3]).sum(axis=-1) + terms[..., 3, None] * np.abs(z)
            + terms[..., 4, None] * np.sqrt(np.maximum(1.0 - z * z, 0.0)) + terms[..., 5, None])


def ball_radius(terms: np.ndarray) -> np.ndarray:
    """``(...,)`` [m]: the radius of the ball about each geometry's centre that contains it
    (:func:`shape_terms` ``terms`` (..., 6); module docstring)."""
    return (np.sqrt((terms[..., :3] ** 2).sum(axis=-1) + terms[..., 3] ** 2 + terms[..., 4] ** 2)
            + terms[..., 5])


def core_vector(terms: np.ndarray) -> np.ndarray:
    """``u_G`` (..., 3) in G: half the core segment ``c ± R u_G`` of each geometry
    (:func:`shape_terms` ``terms`` (..., 6); module docstring): the half length along z of a
    cylinder or capsule, the longest half extent of a box along its axis, 0 for a sphere."""
    box = terms[..., :3]
    u = np.where(box == box.max(axis=-1, keepdims=True), box, 0.0)
    u = np.where(np.cumsum(u > 0, axis=-1) > 1, 0.0, u)  # one axis on a tie
    u[..., 2] += terms[..., 3]
    return u


def segment_directions(pA, uA, pB, uB) -> np.ndarray:
    """Unit ``n`` (..., 3) from the closest point of segment ``pA ± uA`` to that of
    ``pB ± uB`` (clamped parameters, the standard two-step solution), or from ``pA`` to ``pB``
    where those points coincide."""
    r = pA - pB
    a, e = (uA * uA).sum(-1), (uB * uB).sum(-1)
    b, c, f = (uA * uB).sum(-1), (uA * r).sum(-1), (uB * r).sum(-1)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-12 * np.maximum(a * e, 1e-30), (b * f - c * e) / den, 0.0)
        s = np.clip(s, -1.0, 1.0)
        t = np.where(e > 0, (b * s + f) / e, 0.0)
        t = np.clip(t, -1.0, 1.0)
        s = np.where(a > 0, np.clip((b * t - c) / a, -1.0, 1.0), 0.0)
    d = (pB + t[..., None] * uB) - (pA + s[..., None] * uA)
    norm = np.linalg.norm(d, axis=-1)
    fallback = pB - pA
    d = np.where((norm > 1e-9)[..., None], d, fallback)
    norm = np.linalg.norm(d, axis=-1)
    return d / np.where(norm > 0, norm, 1.0)[..., None]


class FarField:
    """The lower bounds of the module docstring for the robot of a
    :class:`~drake_masonry.scene.bound.SweepBound` ``sweep`` in its scene, vectorised over
    configurations."""

    JIT_BATCH = 20000  # configurations from which certified_free runs compiled
    TABLE_RANGE = 1.0  # [m] ranges up to which the pairs of one joint are bounded per angle
    GEOMETRY_KEPT = 64  # (held size, track position) states whose geometry is kept

    def __init__(self, sweep: SweepBound):
        scene, chain = sweep.scene, sweep.scene.chain
        self.scene, self.chain = scene, chain
        plant, inspector = scene.plant, chain.inspector
        free = {b.index() for b in scene.brick_bodies.values()}
        robot = sorted(chain.carrier_body, key=lambda g: (chain.carrier_body[g] is None,
                                                         sweep.slot.get(g, 0)))
        self.ids = robot  # moving robot geometry first, then the robot's static geometry
        self.n_moving = sum(chain.carrier_body[g] is not None for g in robot)
        carriers = {b.index(): k for k, b in enumerate(chain.carriers)}
        self.carrier = np.array([6 if chain.carrier_body[g] is None
                                 else carriers[chain.carrier_body[g].index()] for g in robot])
        self.level = np.array([chain.level[g] for g in robot])
        self.static = [g for g, lvl in chain.level.items() if lvl == 0 and g not in
                       chain.carrier_body and plant.GetBodyFromFrameId(
                           inspector.GetFrameId(g)).index() not in free]
        self.held = [i for i, g in enumerate(robot) if plant.GetBodyFromFrameId(
            inspector.GetFrameId(g)).index() == scene.held_body.index()]
        self._X_CB = []  # pose of each geometry's body in its carrier (None: static)
        ctx = chain.ctx
        for g, k in zip(robot, self.carrier, strict=True):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(g))
            self._X_CB.append(None if k == 6 else plant.CalcRelativeTransform(
                ctx, chain.carriers[k].body_frame(), body.body_frame()))
        #: (held size, track position) -> (X_CG, terms, ball radii, core vectors)
        self._geometry: dict = {}
        self._contexts: dict = {}  # id of a query context -> its pairs (_pairs_of)
        self._boxes = PartnerBoxes(scene, self.static)

    def _geometry_now(self) -> tuple:
        """``(X_CG (g, 3, 4), terms (g, 6), ball radii (g,), core vectors (g, 3))`` of the
        robot geometry in the scene's context (:func:`shape_terms`, :func:`ball_radius`,
        :func:`core_vector`): a moving geometry in its carrier's frame, a static one in W (its
        track position); the held brick at the size the context gives it."""
        scene = self.scene
        key = (scene.holding, scene.s_track)
        found = self._geometry.get(key)
        if found is None:
            if len(self._geometry) >= self.GEOMETRY_KEPT:  # measured sizes: each is new
                self._geometry.clear()
            qo = scene.query_object()
            insp = qo.inspector()
            X, terms = [], []
            for g, X_CB in zip(self.ids, self._X_CB, strict=True):
                X_CG = (qo.GetPoseInWorld(g) if X_CB is None
                        else X_CB @ insp.GetPoseInFrame(g))
                X.append(X_CG.GetAsMatrix34())
                terms.append(shape_terms(insp.GetShape(g), insp.GetName(g)))
            terms = np.array(terms)
            found = self._geometry[key] = (np.array(X), terms, ball_radius(terms),
                                           core_vector(terms))
        return found

    def _pairs_of(self) -> tuple:
        """``(env mask (gm, s) bool, robot pairs (A, B), (least (p,) [m], joint (p,)))``
        of the unfiltered pairs in the scene's current query context (built once per
        context): the moving robot geometry against the static geometry, and every pair of
        robot geometries with one of them moving; for each robot pair of one joint
        (:attr:`Scene.angle_bounds <drake_masonry.scene.diagram.Scene.angle_bounds>`) its
        least distance over every angle and its joint (−inf and −1 for the other pairs)."""
        key = id(self.scene.context)
        if key not in self._contexts:
            insp = self.scene.query_object().inspector()
            ids = self.ids
            env = np.array([[not insp.CollisionFiltered(g, h) for h in self.static]
                            for g in ids[:self.n_moving]]).reshape(self.n_moving, -1)
            pairs = [(a, b) for a in range(self.n_moving) for b in range(a + 1, len(ids))
                     if not insp.CollisionFiltered(ids[a], ids[b])]
            A, B = np.array(pairs, int).reshape(-1, 2).T
            angles = self.scene.angle_bounds
            least = np.array([angles.least(ids[a], ids[b]) for a, b in pairs], float)
            joint = np.array([angles.joint(ids[a], ids[b]) for a, b in pairs], float)
            self._contexts[key] = (env, (A, B), (np.nan_to_num(least, nan=-np.inf),
                                                 np.nan_to_num(joint, nan=-1).astype(int)))
        return self._contexts[key]

    def _angle_tables(self, A, B, joint, beyond: float) -> list:
        """``[(column, AngleTable)]`` of the robot pairs ``A``, ``B`` of one joint (``joint``
        ≥ 0), refined towards ``beyond`` [m] (:mod:`drake_masonry.scene.angles`)."""
        ids, angles = self.ids, self.scene.angle_bounds
        return [(int(c), angles.table(ids[A[c]], ids[B[c]], beyond))
                for c in np.flatnonzero(joint >= 0)]

    def _partner_boxes(self, bricks: frozenset) -> tuple[np.ndarray, int]:
        """``(boxes (m, 2, 3), number of static boxes)``: the static geometry at the scene's
        track position, then the free bricks ``bricks``."""
        return self._boxes(bricks), len(self.static)

    def poses(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R (n, g, 3, 3), c (n, g, 3), X_WC (n, 7, 3, 4))``: every robot geometry in W at
        the configurations ``Q`` (n, 6) [rad], and the carrier poses (the seventh: W itself)."""
        chain = self.chain
        X_WC = np.empty((len(Q), 7, 3, 4))
        X_WC[:, :6] = chain.carrier_poses(Q, chain.base_pose(self.scene.plant_context))
        X_WC[:, 6] = np.eye(3, 4)
        X_CG = self._geometry_now()[0]
        Xc = X_WC[:, self.carrier]  # (n, g, 3, 4)
        R = Xc[..., :3] @ X_CG[:, :3, :3]
        c = (Xc[..., :3] @ X_CG[:, :, 3:])[..., 0] + Xc[..., 3]
        return R, c, X_WC

    def _environment_bounds(self, boxes: np.ndarray, bricks: frozenset, env: np.ndarray,
                            present: np.ndarray, far: float) -> np.ndarray:
        """``(n,)`` [m]: a lower bound on the distance of the moving robot geometry (its boxes
        ``boxes`` (n, gm, 2, 3) at ``n`` configurations; ``present`` (gm,) those taking part)
        to the static geometry (where ``env`` (gm, s) leaves the pair unfiltered) and the
        free bricks ``bricks``. Each geometry's box over all ``n`` configurations is tested
        first: a partner whose gap to it exceeds ``far`` [m] is farther than that at every
        configuration and counts by that gap (so every bound above ``far`` stays above it and
        every one at or below ``far`` is the exact box gap); only the other partners are
        tested configuration by configuration."""
        partners, n_static = self._partner_boxes(bricks)
        mask = np.ones((boxes.shape[1], len(partners)), bool)
        mask[:, :n_static] = env
        mask[~present] = False
        union = np.stack([boxes[:, :, 0].min(axis=0), boxes[:, :, 1].max(axis=0)], axis=1)
        whole = np.where(mask, box_gaps(union, partners), np.inf)  # (gm, partners)
        near = whole <= far
        out = np.full(len(boxes), np.where(near, np.inf, whole).min(initial=np.inf))
        g, p = np.nonzero(near)
        if len(g):  # the near pairs, each box against its own partner: (n, k, 1, 1)
            out = np.minimum(out, box_gaps(boxes[:, g, None], partners[p, None])[..., 0, 0]
                             .min(axis=1))
        return out

    def lower_bounds(self, Q: np.ndarray, bricks: frozenset, far: float = 0.0) -> np.ndarray:
        """``(n,)`` [m]: a lower bound on the distance of every unfiltered pair but the fixed
        ones at each configuration of ``Q`` (n, 6) [rad] — the robot against the static
        geometry and the free bricks ``bricks``, and the robot's own pairs (module
        docstring). ``far`` [m] says where precision matters: a bound above it may be looser
        than the module docstring's (the environment by each geometry's box over all of
        ``Q``, :meth:`_environment_bounds`; the slab bounds computed only for the robot pairs
        whose balls come within it; a pair of one joint bounded per angle only while it
        does, for ``0 < far <`` :attr:`TABLE_RANGE`), one at or below it never is, so
        ``lower_bounds(Q, bricks, far) > far`` decides as the module docstring's bounds
        would."""
        R, c, _ = self.poses(Q)
        _, terms, radius, core = self._geometry_now()
        env, (A, B), angle = self._pairs_of()
        m = self.n_moving
        present = np.ones(len(self.ids), bool)
        if self.scene.holding is None:  # the held brick of an empty gripper takes no part
            present[self.held] = False
        ext = _extents(terms[:m], R[:, :m])
        boxes = np.stack([c[:, :m] - ext, c[:, :m] + ext], axis=2)  # (n, gm, 2, 3)
        out = self._environment_bounds(boxes, bricks, env, present[:m], far)
        keep = present[A] & present[B]
        A, B, least, joint = A[keep], B[keep], angle[0][keep], angle[1][keep]
        if len(A) == 0:
            return out
        balls = np.maximum(np.linalg.norm(c[:, A] - c[:, B], axis=-1)
                           - radius[A] - radius[B], least)  # (n, p)
        near = (balls <= far).any(axis=0)
        if 0.0 < far < self.TABLE_RANGE and (near & (joint >= 0)).any():
            for col, table in self._angle_tables(A, B, np.where(near, joint, -1), far + TOL):
                balls[:, col] = np.maximum(balls[:, col], table.at(Q[:, table.joint]))
            near = (balls <= far).any(axis=0)
        near = np.flatnonzero(near)
        if len(near):
            A, B = A[near], B[near]
            tA, tB = terms[A], terms[B]
            RA, RB, cA, cB = R[:, A], R[:, B], c[:, A], c[:, B]
            n_W = segment_directions(cA, np.einsum("npij,pj->npi", RA, core[A]),
                                     cB, np.einsum("npij,pj->npi", RB, core[B]))
            balls[:, near] = np.maximum(balls[:, near],
                                        slab_bounds(tA, RA, cA, tB, RB, cB, n_W))
        return np.minimum(out, balls.min(axis=1))

    def certified_free(self, Q: np.ndarray, bricks: frozenset, clearance: float) -> np.ndarray:
        """``(n,)`` bool: the configurations of ``Q`` (n, 6) [rad] at which every unfiltered
        pair of geometries — the fixed robot pairs at their one distance included — keeps
        more than ``clearance`` [m] (the bounds of :meth:`lower_bounds`); batches of
        ``JIT_BATCH`` or more are evaluated compiled (:mod:`drake_masonry.scene.freebatch`)."""
        Q = np.ascontiguousarray(Q, float).reshape(-1, 6)
        if min((p.distance for p in self.scene.fixed_pairs), default=np.inf) <= clearance:
            return np.zeros(len(Q), bool)
        if len(Q) < self.JIT_BATCH:
            return self.lower_bounds(Q, bricks, clearance) > clearance
        from drake_masonry.scene.freebatch import (
            carrier_balls,
            free_kernel,
            pair_groups,
            pair_reach2,
            turned_chain,
        )

        X_CG, terms, radius, core = self._geometry_now()
        env, (A, B), angle = self._pairs_of()
        partners, n_static = self._partner_boxes(bricks)
        present = np.ones(len(self.ids), bool)
        if self.scene.holding is None:
            present[self.held] = False
        keep = present[A] & present[B]
        A, B, chain = A[keep], B[keep], self.chain
        least, joint = angle[0][keep], angle[1][keep]
        balls = carrier_balls(self.carrier, X_CG, radius, present)
        order, groups, group_reach2 = pair_groups(self.carrier, A, B, balls, clearance)
        A, B, least, joint = A[order], B[order], least[order], joint[order]
        tables = self._table_arrays(A, B, np.where(least <= clearance, joint, -1), clearance)
        W0, D, points, Rp, ball_points = turned_chain(
            chain, chain.base_pose(self.scene.plant_context), self.carrier, X_CG, balls)
        return free_kernel(Q, W0, D, self.carrier, points, Rp, terms, radius, core,
                           self.n_moving, present, np.ascontiguousarray(env), partners,
                           n_static, A, B, pair_reach2(radius, A, B, clearance),
                           float(clearance), ball_points, balls[:, 3].copy(), groups,
                           group_reach2, least, tables)

    def _table_arrays(self, A, B, joint, clearance: float) -> tuple:
        """The :class:`~drake_masonry.scene.angles.AngleTable` of each pair of ``A``, ``B``
        with ``joint`` ≥ 0 (for ``0 < clearance <`` :attr:`TABLE_RANGE`) as flat arrays for
        the compiled batch: ``(joint (p,) (−1: none), first edge (p,), first bound (p,),
        cells (p,), edges, bounds)``."""
        p = len(A)
        tab = np.full((4, p), -1, np.int64)
        tab[3] = 0
        edges, lower = [np.zeros(0)], [np.zeros(0)]
        if 0.0 < clearance < self.TABLE_RANGE:
            n_e = n_l = 0
            for col, table in self._angle_tables(A, B, joint, clearance + TOL):
                tab[:, col] = table.joint, n_e, n_l, len(table.lower)
                edges.append(table.edges)
                lower.append(table.lower)
                n_e, n_l = n_e + len(table.edges), n_l + len(table.lower)
        return (*tab, np.concatenate(edges), np.concatenate(lower))
