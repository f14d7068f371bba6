"""Collision, clearance and ray queries of a :class:`~drake_masonry.scene.diagram.Scene`.

Frames: W world. Units: metres.

:class:`SceneQueries` holds the queries that read the scene's current SceneGraph context
(arm configuration, placed/pickup/held bricks at their own sizes); the scene class in
:mod:`drake_masonry.scene.diagram` builds the diagram and keeps that context up to date.
Point-pair penetration and ``HasCollisions`` come from SceneGraph, signed distances from
``ComputeSignedDistancePairwiseClosestPoints``. Rays cross boxes exactly (slab test); the
round shapes (cylinders, capsules, spheres) as trimesh meshes, built and imported only for a
shape that a segment passes within its bounding capsule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, GeometrySet, Role, Sphere

from drake_masonry.scene.exact import certify, needs_certificate


@dataclass(frozen=True)
class Clearance:
    """The closest pair of a query: signed distance [m] (negative = penetration), the two
    names and the closest points ``p_WA``, ``p_WB`` (3,) [m]."""

    distance: float
    body_a: str
    body_b: str
    p_WA: np.ndarray
    p_WB: np.ndarray

    def pair(self) -> str:
        return f"{self.body_a} <-> {self.body_b}"


NO_CLEARANCE = Clearance(float("inf"), "", "", np.full(3, np.nan), np.full(3, np.nan))


@dataclass(frozen=True)
class FixedPair:
    """A pair of robot geometries excluded from SceneGraph's queries and reported by
    :meth:`SceneQueries.distance_pairs` next to SceneGraph's ``SignedDistancePair``s at one
    ``distance`` [m]: its distance at every configuration (``joint`` None), or a lower bound
    on its distance at every configuration when only joint ``joint`` moves the two apart
    (:func:`~drake_masonry.scene.chain.exclude_fixed_pairs`)."""

    id_A: object  # GeometryId
    id_B: object
    distance: float
    joint: int | None = None


def shape_mesh(shape, X_WG: np.ndarray, name: str = ""):
    """``trimesh.Trimesh`` in W of a Drake shape with pose ``X_WG`` (4, 4). Cylinders and
    capsules get 32 segments (inscribed polygons: ≤ 0.5 % smaller radius)."""
    import trimesh

    if isinstance(shape, Box):
        return trimesh.creation.box(extents=[shape.width(), shape.depth(), shape.height()],
                                    transform=X_WG)
    if isinstance(shape, Cylinder):
        return trimesh.creation.cylinder(radius=shape.radius(), height=shape.length(),
                                         sections=32, transform=X_WG)
    if isinstance(shape, Capsule):
        m = trimesh.creation.capsule(radius=shape.radius(), height=shape.length(),
                                     count=[32, 16])
    elif isinstance(shape, Sphere):
        m = trimesh.creation.icosphere(radius=shape.radius())
    else:
        raise _not_ray_castable(shape, name)
    m.apply_transform(X_WG)
    return m


def _not_ray_castable(shape, name: str) -> TypeError:
    return TypeError(f"ray casting supports boxes, cylinders, capsules and spheres, not "
                     f"{type(shape).__name__} ({name})")


class SceneQueries:
    """The query half of a scene (mixed into :class:`~drake_masonry.scene.diagram.Scene`).

    Needs from the scene: ``plant``, ``scene_graph``, ``sg_context``, ``set_q``,
    ``geometry_name``, ``is_present`` (whether a geometry takes part in queries now) and
    :attr:`fixed_pairs`; a scene may override :meth:`present_ids` with a faster equivalent.
    """

    #: :class:`FixedPair` of every pair that keeps one distance at every configuration,
    #: excluded from SceneGraph's queries (collision filter) and reported by
    #: :meth:`distance_pairs` at that distance (> 0, so never in collision).
    fixed_pairs: list = []

    def query_object(self, q=None):
        """SceneGraph's ``QueryObject`` at ``q`` [rad] (the current configuration if None)."""
        if q is not None:
            self.set_q(q)
        return self.scene_graph.get_query_output_port().Eval(self.sg_context)

    def in_collision(self, q=None) -> bool:
        """True if any unfiltered pair penetrates at ``q`` (fast broadphase + narrowphase)."""
        return self.query_object(q).HasCollisions()

    def collision_pairs(self, q=None) -> list[tuple[str, str, float]]:
        """(name, name, depth [m]) of every penetrating pair at ``q``, deepest first."""
        out = [(self.geometry_name(c.id_A), self.geometry_name(c.id_B), c.depth)
               for c in self.query_object(q).ComputePointPairPenetration()]
        return sorted(out, key=lambda t: -t[2])

    def distance_pairs(self, q=None, max_distance: float = 0.05,
                       ignore: frozenset[frozenset[str]] | set = frozenset()):
        """``(QueryObject, pairs)``: every unfiltered ``SignedDistancePair`` within
        ``max_distance`` [m] at ``q`` (a pair with a cylinder or capsule at its certified
        distance, :func:`~drake_masonry.scene.exact.certify`) and every :class:`FixedPair`
        within it (:attr:`fixed_pairs`), minus the pairs of names in ``ignore``.

        Whether a pair needs a certificate (:func:`~drake_masonry.scene.exact.needs_certificate`)
        is decided once per pair of GeometryIds: a geometry's kind of shape never changes
        (bricks are reshaped as boxes)."""
        qo = self.query_object(q)
        rounds = self.__dict__.setdefault("_needs_certificate", {})
        shapes = self.__dict__.setdefault("_round_shapes", {})  # certify's cache
        pairs = []
        for r in qo.ComputeSignedDistancePairwiseClosestPoints(max_distance):
            key = (r.id_A, r.id_B)
            cert = rounds.get(key)
            if cert is None:
                inspector = qo.inspector()
                cert = rounds[key] = needs_certificate(inspector.GetShape(r.id_A),
                                                       inspector.GetShape(r.id_B))
            pairs.append(certify(qo, r, shapes) if cert else r)
        if ignore:
            name = self.geometry_name
            pairs = [r for r in pairs if frozenset((name(r.id_A), name(r.id_B))) not in ignore]
        return qo, pairs + self.fixed_within(max_distance, ignore)

    def fixed_within(self, max_distance: float = 0.05,
                     ignore: frozenset[frozenset[str]] | set = frozenset()) -> list:
        """The :attr:`fixed_pairs` within ``max_distance`` [m] but the pairs of names in
        ``ignore``: what :meth:`distance_pairs` reports when SceneGraph finds no pair."""
        cache = self.__dict__.setdefault("_fixed_cache", {})
        key = (max_distance, frozenset(ignore))
        if key not in cache:
            name = self.geometry_name
            cache[key] = [p for p in self.fixed_pairs if p.distance <= max_distance
                          and frozenset((name(p.id_A), name(p.id_B))) not in ignore]
        return cache[key]

    def clearance_of(self, qo, r) -> Clearance:
        """The :class:`Clearance` of one ``SignedDistancePair`` or :class:`FixedPair`
        (``NO_CLEARANCE`` for None); a fixed pair's closest points are SceneGraph's for that
        pair at ``qo``'s configuration (certified, :func:`~drake_masonry.scene.exact.certify`)."""
        if r is None:
            return NO_CLEARANCE
        if isinstance(r, FixedPair):
            w = certify(qo, qo.ComputeSignedDistancePairClosestPoints(r.id_A, r.id_B))
            return Clearance(r.distance, self.geometry_name(r.id_A), self.geometry_name(r.id_B),
                             qo.GetPoseInWorld(r.id_A) @ w.p_ACa,
                             qo.GetPoseInWorld(r.id_B) @ w.p_BCb)
        return Clearance(float(r.distance), self.geometry_name(r.id_A),
                         self.geometry_name(r.id_B), qo.GetPoseInWorld(r.id_A) @ r.p_ACa,
                         qo.GetPoseInWorld(r.id_B) @ r.p_BCb)

    def clearance(self, q=None, max_distance: float = 0.05,
                  ignore: frozenset[frozenset[str]] | set = frozenset()) -> Clearance:
        """The closest unfiltered pair within ``max_distance`` [m] (``NO_CLEARANCE`` if none).

        ``ignore``: pairs of names (``frozenset({a, b})``) that this query skips, e.g. the
        held brick and the pickup platform while lifting.
        """
        qo, pairs = self.distance_pairs(q, max_distance, ignore)
        return self.clearance_of(qo, min(pairs, key=lambda r: r.distance, default=None))

    def present_ids(self, ids: list, region=None) -> list:
        """The collision geometry ids of ``ids`` present in the current context
        (:meth:`is_present`), in their order; a scene may leave out the bricks outside
        ``region`` (``(lo, hi)`` (3,) [m], an axis-aligned box in W), this one keeps them."""
        qo = self.query_object()
        return [gid for gid in ids if self.is_present(gid, qo)]

    def _proximity_ids(self, inspector) -> list:
        """Every collision geometry's id, in one order fixed at the first call (the ids are
        the same in every context; only shapes and poses differ)."""
        ids = self.__dict__.get("_proximity_id_list")
        if ids is None:
            ids = list(inspector.GetGeometryIds(GeometrySet(list(inspector.GetAllGeometryIds())),
                                                Role.kProximity))
            self._proximity_id_list = ids
        return ids

    def _solids(self, qo, exclude: tuple[str, ...], region=None
                ) -> list[tuple[str, object, np.ndarray]]:
        """(name, shape, ``X_WG`` (4, 4)) of every collision shape present in ``qo``'s
        context — the current one — but the names in ``exclude`` (see :meth:`solid_meshes`)
        and, possibly, bricks outside ``region`` (:meth:`present_ids`)."""
        inspector = qo.inspector()  # this context's shapes (bricks may be reshaped)
        out = []
        for gid in self.present_ids(self._proximity_ids(inspector), region):
            name = self.geometry_name(gid)
            if name in exclude:
                continue
            out.append((name, inspector.GetShape(gid), qo.GetPoseInWorld(gid).GetAsMatrix4()))
        return out

    def solid_meshes(self, q=None, exclude: tuple[str, ...] = ("floor", "safety_zone"),
                     ) -> list[tuple[str, object]]:
        """(name, ``trimesh.Trimesh`` in W) of every collision shape present at ``q``.

        Parked bricks, the held-brick body of an empty gripper and the names in ``exclude``
        are left out (the safety zone is air that the projector's light crosses).
        """
        return [(name, shape_mesh(shape, X_WG, name))
                for name, shape, X_WG in self._solids(self.query_object(q), exclude)]

    def ray_blockers(self, p_WA: np.ndarray, p_WB: np.ndarray, q=None, end_gap: float = 1e-3,
                     ) -> list[tuple[int, str]]:
        """Which straight segments ``A_i → B_i`` are blocked, and by what.

        The shapes are those of :meth:`solid_meshes`: boxes are intersected exactly (slab
        test, :func:`ray_box_crossings`), other shapes as their meshes (:func:`shape_mesh`,
        built once per shape in its own frame, the rays moved into that frame), tested only on
        the segments whose part before the end gap comes within the shape's bounding capsule
        (:func:`segment_axis_distances`; the mesh lies inside it, so the others miss it).

        Args:
          p_WA, p_WB: ``(n, 3)`` segment ends [m] (e.g. projector lens → footprint corners).
          end_gap: the last ``end_gap`` [m] before each ``B_i`` is not tested (the surface the
            light lands on).
        Returns: ``(segment index, geometry name)`` of every blocked segment (first hit).
        """
        p_WA = np.atleast_2d(np.asarray(p_WA, float))
        p_WB = np.atleast_2d(np.asarray(p_WB, float))
        # a brick outside the box around the segments crosses none of them
        region = (np.minimum(p_WA.min(axis=0), p_WB.min(axis=0)),
                  np.maximum(p_WA.max(axis=0), p_WB.max(axis=0)))
        solids = self._solids(self.query_object(q), ("floor", "safety_zone"), region)
        d = p_WB - p_WA
        length = np.linalg.norm(d, axis=1)
        u_W = d / length[:, None]
        first = np.full((len(p_WA), len(solids)), np.inf)  # first crossing [m] along each ray
        boxes = [k for k, (_, shape, _) in enumerate(solids) if isinstance(shape, Box)]
        if boxes:
            X = np.array([solids[k][2] for k in boxes])
            half = np.array([[s.width(), s.depth(), s.height()] for _, s, _ in
                             (solids[k] for k in boxes)]) / 2
            first[:, boxes] = ray_box_crossings(p_WA, u_W, X, half)
        others = [k for k in range(len(solids)) if k not in boxes]
        if others:  # a mesh only where a tested part of a segment meets the bounding capsule
            near = _near_capsules([solids[k] for k in others], p_WA,
                                  u_W * np.maximum(length - end_gap, 0.0)[:, None])
            for j, k in enumerate(others):
                rows = np.flatnonzero(near[:, j])
                if rows.size:
                    name, shape, X_WG = solids[k]
                    first[rows, k] = _mesh_crossings(shape, X_WG, name, p_WA[rows], u_W[rows])
        first[first >= (length - end_gap)[:, None]] = np.inf
        k_min = np.argmin(first, axis=1)
        return [(int(r), solids[k_min[r]][0]) for r in range(len(p_WA))
                if np.isfinite(first[r, k_min[r]])]


_LOCAL_MESHES: dict = {}  # shape parameters -> trimesh in the shape's frame (with its ray index)


def _local_mesh(shape, name: str):
    """The mesh of a cylinder, capsule or sphere ``shape`` in its own frame G
    (:func:`shape_mesh`), built once per kind and dimensions."""
    key = (type(shape).__name__, shape.radius(),
           0.0 if isinstance(shape, Sphere) else shape.length())
    if key not in _LOCAL_MESHES:
        _LOCAL_MESHES[key] = shape_mesh(shape, np.eye(4), name)
    return _LOCAL_MESHES[key]


def _mesh_crossings(shape, X_WG: np.ndarray, name: str, p_WA: np.ndarray,
                    u_W: np.ndarray) -> np.ndarray:
    """``(n,)`` [m] distance from each ``p_WA`` along ``u_W`` (unit) to the first crossing
    of the mesh of ``shape`` at ``X_WG`` (inf: none)."""
    R, p = X_WG[:3, :3], X_WG[:3, 3]
    p_GA = (p_WA - p) @ R
    locs, i_ray, _ = _local_mesh(shape, name).ray.intersects_location(
        p_GA, u_W @ R, multiple_hits=True)
    out = np.full(len(p_WA), np.inf)
    np.minimum.at(out, i_ray, np.linalg.norm(locs - p_GA[i_ray], axis=1))
    return out


def ray_box_crossings(p_WA: np.ndarray, u_W: np.ndarray, X_WG: np.ndarray, half: np.ndarray
                      ) -> np.ndarray:
    """``(n, m)`` [m]: distance from each ray origin ``p_WA`` (n, 3) along its unit direction
    ``u_W`` (n, 3) to its first crossing of the surface of each box (pose ``X_WG`` (m, 4, 4),
    half extents ``half`` (m, 3)); the exit when the origin is inside, inf when the ray misses
    (slab test in each box's frame)."""
    R, p = X_WG[:, :3, :3], X_WG[:, :3, 3]
    o = np.einsum("nk,mkj->nmj", p_WA, R) - np.einsum("mk,mkj->mj", p, R)[None]  # (n, m, 3)
    v = np.einsum("nk,mkj->nmj", u_W, R)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half[None] - o) / v
        t2 = (half[None] - o) / v
    inside = np.abs(o) <= half[None]  # parallel to a slab: all of it or nothing
    lo = np.where(v == 0.0, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    hi = np.where(v == 0.0, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    t_in, t_out = lo.max(axis=2), hi.min(axis=2)
    hit = (t_in <= t_out) & (t_out >= 0.0)
    return np.where(hit, np.where(t_in >= 0.0, t_in, t_out), np.inf)


# slack [m] of the bounding-capsule test: far above the rounding of a mesh crossing (float32)
_CAPSULE_SLACK = 1e-5


def _near_capsules(solids: list, p_WA: np.ndarray, d_W: np.ndarray) -> np.ndarray:
    """``(n, m)`` bool: whether the segment ``p_WA → p_WA + d_W`` (n, 3) [m] comes within the
    bounding capsule (axis segment and radius, slack :data:`_CAPSULE_SLACK`) of each round
    solid ``(name, shape, X_WG (4, 4))``: a cylinder's or capsule's radius about its axis
    between its end centres, a sphere's about its centre."""
    half, radius = np.empty(len(solids)), np.empty(len(solids))
    for j, (name, shape, _) in enumerate(solids):
        if isinstance(shape, (Cylinder, Capsule)):
            half[j], radius[j] = shape.length() / 2, shape.radius()
        elif isinstance(shape, Sphere):
            half[j], radius[j] = 0.0, shape.radius()
        else:
            raise _not_ray_castable(shape, name)
    X = np.array([X_WG for _, _, X_WG in solids])
    dist = segment_axis_distances(p_WA, d_W, X[:, :3, 3], X[:, :3, 2], half)
    return dist <= radius[None] + _CAPSULE_SLACK


def segment_axis_distances(p_WA: np.ndarray, d_W: np.ndarray, p_WC: np.ndarray,
                           z_W: np.ndarray, half: np.ndarray) -> np.ndarray:
    """``(n, m)`` [m]: distance between each segment ``p_WA + s d_W``, ``s ∈ [0, 1]``
    (``p_WA``, ``d_W`` (n, 3) [m]) and each axis segment ``p_WC + t z_W``, ``|t| ≤ half``
    (centres ``p_WC`` (m, 3) [m], unit directions ``z_W`` (m, 3), half lengths ``half`` (m,)
    [m]; 0: a point).

    The squared distance is a convex quadratic in ``(s, t)``: its minimum over the rectangle
    is the unconstrained one (clamped, it is still a point of the rectangle) or on one of the
    four sides, where each is a 1-D minimum (clamped); the least of these five is exact.
    """
    a = p_WA[:, None, :] - p_WC[None]  # (n, m, 3)
    d = np.broadcast_to(d_W[:, None, :], a.shape)
    dd = np.einsum("nmj,nmj->nm", d, d)
    ad = np.einsum("nmj,nmj->nm", a, d)
    az = np.einsum("nmj,mj->nm", a, z_W)
    dz = np.einsum("nmj,mj->nm", d, z_W)
    h = np.broadcast_to(half[None], dd.shape)

    def dist(s, t):
        return np.linalg.norm(a + s[..., None] * d - t[..., None] * z_W[None], axis=2)

    with np.errstate(divide="ignore", invalid="ignore"):
        perp = dd - dz**2  # |d|² sin² of the angle to the axis
        s_free = np.where(perp > 0.0, (az * dz - ad) / perp, 0.0)
        s_end = [np.where(dd > 0.0, (t * dz - ad) / dd, 0.0) for t in (-h, h)]
    out = [dist(s, np.clip(az + s * dz, -h, h))
           for s in (np.clip(s_free, 0.0, 1.0), np.zeros_like(dd), np.ones_like(dd))]
    out += [dist(np.clip(s, 0.0, 1.0), t) for s, t in zip(s_end, (-h, h), strict=True)]
    return np.minimum.reduce(out)
