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

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, SignedDistancePair, Sphere
from pydrake.math import RigidTransform
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

CERT_TOL = 1e-5  # [m] largest gap between SceneGraph's distance and its certificate accepted
_SOLVER_TOL = 1e-14  # Clarabel's feasibility and duality-gap tolerances (points to ~1e-8 m)
_CERTIFIED = (Box, Capsule, Cylinder, Sphere)  # shapes with a closed-form support function
_ROUND = (Capsule, Cylinder)  # shapes whose SceneGraph distance needs a certificate


def support(shape, X_WG: RigidTransform, n_W: np.ndarray) -> float:
    """``h_G(n) = max_{p ∈ G} n·p`` [m] of a Box, Cylinder, Capsule or Sphere at ``X_WG``
    along ``n_W`` (3,) (a unit vector in W)."""
    R, c = X_WG.rotation().matrix(), X_WG.translation()
    n_G = R.T @ n_W
    h = float(n_W @ c)
    if isinstance(shape, Box):
        return h + 0.5 * float(np.abs(n_G) @ [shape.width(), shape.depth(), shape.height()])
    if isinstance(shape, Sphere):
        return h + shape.radius()
    h += 0.5 * shape.length() * abs(n_G[2])
    if isinstance(shape, Cylinder):
        return h + shape.radius() * float(np.hypot(n_G[0], n_G[1]))
    if isinstance(shape, Capsule):
        return h + shape.radius() * float(np.linalg.norm(n_G))
    raise TypeError(f"support: no support function for {shape}")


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
        prog.AddLinearConstraint(A, -half - b, half - b, p)
        return p
    if isinstance(shape, Sphere):
        prog.AddLorentzConeConstraint(np.vstack([np.zeros(3), A]),
                                      np.concatenate([[shape.radius()], b]), p)
        return p
    half = 0.5 * shape.length()
    if isinstance(shape, Cylinder):  # |z_G| ≤ L/2, ‖(x_G, y_G)‖ ≤ r
        prog.AddLinearConstraint(A[2:], [-half - b[2]], [half - b[2]], p)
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


def certify(query_object, pair: SignedDistancePair) -> SignedDistancePair:
    """``pair`` (from ``query_object``) unchanged if no certificate is needed
    (:func:`needs_certificate`) or it penetrates (distance ≤ 0); else the pair at its
    separating-slab bound (SceneGraph's closest points) when that bound is within
    :data:`CERT_TOL` of SceneGraph's distance, otherwise at :func:`exact_distance` (with that
    program's closest points). The distance returned is never above the true one."""
    inspector = query_object.inspector()
    shape_A, shape_B = inspector.GetShape(pair.id_A), inspector.GetShape(pair.id_B)
    if pair.distance <= 0.0 or not needs_certificate(shape_A, shape_B):
        return pair
    X_WA, X_WB = query_object.GetPoseInWorld(pair.id_A), query_object.GetPoseInWorld(pair.id_B)
    p_WCa, p_WCb = X_WA @ pair.p_ACa, X_WB @ pair.p_BCb
    n_W = (p_WCb - p_WCa) / np.linalg.norm(p_WCb - p_WCa)
    d = lower_bound(shape_A, X_WA, shape_B, X_WB, n_W)
    nhat = pair.nhat_BA_W
    if pair.distance - d > CERT_TOL:
        d, p_WCa, p_WCb = exact_distance(shape_A, X_WA, shape_B, X_WB)
        gap = p_WCa - p_WCb
        nhat = gap / np.linalg.norm(gap) if d > 0.0 else nhat
    return SignedDistancePair(id_A=pair.id_A, id_B=pair.id_B, p_ACa=X_WA.inverse() @ p_WCa,
                              p_BCb=X_WB.inverse() @ p_WCb, distance=d, nhat_BA_W=nhat)
