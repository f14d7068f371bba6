"""The sampling bounds of the collision check: static joint radii and the robot's
configuration-dependent radii (:class:`SweepBound`).

Frames: W world, B robot base, C carrier (the child body of a revolute arm joint), G a
collision geometry. Units: metres, radians.

The bounds and their derivation are stated in the module docstring of
:mod:`drake_masonry.scene.sweep`, whose :class:`~drake_masonry.scene.sweep.PathChecker`
advances along a path by them.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.math import RigidTransform

from drake_masonry.kinematics.arm import ArmKinematics
from drake_masonry.scene.chain import cover_points
from drake_masonry.scene.diagram import Scene


# ------------------------------------------------------------------------- sampling bound
def joint_radii(arm: ArmKinematics, r_tool: float) -> np.ndarray:
    """Conservative ``r_i`` [m] (6,): max distance of any point moved by joint i to its axis.

    Sum of the link lengths/offsets after joint ``i`` plus ``r_tool`` [m] (distance from the
    flange origin to the farthest tool or held-brick point,
    :func:`~drake_masonry.scene.tool.tool_radius`).
    """
    p = arm.params
    if hasattr(p, "alpha"):  # DH (UR type): every |a_j| and |d_j| after joint i
        lengths = np.abs(np.asarray(p.a)) + np.abs(np.asarray(p.d))
        r = np.array([lengths[i:].sum() - (abs(p.d[0]) if i == 0 else 0.0)
                      for i in range(6)])
        r[5] = 0.0  # joint 6 only turns the tool about its own axis (r_tool covers it)
    else:  # OPW
        a1, a2, b, c2, c3, c4 = (abs(p.a1), abs(p.a2), abs(p.b), abs(p.c2), abs(p.c3),
                                 abs(p.c4))
        r = np.array([a1 + b + c2 + a2 + c3 + c4, c2 + a2 + c3 + c4, a2 + c3 + c4,
                      c4, c4, 0.0])
    return r + r_tool


class SweepBound:
    """Configuration-dependent joint radii ``R_i(q)`` of the robot's collision geometry.

    Built from a :class:`Scene`: every proximity geometry of the arm model instance (links,
    tool, held brick) is covered by points with radii expressed in the frame of its
    *carrier* — the child body of the last revolute joint between it and the world (welded
    bodies such as the flange, tool and held brick ride on link 6). Geometry on bodies that
    no joint moves (the base link) is left out: it never moves. The held brick counts only
    while the gripper holds one (``scene.holding``), at the size it has in the scene's
    context. See the module docstring of :mod:`drake_masonry.scene.sweep` for the bound that
    uses these radii.
    """

    def __init__(self, scene: Scene):
        plant = scene.plant
        self.scene = scene
        self.plant = plant
        chain = scene.chain  # joints, carriers, levels and bodies of revolution
        self.carriers, self.p_CJ, self.a_C = chain.carriers, chain.p_CJ, chain.a_C
        self.level = chain.level  # GeometryId -> 1 + index of the last joint that moves it
        self.revolves = chain.revolves  # GeometryId -> bodies of revolution (pair_key)
        self._range = chain.pair_range
        self.slot = {}  # GeometryId of every moving robot geometry -> its row index
        self.pair_keys = {}  # (GeometryId, GeometryId) -> pair_key, as met
        for fp in scene.fixed_pairs:  # reported at one distance: no budget (pair_key)
            self.pair_keys[(fp.id_A, fp.id_B)] = self.pair_keys[(fp.id_B, fp.id_A)] = None
        self._base_parts = []  # [(carrier, p_C, radius, slot)] of the geometry always present
        self._held_geoms = []  # [(gid, carrier, X_CB, slot)] of the held brick (reshaped)
        fixed = []  # covers in W of the robot's geometry that no joint moves
        inspector, ctx = chain.inspector, chain.ctx
        for gid, carrier in chain.carrier_body.items():
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            if carrier is None:  # welded to the world: static
                X_WG = plant.EvalBodyPoseInWorld(ctx, body) @ inspector.GetPoseInFrame(gid)
                fixed.append(cover_points(inspector.GetShape(gid), X_WG,
                                          inspector.GetName(gid)))
                continue
            k = self.level[gid] - 1
            X_CB = plant.CalcRelativeTransform(ctx, carrier.body_frame(), body.body_frame())
            slot = self.slot[gid] = len(self.slot)  # row in radii_by_geometry
            if body.index() == scene.held_body.index():
                self._held_geoms.append((gid, k, X_CB, slot))
                continue
            p_C, rad = cover_points(inspector.GetShape(gid),
                                    X_CB @ inspector.GetPoseInFrame(gid), inspector.GetName(gid))
            self._base_parts.append((np.full(len(p_C), k), p_C, rad, np.full(len(p_C), slot)))
        self._sets = {}  # holding -> (signature of the held shapes, point set)
        self._columns = {}  # layout of a point set -> slot -> its columns (covering_points)
        self._last: tuple = (None, None)  # (held size, its point set) of the last call
        self._fixed_aabbs = np.array([[(p - r[:, None]).min(axis=0), (p + r[:, None]).max(axis=0)]
                                      for p, r in fixed]).reshape(-1, 2, 3)

    def pair_key(self, id_A, id_B) -> tuple | None:
        """The budget row of the pair of geometries ``id_A``, ``id_B`` in the advancement of
        :meth:`~drake_masonry.scene.sweep.PathChecker.check_polyline`: ``(lo, hi, slot)`` —
        the pair's distance changes only through joints ``lo ≤ i < hi`` and is bounded with
        the radii of the distal geometry (row ``slot`` of :meth:`radii_by_geometry`) — or
        None for a pair whose distance is the same at every configuration (both on one
        carrier, or only joints remain about whose axes one of the two is a body of
        revolution; :meth:`~drake_masonry.scene.chain.ArmChain.pair_range`) and for a fixed
        pair of the scene reported at a lower bound that no check's clearance exceeds
        (:func:`~drake_masonry.scene.chain.exclude_fixed_pairs`)."""
        key = self.pair_keys.get((id_A, id_B), False)
        if key is False:
            lo, hi, dist = self._range(id_A, id_B)
            key = (lo, hi, self.slot[dist]) if lo < hi else None
            self.pair_keys[(id_A, id_B)] = key
        return key

    def carrier_poses(self) -> np.ndarray:
        """``X_WC`` of the six carriers as (6, 3, 4) at the scene's configuration."""
        ctx = self.scene.plant_context
        return np.array([self.plant.EvalBodyPoseInWorld(ctx, b).GetAsMatrix34()
                         for b in self.carriers])

    def carrier_poses_at(self, Q: np.ndarray) -> np.ndarray:
        """``X_WC`` (n, 6, 3, 4) of the six carriers at the configurations ``Q`` (n, 6) [rad]
        with the scene's track position (closed form,
        :meth:`~drake_masonry.scene.chain.ArmChain.carrier_poses`)."""
        chain = self.scene.chain
        return chain.carrier_poses(Q, chain.base_pose(self.scene.plant_context))

    def _point_set(self):
        """The point set of every moving geometry, the held brick included while the gripper
        holds one; its shape is read from the scene's current SceneGraph context (its own,
        possibly measured, size) once per held size (:meth:`Scene.set_holding` is what
        reshapes it) and the set rebuilt when it changed."""
        held_size = self.scene.holding
        if self._last[0] == held_size and self._last[1] is not None:
            return self._last[1]
        holding = held_size is not None
        held = []
        if holding:
            insp = self.scene.query_object().inspector()
            held = [(gid, k, X_CB, slot, insp.GetShape(gid), insp.GetPoseInFrame(gid))
                    for gid, k, X_CB, slot in self._held_geoms]
        sig = tuple((_shape_key(shape), tuple(X_BG.GetAsMatrix34().ravel()))
                    for _, _, _, _, shape, X_BG in held)
        cached = self._sets.get(holding)
        if cached is not None and cached[0] == sig:
            self._last = (held_size, cached[1])
            return cached[1]
        full = list(self._base_parts)
        for _, k, X_CB, slot, shape, X_BG in held:
            p_C, rad = cover_points(shape, X_CB @ X_BG, "held_brick")
            full.append((np.full(len(p_C), k), p_C, rad, np.full(len(p_C), slot)))
        slots = np.concatenate([p[3] for p in full]).astype(int)
        carrier = np.concatenate([p[0] for p in full]).astype(int)
        order = np.lexsort((slots, carrier))  # by carrier, each geometry contiguous
        slots, carrier = slots[order], carrier[order]
        p_C = np.vstack([p[1] for p in full])[order]
        rad = np.concatenate([p[2] for p in full])[order]
        starts = np.flatnonzero(np.r_[True, np.diff(slots) != 0])  # first point per slot
        H = np.vstack([p_C.T, np.ones(len(p_C))])  # (4, m) homogeneous, in the carrier
        # mask[i, m]: point m is moved by joint i (its carrier is link i or later)
        mask = carrier[None, :] >= np.arange(6)[:, None]
        groups = [slice(int(np.searchsorted(carrier, k)),
                        int(np.searchsorted(carrier, k, side="right"))) for k in range(6)]
        m = len(carrier)
        # flat indices of point m's world coordinates in (X (18, 4) @ H).ravel()
        flat = (3 * carrier[None, :] + np.arange(3)[:, None]) * m + np.arange(m)[None, :]
        point_set = (carrier, H, rad, mask, groups, flat, starts, slots[starts])
        self._sets[holding] = (sig, point_set)
        self._last = (held_size, point_set)
        return point_set

    def _rho(self, X: np.ndarray | None = None):
        """``ρ_i`` [m] ``(6, m)`` of every covering point at the scene's configuration (its
        carrier poses ``X`` (6, 3, 4), :meth:`carrier_poses`, when given)."""
        carrier, H, rad, mask, groups, flat, starts, slots = self._point_set()
        X = self.carrier_poses() if X is None else X
        P = (X.reshape(18, 4) @ H).ravel()[flat]  # (3, m) points in W
        o = X[:, :, 3] + (X[:, :, :3] @ self.p_CJ[:, :, None])[:, :, 0]  # (6, 3) on axis i
        a = (X[:, :, :3] @ self.a_C[:, :, None])[:, :, 0]  # (6, 3) unit direction of axis i
        # ρ² = |p − o|² − ((p − o)·a)², expanded (|a| = 1)
        along = a @ P - (o * a).sum(axis=1)[:, None]
        d2 = (P * P).sum(axis=0)[None, :] - 2.0 * (o @ P) + (o * o).sum(axis=1)[:, None]
        # + 1 µm: covers the rounding of the expanded form (|p|, |o| of a few metres)
        rho = np.where(mask, np.sqrt(np.maximum(d2 - along * along, 0.0)) + rad + 1e-6, 0.0)
        return rho, groups, starts, slots, P

    def geometry_aabbs(self, X_WC: np.ndarray) -> np.ndarray:
        """``(n, g, 2, 3)`` [m]: lower and upper corners in W of an axis-aligned box containing
        each robot collision geometry at ``n`` configurations given by their carrier poses
        ``X_WC`` (n, 6, 3, 4) (:meth:`carrier_poses`) — every moving geometry present now
        (row :attr:`slot`; the held brick's row while the gripper holds one) from its
        covering points and radii, then the fixed ones (base link)."""
        boxes, _ = self.moving_aabbs(X_WC)
        n = len(X_WC)
        fixed = np.broadcast_to(self._fixed_aabbs, (n, *self._fixed_aabbs.shape))
        return np.concatenate([boxes, fixed], axis=1)

    def moving_aabbs(self, X_WC: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(boxes (n, g, 2, 3) [m], slots (g,))``: the boxes of :meth:`geometry_aabbs` of
        the moving geometries present now at the carrier poses ``X_WC`` (n, 6, 3, 4), and
        each box's row :attr:`slot`."""
        P, rad, _ = self.covering_points(X_WC)
        _, _, _, _, _, _, starts, slots = self._point_set()
        return _boxes(P, rad, starts), slots

    def covering_points(self, X_WC: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        """``(P (n, 3, m) [m], radii (m,) [m], slot → slice)``: the centres in W of the
        covering balls of every moving geometry present now (the held brick's while the
        gripper holds one) at the carrier poses ``X_WC`` (n, 6, 3, 4), their radii, and the
        columns of each geometry's balls by its row :attr:`slot`. A geometry lies in the
        convex hull of its balls (a box: its corners, radius 0, exactly its hull)."""
        point_set = self._point_set()
        _, H, rad, _, _, flat, starts, slots = point_set
        n = len(X_WC)
        P = (X_WC.reshape(n, 18, 4) @ H).reshape(n, -1)[:, flat]  # (n, 3, m) points in W
        key = (starts.tobytes(), slots.tobytes(), len(rad))
        cols = self._columns.get(key)
        if cols is None:
            ends = [*starts[1:].tolist(), len(rad)]
            cols = self._columns[key] = {
                int(s): slice(int(a), int(b)) for s, a, b in zip(slots, starts, ends, strict=True)}
        return P, rad, cols

    def radii_by_carrier(self) -> tuple[np.ndarray, np.ndarray]:
        """``(R (6,), Rc (6, 6))`` [m]: ``R_i`` over every moving geometry and ``Rc[k, i]``
        over the geometry of carrier ``k`` (moved by joints ``0..k``) only (0 for ``i > k``), at the
        scene's configuration."""
        rho, groups, _, _, _ = self._rho()
        Rc = np.zeros((6, 6))
        for k, sl in enumerate(groups):
            if sl.stop > sl.start:
                Rc[k] = rho[:, sl].max(axis=1)
        return Rc.max(axis=0), Rc

    def radii_by_geometry(self, X_WC: np.ndarray | None = None, boxes: bool = False
                          ) -> tuple:
        """``(R (6,), Rg (n, 6))`` [m]: ``R_i`` over every moving geometry and ``Rg[s, i]``
        over the points of geometry ``s`` (row :attr:`slot` of its GeometryId) only (0 for
        joints that do not move it and for the held brick of an empty gripper), at the scene's
        configuration (its carrier poses ``X_WC`` (6, 3, 4) when given); with ``boxes`` also
        ``(boxes (1, g, 2, 3), slots)`` of :meth:`moving_aabbs` there."""
        rho, _, starts, slots, P = self._rho(X_WC)
        Rg = np.zeros((len(self.slot), 6))
        Rg[slots] = np.maximum.reduceat(rho, starts, axis=1).T
        if not boxes:
            return rho.max(axis=1), Rg
        return rho.max(axis=1), Rg, _boxes(P[None], self._point_set()[2], starts), slots


def _boxes(P: np.ndarray, rad: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``(n, g, 2, 3)`` [m]: the box around the balls (centres ``P`` (n, 3, m), radii ``rad``
    (m,)) of each geometry, whose points start at the indices ``starts`` (g,)."""
    lo = np.minimum.reduceat(P - rad, starts, axis=2).transpose(0, 2, 1)
    hi = np.maximum.reduceat(P + rad, starts, axis=2).transpose(0, 2, 1)
    return np.stack([lo, hi], axis=2)


def _shape_key(shape) -> tuple:
    if isinstance(shape, Box):
        return ("box", shape.width(), shape.depth(), shape.height())
    if isinstance(shape, (Cylinder, Capsule)):
        return (type(shape).__name__, shape.radius(), shape.length())
    if isinstance(shape, Sphere):
        return ("sphere", shape.radius())
    return (type(shape).__name__, id(shape))


def shape_aabb(shape, X_WG: RigidTransform, name: str = "") -> np.ndarray:
    """``(2, 3)`` [m]: lower and upper corners in W of an axis-aligned box containing the
    geometry ``shape`` at ``X_WG`` (the box around its covering balls, :func:`_cover`: a
    cylinder or capsule lies in the balls' convex hull)."""
    p, rad = cover_points(shape, X_WG, name)
    return np.array([(p - rad[:, None]).min(axis=0), (p + rad[:, None]).max(axis=0)])


def sweep_displacement(V: np.ndarray, R: np.ndarray, r_static: np.ndarray | None = None
                       ) -> np.ndarray:
    """Displacement bound [m] for joint total variations ``V`` ``(..., 6)`` [rad] from a
    configuration with radii ``R`` (6,) [m] (module docstring of :mod:`~drake_masonry.scene.sweep`):
    ``Σ V_i R_i / (1 − Σ_{i≤5} V_i)`` (inf when that sum is ≥ 1), or ``Σ V_i r_i`` with the
    configuration-independent ``r_static`` if smaller."""
    V = np.asarray(V, float)
    sigma = V[..., :5].sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tight = np.where(sigma < 1.0, (V @ R) / (1.0 - sigma), np.inf)
    if r_static is not None:
        tight = np.minimum(tight, V @ r_static)
    return tight
