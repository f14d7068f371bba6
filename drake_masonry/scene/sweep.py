"""Geometric paths of robot motions and their collision/clearance checks.

Frames: W world, B robot base, F flange, T TCP. Units: metres, radians.

* ``JointMove``: the controller interpolates linearly in joint space (MoveAbsJ / movej), so
  the checked path is ``q(s) = q0 + s (q1 − q0)``, ``s ∈ [0, 1]``.
* ``LinearMove``: the controller moves the TCP on a straight line with the orientation
  slerped (MoveL / movel); the checked path is a dense IK of that line that stays on one
  configuration branch (Newton steps on the analytic Jacobian from the previous sample,
  verified by FK to 1e-9 m), dense enough that no point of the robot moves more than
  ``max_sample_displacement`` between samples.

**Sampling bound.** Between two configurations the displacement of any point of the robot,
tool or held brick is bounded by ``Σ_i |Δq_i| r_i`` where ``r_i`` is the largest distance
from joint ``i``'s axis to any point moved by it (:func:`joint_radii`, a conservative bound
from the kinematic parameters and the tool's extent). The check uses *conservative
advancement*: at every sample it queries the signed distance ``d`` to the nearest unfiltered
pair (SceneGraph, up to ``far`` metres) and advances by a displacement bound of
``max(step, d − required)``, so the clearance between samples is at least ``required`` when
``d`` is large and at least ``d − step`` close to obstacles. Hence the true minimum clearance
of a motion is ≥ (reported minimum) − ``step`` (2 mm by default), and a motion whose samples
all keep ``required + step`` is certified free of contact.

**Configuration-dependent radii** (:class:`SweepBound`, used by :class:`PathChecker`).
``joint_radii`` holds for every configuration and is therefore loose (1.87 m for UR joint 1
while the tool is usually ≈ 0.7 m from that axis). The checker also evaluates, at each sample
``q_a``, the radii ``R_i = max_{p ∈ P_i} ρ_i(p, q_a)`` where ``P_i`` is every collision
geometry moved by joint ``i`` (arm links after joint ``i``, tool, the active held brick) and
``ρ_i(p, q) = dist(p, axis i)``; geometries are covered by points with radii (box: its 8
corners, radius 0 — the distance to a line is convex, so its maximum over a box is at a
corner; cylinder/capsule: the two end-cap centres with the cap radius; sphere: centre and
radius), so ``ρ_i ≤ |(c − o_i) × a_i| + radius``. Joint axes and points come from the
plant's body poses (the same kinematics SceneGraph checks).

Derivation. Let the step run over a path ``q(s)`` with total variation ``V_i = ∫|q̇_i|`` per
joint (``|Δq_i|`` on one straight segment). (1) A point ``p`` moved by joints ``1..k`` has
world velocity ``Σ_i q̇_i a_i × (p − o_i)``, of norm ``≤ Σ_i |q̇_i| ρ_i(p)``, so its travel is
``≤ Σ_i V_i R_i*`` with ``R_i* = max over the step and over P_i of ρ_i``. (2) ``ρ_i(p)`` is the
distance from ``p`` to a line fixed in link ``i``'s frame, so it changes only through ``p``'s
motion in that frame, which is due to joints ``j > i`` and by (1) is ``≤ Σ_{j>i} V_j R_j*``:
``R_i* ≤ R_i + Σ_{j>i} V_j R_j* ≤ R_i + δ*`` with ``δ* = Σ_j V_j R_j*`` (and ``R_6* = R_6``).
(3) Hence ``δ* ≤ Σ_i V_i R_i + σ δ*`` with ``σ = Σ_{i≤5} V_i``, i.e. for ``σ < 1``

    ``δ* ≤ Σ_i V_i R_i(q_a) / (1 − σ)``,

a bound on the travel of every robot point during the step. (4) For a pair of robot
geometries the relative travel of the distal one in the proximal one's frame involves only
the joints between them, so the same ``δ*`` bounds the change of every pair's distance (as
for ``joint_radii``). The same argument applied to one geometry's points and only the joints
between it and the other body of a pair bounds that pair's distance change by
``Σ_{lo ≤ i < hi} V_i R_i(g) / (1 − σ)`` (``R_i(g)``: radii of the distal geometry ``g``
alone); :meth:`PathChecker.check_polyline` gives each reported pair its own budget
``max(step, d − required)`` under that bound, every unreported pair (``d > far``) the
budget ``far − required`` under the global one, and also accepts the static advancement
``Σ V_i r_i ≤ max(step, d_min − required)``; so every pair keeps ``≥ required`` or loses at
most ``step`` between samples and the guarantee above is unchanged — only fewer samples are
needed (67 536 → ≈ 20 500 signed-distance queries for ``nonstandard_28`` on the UR10e cell).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.kinematics.arm import ArmKinematics
from drake_masonry.plan import CheckResult
from drake_masonry.scene.diagram import NO_CLEARANCE, Scene


# ------------------------------------------------------------------------- sampling bound
def joint_radii(arm: ArmKinematics, tool_radius: float) -> np.ndarray:
    """Conservative ``r_i`` [m] (6,): max distance of any point moved by joint i to its axis.

    Sum of the link lengths/offsets after joint ``i`` plus ``tool_radius`` (distance from the
    flange origin to the farthest tool or held-brick point).
    """
    p = arm.params
    if hasattr(p, "alpha"):  # DH (UR type): every |a_j| and |d_j| after joint i
        lengths = np.abs(np.asarray(p.a)) + np.abs(np.asarray(p.d))
        r = np.array([lengths[i:].sum() - (abs(p.d[0]) if i == 0 else 0.0)
                      for i in range(6)])
        r[5] = 0.0  # joint 6 only turns the tool about its own axis (tool_radius covers it)
    else:  # OPW
        a1, a2, b, c2, c3, c4 = (abs(p.a1), abs(p.a2), abs(p.b), abs(p.c2), abs(p.c3),
                                 abs(p.c4))
        r = np.array([a1 + b + c2 + a2 + c3 + c4, c2 + a2 + c3 + c4, a2 + c3 + c4,
                      c4, c4, 0.0])
    return r + tool_radius


def tool_radius(scene: Scene) -> float:
    """Distance [m] from the flange origin to the farthest vertex of any tool/held geometry."""
    X_FT = scene.X_FT
    cell = scene.cell
    tool = cell.tool
    pts = []

    def box_vertices(X_TC: RigidTransform, size):
        s = np.asarray(size) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return (X_FT @ X_TC @ (corners * s).T).T

    g = tool.gripper
    pts.append(box_vertices(g.X_TH.to_rigid_transform(), g.housing_size))
    for p_T in g.finger_centres_T():
        pts.append(box_vertices(RigidTransform(p_T), g.finger_size))
    X_TP = tool.projector.X_TP.to_rigid_transform()
    X_TS = tool.laser.X_TS.to_rigid_transform()
    pts.append(box_vertices(X_TP @ RigidTransform([0, 0, -tool.projector_body_size[2] / 2]),
                            tool.projector_body_size))
    pts.append(box_vertices(X_TS @ RigidTransform([0, 0, -tool.laser_body_size[2] / 2]),
                            tool.laser_body_size))
    X_TO = scene.X_OT.inverse()
    for size in scene.held_bodies:
        pts.append(box_vertices(X_TO @ RigidTransform([0, 0, -size[2] / 2]), size))
    return float(np.max(np.linalg.norm(np.vstack(pts), axis=1)))


class SweepBound:
    """Configuration-dependent joint radii ``R_i(q)`` of the robot's collision geometry.

    Built from a :class:`Scene`: every proximity geometry of the arm model instance (links,
    tool, held bricks) is covered by points with radii expressed in the frame of its
    *carrier* — the child body of the last revolute joint between it and the world (welded
    bodies such as the flange, tool and held bricks ride on link 6). Geometry on bodies that
    no joint moves (the base link) is left out: it never moves. Only the *active* held
    brick (``scene.holding``) is included; the inactive ones are filtered from every query.
    See the module docstring for the bound that uses these radii.
    """

    def __init__(self, scene: Scene):
        from pydrake.geometry import Role
        from pydrake.multibody.tree import RevoluteJoint

        plant = scene.plant
        self.scene = scene
        self.plant = plant
        inspector = scene.scene_graph.model_inspector()
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(scene.arm)]
        revolute = sorted((j for j in joints if isinstance(j, RevoluteJoint)),
                          key=lambda j: j.position_start())
        if len(revolute) != 6:
            raise ValueError(f"SweepBound: expected 6 revolute arm joints, got {len(revolute)}")
        self.carriers = [j.child_body() for j in revolute]
        ctx = plant.CreateDefaultContext()
        # Joint axis i in its child body's frame C: point p_CJ and unit direction a_C.
        self.p_CJ = np.empty((6, 3))
        self.a_C = np.empty((6, 3))
        for i, j in enumerate(revolute):
            X_CJ = j.frame_on_child().CalcPose(ctx, j.child_body().body_frame())
            self.p_CJ[i] = X_CJ.translation()
            a = X_CJ.rotation().multiply(np.asarray(j.revolute_axis(), float))
            self.a_C[i] = a / np.linalg.norm(a)
        carrier_of = {b.index(): i for i, b in enumerate(self.carriers)}
        parent_joint = {j.child_body().index(): j for j in joints}
        held = {body.index(): key for key, body in scene.held_bodies.items()}

        pts: dict[object, list] = {}  # held key (None = always) -> [(carrier, p_C, radius)]
        self.slot = {}  # GeometryId of every moving robot geometry -> its row index
        self._held_geoms: dict = {}  # held key -> [(gid, carrier, X_CB, slot)]
        for gid in inspector.GetGeometryIds(_all_geometries(inspector), Role.kProximity):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            if body.model_instance() != scene.arm:
                continue
            b = body  # walk towards the world until a revolute joint's child
            while b.index() not in carrier_of:
                j = parent_joint.get(b.index())
                if j is None:
                    b = None
                    break
                b = j.parent_body()
            if b is None:
                continue  # welded to the world: static
            k = carrier_of[b.index()]
            X_CB = plant.CalcRelativeTransform(ctx, b.body_frame(), body.body_frame())
            key = held.get(body.index())
            slot = len(self.slot)  # this geometry's row in radii_by_geometry
            self.slot[gid] = slot
            if key is not None:  # held bricks may be reshaped per context (measured size)
                self._held_geoms.setdefault(key, []).append((gid, k, X_CB, slot))
                continue
            p_C, rad = _cover(inspector.GetShape(gid), X_CB @ inspector.GetPoseInFrame(gid),
                              inspector.GetName(gid))
            pts.setdefault(None, []).append((np.full(len(p_C), k), p_C, rad,
                                             np.full(len(p_C), slot)))
        self._base_parts = pts.get(None, [])
        self._sets = {}  # held key -> (signature of the held shapes, point set)
        # level of each robot geometry: 1 + index of the last joint that moves it (0: static)
        self.level = {}
        for gid in inspector.GetGeometryIds(_all_geometries(inspector), Role.kProximity):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            b = body
            while b.index() not in carrier_of:
                j = parent_joint.get(b.index()) if body.model_instance() == scene.arm else None
                if j is None:
                    b = None
                    break
                b = j.parent_body()
            self.level[gid] = 0 if b is None else carrier_of[b.index()] + 1
        # Axis point (homogeneous) and direction of joint i in its carrier i.
        self._axis_h = np.hstack([self.p_CJ, np.ones((6, 1))])

    def _carrier_poses(self, context=None) -> np.ndarray:
        """``X_WC`` of the six carriers as (6, 3, 4)."""
        ctx = self.scene.plant_context if context is None else context
        return np.array([self.plant.EvalBodyPoseInWorld(ctx, b).GetAsMatrix34()
                         for b in self.carriers])

    def radii(self, context=None, holding="active") -> np.ndarray:
        """``R_i`` [m] (6,) at the configuration in ``context`` (default: the scene's).

        ``holding``: the held-brick key whose geometry counts (default: ``scene.holding``).
        """
        return self.radii_by_carrier(context, holding)[0]

    def _point_set(self, key):
        """The point set of every moving geometry with the active held brick ``key``; the
        held brick's shape is read from the scene's current SceneGraph context (it may be
        reshaped to a measured size), the set rebuilt when it changed."""
        parts = list(self._base_parts)
        sig = ()
        if key is not None:
            insp = self.scene.scene_graph.get_query_output_port().Eval(
                self.scene.sg_context).inspector()
            for gid, k, X_CB, slot in self._held_geoms.get(key, []):
                shape = insp.GetShape(gid)
                X_BG = insp.GetPoseInFrame(gid)
                sig += (_shape_key(shape), tuple(X_BG.GetAsMatrix34().ravel()))
                parts.append((k, shape, X_CB @ X_BG, slot, insp.GetName(gid)))
        cached = self._sets.get(key)
        if cached is not None and cached[0] == sig:
            return cached[1]
        full = []
        for part in parts:
            if len(part) == 5:
                k, shape, X_CG, slot, name = part
                p_C, rad = _cover(shape, X_CG, name)
                full.append((np.full(len(p_C), k), p_C, rad, np.full(len(p_C), slot)))
            else:
                full.append(part)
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
        self._sets[key] = (sig, point_set)
        return point_set

    def _rho(self, context, holding):
        key = self.scene.holding if holding == "active" else holding
        carrier, H, rad, mask, groups, flat, starts, slots = self._point_set(key)
        X = self._carrier_poses(context)  # (6, 3, 4)
        P = (X.reshape(18, 4) @ H).ravel()[flat]  # (3, m) points in W
        o = X[:, :, 3] + (X[:, :, :3] @ self.p_CJ[:, :, None])[:, :, 0]  # (6, 3) on axis i
        a = (X[:, :, :3] @ self.a_C[:, :, None])[:, :, 0]  # (6, 3) unit direction of axis i
        # ρ² = |p − o|² − ((p − o)·a)², expanded (|a| = 1)
        along = a @ P - (o * a).sum(axis=1)[:, None]
        d2 = (P * P).sum(axis=0)[None, :] - 2.0 * (o @ P) + (o * o).sum(axis=1)[:, None]
        # + 1 µm: covers the rounding of the expanded form (|p|, |o| of a few metres)
        rho = np.where(mask, np.sqrt(np.maximum(d2 - along * along, 0.0)) + rad + 1e-6, 0.0)
        return rho, groups, starts, slots

    def radii_by_carrier(self, context=None, holding="active"
                         ) -> tuple[np.ndarray, np.ndarray]:
        """``(R (6,), Rc (6, 6))`` [m]: ``R_i`` over every moving geometry and ``Rc[k, i]``
        over the geometry of carrier ``k`` (moved by joints ``0..k``) only (0 for ``i > k``)."""
        rho, groups, _, _ = self._rho(context, holding)
        Rc = np.zeros((6, 6))
        for k, sl in enumerate(groups):
            if sl.stop > sl.start:
                Rc[k] = rho[:, sl].max(axis=1)
        return Rc.max(axis=0), Rc

    def radii_by_geometry(self, context=None, holding="active"
                          ) -> tuple[np.ndarray, np.ndarray]:
        """``(R (6,), Rg (n, 6))`` [m]: ``R_i`` over every moving geometry and ``Rg[s, i]``
        over the points of geometry ``s`` (row :attr:`slot` of its GeometryId) only (0 for
        joints that do not move it and for inactive held bricks)."""
        rho, _, starts, slots = self._rho(context, holding)
        Rg = np.zeros((len(self.slot), 6))
        Rg[slots] = np.maximum.reduceat(rho, starts, axis=1).T
        return rho.max(axis=1), Rg


def _shape_key(shape) -> tuple:
    from pydrake.geometry import Box, Capsule, Cylinder, Sphere

    if isinstance(shape, Box):
        return ("box", shape.width(), shape.depth(), shape.height())
    if isinstance(shape, (Cylinder, Capsule)):
        return (type(shape).__name__, shape.radius(), shape.length())
    if isinstance(shape, Sphere):
        return ("sphere", shape.radius())
    return (type(shape).__name__, id(shape))


def _cover(shape, X_CG: RigidTransform, name: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Points ``(m, 3)`` in the carrier frame C and radii ``(m,)`` [m] whose balls cover the
    geometry's extreme points for the distance to any line: a box's 8 corners (radius 0; the
    distance to a line is convex, so its maximum over the box is at a corner), a cylinder's
    or capsule's two end-cap centres with its radius, a sphere's centre and radius."""
    from pydrake.geometry import Box, Capsule, Cylinder, Sphere

    if isinstance(shape, Box):
        h = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                          for sz in (-1, 1)]) * h
        rad = np.zeros(8)
    elif isinstance(shape, (Cylinder, Capsule)):
        local = np.array([[0, 0, -shape.length() / 2], [0, 0, shape.length() / 2]])
        rad = np.full(2, shape.radius())
    elif isinstance(shape, Sphere):
        local = np.zeros((1, 3))
        rad = np.full(1, shape.radius())
    else:
        raise NotImplementedError(
            f"SweepBound: no point cover for {type(shape).__name__} ({name})")
    return (X_CG @ local.T).T, rad


def _all_geometries(inspector):
    from pydrake.geometry import GeometrySet

    return GeometrySet(list(inspector.GetAllGeometryIds()))


def sweep_displacement(V: np.ndarray, R: np.ndarray, r_static: np.ndarray | None = None
                       ) -> np.ndarray:
    """Displacement bound [m] for joint total variations ``V`` ``(..., 6)`` [rad] from a
    configuration with radii ``R`` (6,) [m] (module docstring):
    ``Σ V_i R_i / (1 − Σ_{i≤5} V_i)`` (inf when that sum is ≥ 1), or ``Σ V_i r_i`` with the
    configuration-independent ``r_static`` if smaller."""
    V = np.asarray(V, float)
    sigma = V[..., :5].sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tight = np.where(sigma < 1.0, (V @ R) / (1.0 - sigma), np.inf)
    if r_static is not None:
        tight = np.minimum(tight, V @ r_static)
    return tight


@dataclass
class PathChecker:
    """Collision/clearance checks of joint-space paths in one :class:`Scene`.

    ``tight``: advance with the configuration-dependent radii (:class:`SweepBound`) as well
    as the static :func:`joint_radii` (always at least as far, same guarantee); False uses
    the static radii only.
    """

    scene: Scene
    arm: ArmKinematics
    step: float = 0.002  # [m] max displacement between samples near obstacles
    far: float = 0.05  # [m] signed-distance query range
    tight: bool = True
    REFRESH = 0.1  # [m] re-evaluate the radii once the accumulated inflation exceeds this

    def __post_init__(self):
        self.radii = joint_radii(self.arm, tool_radius(self.scene))
        self.n_queries = 0
        self.sweep = SweepBound(self.scene) if self.tight else None

    def displacement(self, dq: np.ndarray) -> float:
        """Bound [m] on the travel of any robot point for a joint change ``dq`` (static radii,
        valid from any configuration)."""
        return float(np.abs(dq) @ self.radii)

    def check_config(self, q, required: float, ignore=frozenset()) -> CheckResult:
        c = self.scene.clearance(q, self.far, ignore)
        self.n_queries += 1
        d = c.distance if np.isfinite(c.distance) else self.far
        return CheckResult(min_clearance=c.distance, pair=(c.body_a, c.body_b), n_samples=1,
                           max_sample_displacement=0.0, required=required, ok=d >= required,
                           allowed_contacts=tuple(tuple(sorted(p)) for p in ignore))

    def _query_raw(self, q, ignore):
        """``(d, r, qo, combos)`` at ``q``: the closest unfiltered, not ignored pair within
        ``far`` (its distance ``d`` — inf if none — and ``SignedDistancePair`` ``r``, the
        pair :meth:`Scene.clearance` reports), the QueryObject, and ``combos``:
        ``(lo, hi, slot) -> smallest distance`` over the reported pairs whose geometry levels
        (:attr:`SweepBound.level`) are ``lo < hi``, ``slot`` being the distal (level ``hi``)
        geometry's row in :meth:`SweepBound.radii_by_geometry`."""
        qo, pairs = self.scene.distance_pairs(q, self.far, ignore)
        level = self.sweep.level.get
        slot = self.sweep.slot
        best_r, best_d = None, np.inf
        combos: dict = {}
        for r in pairs:
            d = r.distance
            ia, ib = r.id_A, r.id_B
            if d < best_d:
                best_r, best_d = r, d
            la, lb = level(ia, 0), level(ib, 0)
            if la != lb:
                key = (la, lb, slot[ib]) if la < lb else (lb, la, slot[ia])
                if d < combos.get(key, np.inf):
                    combos[key] = d
        return best_d, best_r, qo, combos

    def _query(self, q, ignore):
        """``(closest Clearance, combos)`` at ``q`` (see :meth:`_query_raw`)."""
        d, r, qo, combos = self._query_raw(q, ignore)
        return self.scene.clearance_of(qo, r), combos

    def check_polyline(self, path_q: np.ndarray, required: float, ignore=frozenset(),
                       stop_at_violation: bool = True) -> CheckResult:
        """Check a joint-space polyline ``(k, 6)`` (linear between its vertices).

        Conservative advancement along the polyline (see module docstring). The position on
        the polyline is ``t = k + f`` (segment ``k``, fraction ``f``); along it every bound is
        a cumulative sum that is linear within a segment, so the farthest admissible next
        sample is found by a search on those sums.

        With ``tight`` the next sample is the farther of (a) the static advancement
        (``Σ V_i r_i ≤ max(step, d_min − required)``) and (b) the nearest point where one
        of these per-pair budgets would be exceeded: every reported pair of geometry levels
        ``lo < hi`` (distance ``d``) keeps ``Σ_{lo ≤ i < hi} V_i Rg[g, i] / (1 − σ) ≤
        max(step, d − required)``, ``Rg[g]`` being the radii of the distal geometry ``g``
        alone (only the joints between the two bodies move one relative to the other; the
        derivation of the module docstring applied to that point set and those joints), and
        every unreported pair (distance > ``far``) keeps ``Σ_i V_i R_i / (1 − σ) ≤ far −
        required``. Pairs on one rigid carrier keep their distance. The radii are evaluated
        at a reference sample and reused for the following ones inflated by the travel bound
        accumulated since (``R_i(q) ≤ R_i(q_ref) + δ*(q_ref → q)``, step (2) of the
        derivation), re-evaluated once that inflation exceeds ``REFRESH`` [m].
        """
        path_q = np.asarray(path_q, float)
        if len(path_q) == 1:
            path_q = np.vstack([path_q, path_q])
        seg = np.diff(path_q, axis=0)
        nseg = len(seg)
        absseg = np.abs(seg)
        # per-segment increments of the cumulative sums, as Python floats (scalar walks)
        inc_static = (absseg @ self.radii).tolist()  # static displacement bound
        inc_sig = absseg[:, :5].sum(axis=1).tolist()  # σ (joints 1–5)
        inc_all = absseg.sum(axis=1).tolist()
        best = NO_CLEARANCE
        n = 0
        ok = True
        k, fr = 0, 0.0  # current sample: segment k, fraction fr
        cache = None
        inflate = 0.0  # [m] bound on the travel since the radii's reference sample
        b_far = self.far - required
        tight = self.sweep is not None
        step = self.step

        def walk(k, fr, budget, inc, inc_b=None, cb=0.0, cc=0.0):
            """The farthest ``(k, fr)`` with the Σ over the way of the per-segment slope
            ``inc[j] + cb inc_b[j] + cc inc_sig[j]`` ≤ ``budget``."""
            while k < nseg:
                sl = inc[k] if inc_b is None else inc[k] + cb * inc_b[k] + cc * inc_sig[k]
                avail = (1.0 - fr) * sl
                if budget <= avail:
                    return k, fr + budget / sl
                budget -= avail
                k, fr = k + 1, 0.0
            return nseg - 1, 1.0

        def span(inc, k0, f0, k1, f1):
            """Σ of the increments ``inc`` from ``(k0, f0)`` to ``(k1, f1)``."""
            if k0 == k1:
                return (f1 - f0) * inc[k0]
            return (1.0 - f0) * inc[k0] + sum(inc[k0 + 1:k1]) + f1 * inc[k1]

        def later(a, b):
            return a if (a[0], a[1]) >= (b[0], b[1]) else b

        def earlier(a, b):
            return a if (a[0], a[1]) <= (b[0], b[1]) else b

        while True:
            q = path_q[k] + fr * seg[k]
            if tight:
                d_raw, r, qo, combos = self._query_raw(q, ignore)
                if d_raw < best.distance:
                    best = self.scene.clearance_of(qo, r)
                d = d_raw if np.isfinite(d_raw) else self.far
            else:
                c = self.scene.clearance(q, self.far, ignore)
                if c.distance < best.distance:
                    best = c
                d = c.distance if np.isfinite(c.distance) else self.far
            n += 1
            if d < required:
                ok = False
                if stop_at_violation:
                    break
            if k == nseg - 1 and fr >= 1.0:
                break
            adv = max(step, d - required)
            nxt = walk(k, fr, adv, inc_static)
            if tight:
                if cache is None or inflate > self.REFRESH:
                    R, Rg = self.sweep.radii_by_geometry()
                    inflate = 0.0
                    # per pair of levels (None: every geometry): increments of Σ V_i R_i and
                    # of Σ V_i over its joints
                    cache = {None: ((absseg @ R).tolist(), inc_all)}
                rows = [(None, b_far)]
                for key, d_p in combos.items():
                    if key not in cache:
                        lo, hi, s = key
                        cache[key] = ((absseg[:, lo:hi] @ Rg[s, lo:hi]).tolist(),
                                      absseg[:, lo:hi].sum(axis=1).tolist())
                    rows.append((key, max(step, d_p - required)))
                t_tight = (nseg - 1, 1.0)
                for key, budget in rows:
                    incR, incS = cache[key]
                    # Σ_S V_i (R_i + inflation) ≤ budget (1 − σ)
                    t_tight = earlier(t_tight, walk(k, fr, budget, incR, incS, inflate, budget))
                t_new = later(nxt, t_tight)
                # travel bound of this step (static or tight, whichever is smaller)
                step_bound = span(inc_static, k, fr, *t_new)
                dsig = span(inc_sig, k, fr, *t_new)
                if dsig < 1.0:
                    incR = cache[None][0]
                    num = span(incR, k, fr, *t_new) + inflate * span(inc_all, k, fr, *t_new)
                    step_bound = min(step_bound, num / (1.0 - dsig))
                inflate += step_bound
                nxt = t_new
            k, fr = nxt
            if fr >= 1.0 and k < nseg - 1:
                k, fr = k + 1, 0.0
        self.n_queries += n
        return CheckResult(
            min_clearance=best.distance, pair=(best.body_a, best.body_b), n_samples=n,
            max_sample_displacement=self.step, required=required, ok=ok,
            allowed_contacts=tuple(tuple(sorted(p)) for p in ignore))
