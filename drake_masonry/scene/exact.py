"""Certified distances of convex pairs with a cylinder or capsule (SceneGraph's can err long).

Frames: W world, A and B the two geometries' frames (Drake's: a cylinder's or capsule's axis is
its z). Units: metres.

SceneGraph computes the distance of a pair with a cylinder or capsule (but a sphere pair) by
FCL's GJK, which stops at an upper bound that may be far from the distance: on the UR10e's own
cylinders it returned 54.5 mm for a pair 20.0 mm apart (``docs/safety.md``).
Every convex pair has a certificate of its distance: for any unit ``n`` the slab between the
planes ``n·p = h_A(n)`` and ``n·p = −h_B(−n)`` separates A from B, so

    ``d(A, B) ≥ −h_A(n) − h_B(−n)``   (``h_G(n) = max_{p ∈ G} n·p``: G's support function),

with equality when ``n`` is the direction between the two closest points. :func:`certify`
evaluates this bound in the direction of SceneGraph's witness points; where it is within
:data:`CERT_TOL` of SceneGraph's distance (the true one lies between the two) the pair is
reported at the bound, otherwise it is solved again as a second-order cone program (Clarabel
through Drake's ``MathematicalProgram``, :func:`exact_distance`) and reported at that
program's bound. Either way the distance reported is never above the true one, and within
:data:`CERT_TOL` of it (within 1 µm after the cone program).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, SignedDistancePair, Sphere
from pydrake.math import RigidTransform
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

CERT_TOL = 1e-5  # [m] largest gap between SceneGraph's distance and its certificate accepted
_SOLVER_TOL = 1e-14  # Clarabel's feasibility and duality-gap tolerances (points to ~1e-8 m)
_CERTIFIED = (Box, Capsule, Cylinder, Sphere)  # shapes with a closed-form support function
_ROUND = (Capsule, Cylinder)  # shapes whose SceneGraph distance needs a certificate
_BOX, _SPHERE, _CYLINDER, _CAPSULE = range(4)  # kinds of :func:`shape_params`


def support(shape, X_WG: RigidTransform, n_W: np.ndarray) -> float:
    """``h_G(n) = max_{p ∈ G} n·p`` [m] of a Box, Cylinder, Capsule or Sphere at ``X_WG``
    along ``n_W`` (3,) (a unit vector in W)."""
    X = X_WG.GetAsMatrix34()
    return _support(shape_params(shape), X[:, :3], X[:, 3], n_W)


def shape_params(shape) -> tuple[int, tuple]:
    """``(kind, dimensions)`` of a Box (half sizes), Sphere (radius), Cylinder or Capsule
    (radius, half length) [m], as :func:`support` evaluates them."""
    if isinstance(shape, Box):
        return _BOX, (0.5 * shape.width(), 0.5 * shape.depth(), 0.5 * shape.height())
    if isinstance(shape, Sphere):
        return _SPHERE, (shape.radius(),)
    if isinstance(shape, Cylinder):
        return _CYLINDER, (shape.radius(), 0.5 * shape.length())
    if isinstance(shape, Capsule):
        return _CAPSULE, (shape.radius(), 0.5 * shape.length())
    raise TypeError(f"support: no support function for {shape}")


def _support(params: tuple, R: np.ndarray, c: np.ndarray, n_W: np.ndarray) -> float:
    """:func:`support` of the shape ``params`` (:func:`shape_params`) with ``R_WG`` (3, 3)
    and ``p_WG`` (3,) [m] along the unit ``n_W`` (3,)."""
    kind, dims = params
    x, y, z = (R.T @ n_W).tolist()  # n in G
    h = float(n_W @ c)
    if kind == _BOX:
        return h + abs(x) * dims[0] + abs(y) * dims[1] + abs(z) * dims[2]
    if kind == _SPHERE:
        return h + dims[0]
    h += dims[1] * abs(z)
    if kind == _CYLINDER:
        return h + dims[0] * math.hypot(x, y)
    return h + dims[0] * math.sqrt(x * x + y * y + z * z)  # capsule


def lower_bound(shape_A, X_WA: RigidTransform, shape_B, X_WB: RigidTransform,
                n_W: np.ndarray) -> float:
    """The separating-slab bound ``−h_A(n) − h_B(−n)`` [m] on the distance of A and B, for a
    unit ``n_W`` (3,) pointing from A towards B (a lower bound for every ``n``)."""
    return -support(shape_A, X_WA, n_W) - support(shape_B, X_WB, -n_W)


def _add_shape(prog: MathematicalProgram, shape, X_WG: RigidTransform, name: str) -> np.ndarray:
    """A point variable ``p_W`` (3,) of ``prog`` constrained to ``shape`` at ``X_WG``."""
    p = prog.NewContinuousVariables(3, name)
    R, c = X_WG.rotation().matrix(), X_WG.translation()
    A, b = R.T, -R.T @ c  # p_G = A p_W + b
    if isinstance(shape, Box):
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        for k in range(3):
            prog.AddLinearConstraint(_row(A[k], p), -half[k] - b[k], half[k] - b[k])
        return p
    if isinstance(shape, Sphere):
        prog.AddLorentzConeConstraint(np.vstack([np.zeros(3), A]),
                                      np.concatenate([[shape.radius()], b]), p)
        return p
    half = 0.5 * shape.length()
    if isinstance(shape, Cylinder):  # |z_G| ≤ L/2, ‖(x_G, y_G)‖ ≤ r
        prog.AddLinearConstraint(_row(A[2], p), -half - b[2], half - b[2])
        prog.AddLorentzConeConstraint(np.vstack([np.zeros(3), A[:2]]),
                                      np.concatenate([[shape.radius()], b[:2]]), p)
        return p
    # Capsule: p = c + s z_W + v with |s| ≤ L/2, ‖v‖ ≤ r
    s = prog.NewContinuousVariables(1, name + "_s")
    prog.AddBoundingBoxConstraint(-half, half, s)
    M = np.zeros((4, 4))
    M[1:, :3], M[1:, 3] = np.eye(3), -R[:, 2]
    prog.AddLorentzConeConstraint(M, np.concatenate([[shape.radius()], -c]),
                                  np.concatenate([p, s]))
    return p


def _row(a: np.ndarray, p: np.ndarray):
    """The linear expression ``a · p`` of a row ``a`` (3,) and variables ``p`` (3,), built term
    by term: a constraint given as an expression keeps pydrake from importing scipy.sparse
    (0.1 CPU s) for the matrix overloads, and numpy's object-array product from reporting the
    floating-point flags of Drake's symbolic code."""
    return float(a[0]) * p[0] + float(a[1]) * p[1] + float(a[2]) * p[2]


def exact_distance(shape_A, X_WA: RigidTransform, shape_B, X_WB: RigidTransform
                   ) -> tuple[float, np.ndarray, np.ndarray]:
    """``(d, p_WCa, p_WCb)``: the distance [m] of two convex shapes (Box, Cylinder, Capsule,
    Sphere) and closest points in W, from the cone program ``min ‖p_a − p_b‖`` over
    ``p_a ∈ A, p_b ∈ B`` (Clarabel). ``d`` is the separating-slab bound in the direction of
    the solution's points (:func:`lower_bound`), so never above the distance; 0 when the
    shapes touch or overlap (the depth is not computed)."""
    prog = MathematicalProgram()
    p_a, p_b = _add_shape(prog, shape_A, X_WA, "a"), _add_shape(prog, shape_B, X_WB, "b")
    t = prog.NewContinuousVariables(1, "t")
    M = np.zeros((4, 7))
    M[0, 0], M[1:, 1:4], M[1:, 4:] = 1.0, np.eye(3), -np.eye(3)
    prog.AddLorentzConeConstraint(M, np.zeros(4), np.concatenate([t, p_a, p_b]))
    prog.AddLinearCost([1.0], 0.0, t)
    options = SolverOptions()
    for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        options.SetOption(ClarabelSolver.id(), key, _SOLVER_TOL)
    result = ClarabelSolver().Solve(prog, None, options)
    if not result.is_success():
        raise RuntimeError(f"exact_distance: Clarabel failed ({result.get_solution_result()})")
    a, b = result.GetSolution(p_a), result.GetSolution(p_b)
    gap = float(np.linalg.norm(b - a))
    if gap <= CERT_TOL:
        return 0.0, a, b
    return max(0.0, lower_bound(shape_A, X_WA, shape_B, X_WB, (b - a) / gap)), a, b


def needs_certificate(shape_A, shape_B) -> bool:
    """True for the pairs whose SceneGraph distance :func:`certify` checks: both shapes Box,
    Cylinder or Capsule and one a Cylinder or Capsule (SceneGraph's sphere pairs are
    closed-form)."""
    shapes = (shape_A, shape_B)
    return (all(isinstance(s, _CERTIFIED) for s in shapes)
            and any(isinstance(s, _ROUND) for s in shapes)
            and not any(isinstance(s, Sphere) for s in shapes))


class CertifiedPair(NamedTuple):
    """A ``SignedDistancePair`` at its certified distance (the same fields: witness points
    ``p_ACa``, ``p_BCb`` (3,) [m] in the geometries' frames, ``distance`` [m], ``nhat_BA_W``
    (3,)), as :func:`certify` returns it."""

    id_A: object
    id_B: object
    p_ACa: np.ndarray
    p_BCb: np.ndarray
    distance: float
    nhat_BA_W: np.ndarray


def certify(query_object, pair: SignedDistancePair, params: dict | None = None
            ) -> SignedDistancePair | CertifiedPair:
    """``pair`` (from ``query_object``) unchanged if no certificate is needed
    (:func:`needs_certificate`) or it penetrates (distance ≤ 0); else the pair at its
    separating-slab bound (SceneGraph's closest points) when that bound is within
    :data:`CERT_TOL` of SceneGraph's distance, otherwise at :func:`exact_distance` (with that
    program's closest points), as a :class:`CertifiedPair`. The distance returned is never
    above the true one.

    ``params``: a cache GeometryId → :func:`shape_params` of the round shapes (cylinders,
    capsules, spheres), kept by the caller across the queries of one scene; boxes are read
    from the query's inspector every time (a scene reshapes its brick boxes in place)."""
    if pair.distance <= 0.0:
        return pair
    inspector = query_object.inspector()
    pa = _params_of(inspector, pair.id_A, params)
    pb = _params_of(inspector, pair.id_B, params)
    kinds = (pa[0], pb[0])
    if -1 in kinds or _SPHERE in kinds or not (_CYLINDER in kinds or _CAPSULE in kinds):
        return pair  # certified (needs_certificate): a box with a round one, or two round
    X_WA = query_object.GetPoseInWorld(pair.id_A).GetAsMatrix34()
    X_WB = query_object.GetPoseInWorld(pair.id_B).GetAsMatrix34()
    R_A, c_A, R_B, c_B = X_WA[:, :3], X_WA[:, 3], X_WB[:, :3], X_WB[:, 3]
    gap = (R_B @ pair.p_BCb + c_B) - (R_A @ pair.p_ACa + c_A)
    n_W = gap / math.sqrt(float(gap @ gap))
    d = -_support(pa, R_A, c_A, n_W) - _support(pb, R_B, c_B, -n_W)
    if pair.distance - d <= CERT_TOL:
        return CertifiedPair(pair.id_A, pair.id_B, pair.p_ACa, pair.p_BCb, d, pair.nhat_BA_W)
    X_A, X_B = RigidTransform(X_WA), RigidTransform(X_WB)
    d, p_WCa, p_WCb = exact_distance(inspector.GetShape(pair.id_A), X_A,
                                     inspector.GetShape(pair.id_B), X_B)
    gap = p_WCa - p_WCb
    nhat = gap / np.linalg.norm(gap) if d > 0.0 else pair.nhat_BA_W
    return CertifiedPair(pair.id_A, pair.id_B, X_A.inverse() @ p_WCa, X_B.inverse() @ p_WCb,
                         d, nhat)


def _params_of(inspector, geometry_id, params: dict | None) -> tuple:
    """:func:`shape_params` of a geometry (``(-1, ())`` for a shape without a support
    function), round shapes cached in ``params`` (:func:`certify`)."""
    got = None if params is None else params.get(geometry_id)
    if got is not None:
        return got
    shape = inspector.GetShape(geometry_id)
    if not isinstance(shape, _CERTIFIED):
        return -1, ()
    got = shape_params(shape)
    if params is not None and got[0] != _BOX:
        params[geometry_id] = got
    return got
