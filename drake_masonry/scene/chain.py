"""The robot arm's revolute chain in a scene's plant: the carrier and level of every robot
collision geometry, its bodies of revolution about joint axes, and the robot pairs whose
distance is the same at every configuration.

Frames: W world, P the parent body of a joint, C carrier (the child body of a revolute arm
joint), G a collision geometry. Units: metres, radians.

A geometry's *level* is 1 + the index of the last revolute joint that moves it (0: moved by
none, e.g. the base link, the cell and the bricks). A pair of geometries at levels
``lo < hi`` changes its distance only through joints ``lo ≤ i < hi``; :meth:`ArmChain.pair_range`
drops joint ``lo`` when the proximal geometry is a body of revolution about its axis and
joint ``hi − 1`` when the distal one is (the argument is in the module docstring of
:mod:`drake_masonry.scene.sweep`). A pair of robot geometries left with no joint keeps its
distance at every configuration (:meth:`ArmChain.fixed_pairs`).

**Carrier poses in closed form** (:meth:`ArmChain.carrier_poses`). Joint ``k`` joins the
frame ``F_k`` fixed in carrier ``C_{k−1}`` (in W for ``k = 0``: the robot's base, on the
track's carriage if there is one) to the frame ``M_k`` fixed in carrier ``C_k`` by the
rotation ``R_k(q_k) = I + sin q_k K_k + (1 − cos q_k) K_k²`` about the unit axis ``a_k``
(``K_k`` its cross-product matrix; Rodrigues), so with the constant ``A_k = X_{C_{k−1}F_k}``
and ``B_k = X_{M_k C_k}`` (4 × 4)

    ``X_WC_k = X_WC_{k−1} (A_k B_k + sin q_k A_k K_k B_k + (1 − cos q_k) A_k K_k² B_k)``,

the plant's own kinematics (agreeing with ``EvalBodyPoseInWorld`` to rounding), vectorised
over configurations.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    CollisionFilterDeclaration,
    Cylinder,
    GeometrySet,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.tree import RevoluteJoint

from drake_masonry.scene.exact import certify

AXIS_TOL = 1e-12  # [m], [rad]: a shape's axis lies on a joint axis
_LEAST: dict = {}  # model key -> (name, name, joint, within) -> least distance [m]


class ArmChain:
    """The six revolute joints of the model instance ``arm`` of ``plant`` and the levels and
    bodies of revolution of every proximity geometry registered with ``scene_graph``."""

    def __init__(self, plant, scene_graph, arm, held_body=None):
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(arm)]
        revolute = sorted((j for j in joints if isinstance(j, RevoluteJoint)),
                          key=lambda j: j.position_start())
        if len(revolute) != 6:
            raise ValueError(f"ArmChain: expected 6 revolute arm joints, got {len(revolute)}")
        self.plant, self.joints = plant, revolute
        self.carriers = [j.child_body() for j in revolute]
        self._carrier_of = {b.index(): i for i, b in enumerate(self.carriers)}
        self._parent_joint = {j.child_body().index(): j for j in joints}
        self.ctx = ctx = plant.CreateDefaultContext()
        # Joint axis i in its child body's frame C: point p_CJ and unit direction a_C.
        self.p_CJ = np.empty((6, 3))
        self.a_C = np.empty((6, 3))
        for i, j in enumerate(revolute):
            X_CJ = j.frame_on_child().CalcPose(ctx, j.child_body().body_frame())
            self.p_CJ[i] = X_CJ.translation()
            a = X_CJ.rotation().multiply(np.asarray(j.revolute_axis(), float))
            self.a_C[i] = a / np.linalg.norm(a)
        self.joint_terms = self._joint_terms(plant, ctx, revolute)
        self.inspector = inspector = scene_graph.model_inspector()
        self.level = {}  # GeometryId -> 1 + index of the last joint that moves it (0: static)
        self.carrier_body = {}  # GeometryId of the robot -> its carrier (None: static)
        # GeometryId of the robot -> (turns about the axis of the joint after it, of the one
        # before it)
        self.revolves = {}
        self._held = None if held_body is None else held_body.index()
        all_ids = GeometrySet(list(inspector.GetAllGeometryIds()))
        for gid in inspector.GetGeometryIds(all_ids, Role.kProximity):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            carrier = self.carrier(body) if body.model_instance() == arm else None
            self.level[gid] = 0 if carrier is None else self._carrier_of[carrier.index()] + 1
            if body.model_instance() == arm:
                self.carrier_body[gid] = carrier
                self.revolves[gid] = self._revolves(gid, body, self.level[gid])

    def _joint_terms(self, plant, ctx, revolute) -> np.ndarray:
        """``(6, 3, 4, 4)``: ``A_k B_k``, ``A_k K_k B_k``, ``A_k K_k² B_k`` of every joint (module
        docstring), ``A_0`` taken as the identity (the base pose is applied apart); also sets
        :attr:`joint_frames` ``(A (6, 4, 4), B (6, 4, 4), a (6, 3))``."""
        terms = np.empty((6, 3, 4, 4))
        frames = (np.empty((6, 4, 4)), np.empty((6, 4, 4)), np.empty((6, 3)))
        for k, j in enumerate(revolute):
            parent = plant.world_frame() if k == 0 else self.carriers[k - 1].body_frame()
            if k > 0 and self.carrier(j.parent_body()).index() != self.carriers[k - 1].index():
                raise ValueError(f"ArmChain: joint {j.name()} is not carried by the joint before")
            A = np.eye(4) if k == 0 else plant.CalcRelativeTransform(
                ctx, parent, j.frame_on_parent()).GetAsMatrix4()
            B = j.frame_on_child().CalcPoseInBodyFrame(ctx).inverse().GetAsMatrix4()
            a = np.asarray(j.revolute_axis(), float)
            a = a / np.linalg.norm(a)
            K = np.zeros((4, 4))
            K[:3, :3] = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
            terms[k] = [A @ B, A @ K @ B, A @ K @ K @ B]
            frames[0][k], frames[1][k], frames[2][k] = A, B, a
        self.joint_frames = frames
        return terms

    def base_pose(self, plant_context) -> np.ndarray:
        """``X_WF_0`` (4, 4): the frame on the parent of joint 1 in W at ``plant_context``
        (its track position; the arm's joints do not move it)."""
        return self.joints[0].frame_on_parent().CalcPoseInWorld(plant_context).GetAsMatrix4()

    def carrier_poses(self, Q: np.ndarray, X_WF0: np.ndarray) -> np.ndarray:
        """``X_WC`` (n, 6, 3, 4) of the six carriers at the arm configurations ``Q`` (n, 6)
        [rad], the parent frame of joint 1 at ``X_WF0`` (4, 4) (:meth:`base_pose`)."""
        Q = np.asarray(Q, float).reshape(-1, 6)
        s, c = np.sin(Q)[:, :, None, None], 1.0 - np.cos(Q)[:, :, None, None]
        T0, T1, T2 = self.joint_terms[:, 0], self.joint_terms[:, 1], self.joint_terms[:, 2]
        M = T0 + s * T1 + c * T2  # (n, 6, 4, 4): X_{C_{k−1} C_k}
        out = np.empty((len(Q), 6, 4, 4))
        out[:, 0] = X_WF0 @ M[:, 0]
        for k in range(1, 6):
            np.matmul(out[:, k - 1], M[:, k], out=out[:, k])
        return out[:, :, :3]

    def carrier(self, body):
        """The carrier of ``body`` (walking towards the world to the first child of a revolute
        arm joint), or None for a body welded to the world."""
        b = body
        while b.index() not in self._carrier_of:
            j = self._parent_joint.get(b.index())
            if j is None:
                return None
            b = j.parent_body()
        return b

    def _revolves(self, gid, body, level: int) -> tuple[bool, bool]:
        """``(after, before)``: whether the robot geometry ``gid`` (on ``body``, at ``level``)
        is a body of revolution about the axis of joint ``level`` (the first joint after it,
        when that joint's parent body carries it) and about the axis of joint ``level − 1``
        (the last joint that moves it) — :func:`turns_about`."""
        plant, ctx = self.plant, self.ctx
        shape, X_BG = self.inspector.GetShape(gid), self.inspector.GetPoseInFrame(gid)
        after = before = False
        if level < 6:
            j = self.joints[level]
            P = j.parent_body()
            if P.index() in {b.index() for b in plant.GetBodiesWeldedTo(body)}:
                X_PJ = j.frame_on_parent().CalcPoseInBodyFrame(ctx)
                X_PG = plant.CalcRelativeTransform(ctx, P.body_frame(), body.body_frame()) @ X_BG
                a_P = X_PJ.rotation().multiply(np.asarray(j.revolute_axis(), float))
                after = turns_about(shape, X_PG, X_PJ.translation(), a_P)
        if level > 0:
            C = self.carriers[level - 1]
            X_CG = plant.CalcRelativeTransform(ctx, C.body_frame(), body.body_frame()) @ X_BG
            before = turns_about(shape, X_CG, self.p_CJ[level - 1], self.a_C[level - 1])
        return after, before

    def pair_range(self, id_A, id_B) -> tuple[int, int, object]:
        """``(lo, hi, distal)``: the pair's distance changes only through joints
        ``lo ≤ i < hi`` (none if ``lo ≥ hi``); ``distal`` is the GeometryId of the geometry at
        the higher level (module docstring)."""
        la, lb = self.level.get(id_A, 0), self.level.get(id_B, 0)
        (lo, prox), (hi, dist) = sorted(((la, id_A), (lb, id_B)), key=lambda t: t[0])
        lo += self.revolves.get(prox, (False, False))[0]
        hi -= self.revolves.get(dist, (False, False))[1]
        return lo, hi, dist

    def _robot_pairs(self) -> list[tuple]:
        """``(id_A, id_B)`` (``id_A < id_B``) of every pair of robot geometries that SceneGraph
        does not filter, the held brick left out (its shape changes with the brick held)."""
        ids = sorted((g for g in self.revolves
                      if self.plant.GetBodyFromFrameId(self.inspector.GetFrameId(g)).index()
                      != self._held), key=lambda g: g.get_value())
        return [(a, b) for i, a in enumerate(ids) for b in ids[i + 1:]
                if not self.inspector.CollisionFiltered(a, b)]

    def fixed_pairs(self) -> list[tuple]:
        """``(id_A, id_B)`` (``id_A < id_B``) of every unfiltered pair of robot geometries (not
        the held brick) whose distance is the same at every configuration (no joint left by
        :meth:`pair_range`)."""
        return [(a, b) for a, b in self._robot_pairs()
                if self.pair_range(a, b)[0] >= self.pair_range(a, b)[1]]

    def one_joint_pairs(self) -> list[tuple]:
        """``(id_A, id_B, j)`` of every unfiltered pair of robot geometries (not the held
        brick) whose distance changes only through joint ``j`` (:meth:`pair_range` leaves that
        joint alone) and whose distal geometry is carried by that joint's child: its distance
        is a function of ``q_j`` alone, whose rate is at most :meth:`turn_radius` per radian."""
        out = []
        for a, b in self._robot_pairs():
            lo, hi, distal = self.pair_range(a, b)
            if hi - lo == 1 and self.level[distal] == hi:
                out.append((a, b, lo))
        return out

    def turn_radius(self, gid, j: int) -> float:
        """The largest distance [m] from the axis of joint ``j`` of the geometry ``gid``
        carried by that joint's child (:func:`cover_points`): the speed [m/s] of its fastest
        point per rad/s of joint ``j``, and so a bound on the rate [m/rad] of the distance of
        a pair that only joint ``j`` moves apart."""
        body = self.plant.GetBodyFromFrameId(self.inspector.GetFrameId(gid))
        X_CB = self.plant.CalcRelativeTransform(self.ctx, self.carriers[j].body_frame(),
                                                body.body_frame())
        p_C, rad = cover_points(self.inspector.GetShape(gid),
                                X_CB @ self.inspector.GetPoseInFrame(gid),
                                self.inspector.GetName(gid))
        arm = np.linalg.norm(np.cross(p_C - self.p_CJ[j], self.a_C[j]), axis=1)
        return float(np.max(arm + rad))


class PairProbe:
    """The certified distance [m] of a pair of geometries at an arm configuration ``q`` (6,)
    [rad] (:func:`~drake_masonry.scene.exact.certify`: never above the true one, within
    ``CERT_TOL`` of it), in a context of its own of ``diagram`` (made on the first call: the
    collision filters are the model's then)."""

    def __init__(self, diagram, plant, scene_graph, arm):
        self._parts = (diagram, plant, scene_graph, arm)
        self._contexts = None

    def __call__(self, q, a, b) -> float:
        diagram, plant, scene_graph, arm = self._parts
        if self._contexts is None:
            ctx = diagram.CreateDefaultContext()
            self._contexts = (ctx, plant.GetMyContextFromRoot(ctx),
                              scene_graph.GetMyContextFromRoot(ctx))
        _, plant_ctx, sg_ctx = self._contexts
        plant.SetPositions(plant_ctx, arm, q)
        qo = scene_graph.get_query_output_port().Eval(sg_ctx)
        return certify(qo, qo.ComputeSignedDistancePairClosestPoints(a, b)).distance

    def along(self, a, b, j: int):
        """``f(θ)``: the certified distance [m] of the pair ``a``, ``b`` with joint ``j`` at
        ``θ`` [rad] and the other joints at 0 (a pair of one joint: they do not change it)."""
        def at(theta: float) -> float:
            q = np.zeros(6)
            q[j] = theta
            return self(q, a, b)
        return at


def exclude_fixed_pairs(probe: PairProbe, scene_graph, chain: ArmChain, floor: float,
                        within: float = 0.05, n: int = 16, model_key: str | None = None
                        ) -> tuple[list[tuple], list[tuple]]:
    """``(excluded, others)``: ``excluded`` the ``(id_A, id_B, distance [m], joint)`` of the
    robot pairs now excluded from SceneGraph's queries (model filter: every context created
    afterwards), each reported at one distance:

    * every pair of :meth:`ArmChain.fixed_pairs` that keeps apart (distance > 0), ``joint``
      None: its smallest certified distance (``probe``, :class:`PairProbe`) at ``n``
      configurations drawn with a fixed seed (the true distance is the same at every
      configuration; SceneGraph's own cylinder distances err long);
    * every pair of :meth:`ArmChain.one_joint_pairs` whose distance stays at least ``floor``
      [m] at every angle of its joint and comes within ``within`` [m] (the query range; a
      pair farther at every angle is never computed anyway) (:func:`least_distance`): that
      lower bound, and the joint. Its true distance is never below the distance reported,
      and that is at least ``floor`` — the largest clearance any check of the cell
      requires — so it can fail no check and needs no sampling budget
      (:mod:`drake_masonry.scene.sweep`).

    ``others``: ``(id_A, id_B, joint, least distance [m])`` of the other pairs of
    :meth:`ArmChain.one_joint_pairs` (still queried; :class:`~drake_masonry.scene.angles.
    AngleBounds`). The bounds depend on the arm and tool models alone: with ``model_key`` (a
    text naming both) they are computed once per process."""
    pairs = chain.fixed_pairs()
    dist = np.full(len(pairs), np.inf)
    for q in np.random.default_rng(0).uniform(-np.pi, np.pi, (n, 6)):
        dist = np.minimum(dist, [probe(q, a, b) for a, b in pairs])
    out = [(a, b, float(d), None) for (a, b), d in zip(pairs, dist, strict=True) if d > 0.0]
    others = []
    name = chain.inspector.GetName
    known = _LEAST.setdefault(model_key, {}) if model_key is not None else {}
    for a, b, j in chain.one_joint_pairs():
        distal = b if chain.level[b] > chain.level[a] else a
        key = (name(a), name(b), j, within)
        if key not in known:
            known[key] = least_distance(probe.along(a, b, j), chain.turn_radius(distal, j),
                                        beyond=within)
        if floor <= known[key] < within:
            out.append((a, b, known[key], j))
        else:
            others.append((a, b, j, known[key]))
    declaration = CollisionFilterDeclaration()
    for a, b, _, _ in out:
        declaration.ExcludeBetween(GeometrySet(a), GeometrySet(b))
    scene_graph.collision_filter_manager().Apply(declaration)
    return out, others


def least_distance(distance_at, rate: float, n: int = 24, tol: float = 3e-4,
                   beyond: float = np.inf, max_calls: int = 2000) -> float:
    """A lower bound [m] on ``min f(θ)`` over ``θ ∈ [−π, π]`` of a distance ``f`` whose rate is
    at most ``rate`` [m/rad], from ``distance_at(θ) ≤ f(θ)`` (certified values): on an
    interval ``[a, b]`` with values ``f_a``, ``f_b`` the function stays above both cones
    ``f_a − rate (θ − a)`` and ``f_b − rate (b − θ)``, so above ``(f_a + f_b − rate (b −
    a)) / 2``. Starting from ``n`` intervals, every interval whose bound is more than ``tol``
    [m] below the smallest value seen, and below ``beyond`` [m], is halved (at most
    ``max_calls`` evaluations); the result is the smallest bound of the intervals kept,
    within ``tol`` of the smallest value when the budget suffices and that is below
    ``beyond``."""
    theta = np.linspace(-np.pi, np.pi, n + 1)
    f = [distance_at(t) for t in theta]
    best, calls, lower = min(f), len(f), np.inf
    stack = [(theta[k], theta[k + 1], f[k], f[k + 1]) for k in range(n)]
    while stack:
        a, b, fa, fb = stack.pop()
        bound = 0.5 * (fa + fb - rate * (b - a))
        if bound >= min(best - tol, beyond) or calls >= max_calls:
            lower = min(lower, bound)
            continue
        m = 0.5 * (a + b)
        fm = distance_at(m)
        best, calls = min(best, fm), calls + 1
        stack += [(a, m, fa, fm), (m, b, fm, fb)]
    return float(min(lower, best))


def turns_about(shape, X_FG: RigidTransform, p_F: np.ndarray, a_F: np.ndarray) -> bool:
    """True if ``shape`` at pose ``X_FG`` is a body of revolution about the line through
    ``p_F`` (3,) [m] with unit direction ``a_F`` (3,) (all in one frame F): a sphere centred
    on it, a cylinder or capsule whose axis (G's z) lies on it — to ``AXIS_TOL``."""
    if not isinstance(shape, (Sphere, Cylinder, Capsule)):
        return False
    c = X_FG.translation() - p_F
    on_line = np.linalg.norm(np.cross(c, a_F)) <= AXIS_TOL
    if isinstance(shape, Sphere):
        return bool(on_line)
    z_F = X_FG.rotation().matrix()[:, 2]
    return bool(on_line and np.linalg.norm(np.cross(z_F, a_F)) <= AXIS_TOL)


def cover_points(shape, X_CG: RigidTransform, name: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Points ``(m, 3)`` in the carrier frame C and radii ``(m,)`` [m] whose balls cover the
    geometry's extreme points for the distance to any line: a box's 8 corners (radius 0; the
    distance to a line is convex, so its maximum over the box is at a corner), a cylinder's
    or capsule's two end-cap centres with its radius, a sphere's centre and radius."""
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
        raise TypeError(f"SweepBound covers boxes, cylinders, capsules and spheres, not "
                        f"{type(shape).__name__} ({name})")
    return (X_CG @ local.T).T, rad
