"""Compiled batch of the far-field test: which of many arm configurations keep every pair of
geometries farther apart than a clearance (numba; the broad phase of
:meth:`FarField.certified_free <drake_masonry.scene.farfield.FarField.certified_free>` for
large batches).

Frames: W world, F a joint's frame on its parent, C carrier, G a collision geometry. Units:
metres, radians.

:func:`free_kernel` evaluates, per configuration, the bounds of
:mod:`drake_masonry.scene.farfield` (module docstring there) and cheaper ones that contain
them, and certifies a configuration when every bound exceeds the clearance:

* the kinematics in closed form with each joint's frames turned so that its axis is z
  (:func:`turned_chain`): ``X_WC_k = Z_k B'_k`` with ``Z_k = W_k Rz(q_k)`` and ``W_{k+1} =
  Z_k D_k`` — the same transforms as :meth:`~drake_masonry.scene.chain.ArmChain.carrier_poses`
  in another factorisation;
* against the static geometry and the bricks: a ball around each carrier's geometries, then
  each geometry's bounding ball, then its exact box (the bricks first as the box around all
  of them); every stage contains the geometry, so a gap above the clearance at any stage is
  one for the geometry;
* the robot's own pairs: the balls of the two carriers, then the two geometries' bounding
  balls, then the separating-slab bound along the direction between the closest points of
  their core segments (:func:`~drake_masonry.scene.farfield.segment_directions`).

It certifies every configuration that ``FarField.lower_bounds(Q) > clearance`` certifies
(the balls can only add; tested). Importing this module imports numba (≈ 0.5 s), so
:mod:`~drake_masonry.scene.farfield` loads it only for batches of ``FarField.JIT_BATCH``.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _support(t, R, c, n0, n1, n2) -> float:
    """``h_G(n)`` [m] of a geometry with shape terms ``t`` (6,) at ``(R, c)`` along ``n``."""
    h = n0 * c[0] + n1 * c[1] + n2 * c[2]
    nz = 0.0
    for j in range(3):
        nj = n0 * R[0, j] + n1 * R[1, j] + n2 * R[2, j]
        h += t[j] * abs(nj)
        if j == 2:
            nz = nj
    return h + t[3] * abs(nz) + t[4] * math.sqrt(max(1.0 - nz * nz, 0.0)) + t[5]


@numba.njit(cache=True, inline="always")
def _dot(x, y) -> float:
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


@numba.njit(cache=True)
def _slab(tA, RA, cA, uA, tB, RB, cB, uB) -> float:
    """The separating-slab bound [m] of two geometries along the direction between the
    closest points of their core segments ``c ± u`` (:func:`~drake_masonry.scene.farfield.
    segment_directions`)."""
    r0, r1, r2 = cA[0] - cB[0], cA[1] - cB[1], cA[2] - cB[2]
    a, e, b = _dot(uA, uA), _dot(uB, uB), _dot(uA, uB)
    cc = uA[0] * r0 + uA[1] * r1 + uA[2] * r2
    f = uB[0] * r0 + uB[1] * r1 + uB[2] * r2
    den = a * e - b * b
    s = (b * f - cc * e) / den if den > 1e-12 * max(a * e, 1e-30) else 0.0
    s = min(max(s, -1.0), 1.0)
    t = (b * s + f) / e if e > 0 else 0.0
    t = min(max(t, -1.0), 1.0)
    s = min(max((b * t - cc) / a, -1.0), 1.0) if a > 0 else 0.0
    d0 = cB[0] + t * uB[0] - cA[0] - s * uA[0]
    d1 = cB[1] + t * uB[1] - cA[1] - s * uA[1]
    d2 = cB[2] + t * uB[2] - cA[2] - s * uA[2]
    norm = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if norm <= 1e-9:
        d0, d1, d2 = -r0, -r1, -r2
        norm = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if norm == 0.0:
        return -np.inf
    n0, n1, n2 = d0 / norm, d1 / norm, d2 / norm
    return -_support(tA, RA, cA, n0, n1, n2) - _support(tB, RB, cB, -n0, -n1, -n2)


@numba.njit(cache=True)
def _rotate(Z, carrier, Rp, core, g, R, u) -> None:
    """Geometry ``g``'s rotation ``R[g]`` (3, 3) and core vector ``u[g]`` (3,) in W from the
    turned joint frames ``Z`` (:func:`_chain`) and its rotation ``Rp[g]`` there."""
    k = carrier[g]
    for i in range(3):
        for j in range(3):
            R[g, i, j] = (Z[k, i, 0] * Rp[g, 0, j] + Z[k, i, 1] * Rp[g, 1, j]
                          + Z[k, i, 2] * Rp[g, 2, j])
        u[g, i] = R[g, i, 0] * core[g, 0] + R[g, i, 1] * core[g, 1] + R[g, i, 2] * core[g, 2]


@numba.njit(cache=True)
def _chain(q, W0, D, Z) -> None:
    """The turned joint frames ``Z[k]`` (3, 4) in W at ``q`` (6,): joint ``k``'s frame with
    its axis as z (``W_0 = W0``, ``W_{k+1} = Z_k D_k``) turned by ``q_k`` about that z
    (``Z_k = W_k Rz(q_k)``); ``Z[6]``: W itself (set by the caller)."""
    W = Z[7]
    for i in range(3):
        for j in range(4):
            W[i, j] = W0[i, j]
    for k in range(6):
        s, c = math.sin(q[k]), math.cos(q[k])
        for i in range(3):
            w0, w1 = W[i, 0], W[i, 1]
            Z[k, i, 0] = c * w0 + s * w1
            Z[k, i, 1] = c * w1 - s * w0
            Z[k, i, 2] = W[i, 2]
            Z[k, i, 3] = W[i, 3]
        if k < 5:
            for i in range(3):
                for j in range(4):
                    W[i, j] = (Z[k, i, 0] * D[k, 0, j] + Z[k, i, 1] * D[k, 1, j]
                               + Z[k, i, 2] * D[k, 2, j])
                W[i, 3] += Z[k, i, 3]


@numba.njit(cache=True, inline="always")
def _at(Z, k, p, out, row) -> None:
    """``out[row] = Z[k] p`` (a point ``p`` (3,) of the turned frame ``k``)."""
    for i in range(3):
        out[row, i] = Z[k, i, 0] * p[0] + Z[k, i, 1] * p[1] + Z[k, i, 2] * p[2] + Z[k, i, 3]


def turned_chain(chain, X_WF0: np.ndarray, carrier: np.ndarray, X_CG: np.ndarray,
                 balls: np.ndarray) -> tuple:
    """``(W0 (3, 4), D (5, 3, 4), points (g, 3), Rp (g, 3, 3), ball points (7, 3))``: the
    constants of :func:`_chain` for an :class:`~drake_masonry.scene.chain.ArmChain`
    (:attr:`joint_frames`: ``X_{C_{k−1}F_k} = A_k``, ``X_{M_k C_k} = B_k``, axis ``a_k``) with
    joint ``k``'s frames turned by ``S_k`` (a rotation taking z to ``a_k``): ``A'_k = A_k S_k``,
    ``B'_k = S_kᵀ B_k``, so that ``X_WC_k = Z_k B'_k``, ``W_0 = X_WF0 A'_0``, ``D_k = B'_k
    A'_{k+1}``; the geometries' centres and rotations and the carrier balls' centres in the
    turned frames (``B'_k`` applied; carrier 6 is W)."""
    A, B, axes = chain.joint_frames
    S = np.empty((6, 4, 4))
    for k, a in enumerate(axes):
        z = a / np.linalg.norm(a)
        x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
        x /= np.linalg.norm(x)
        S[k] = np.eye(4)
        S[k, :3, :3] = np.column_stack([x, np.cross(z, x), z])
    Ap = A @ S
    Bp = np.swapaxes(S, 1, 2) @ B
    W0 = (X_WF0 @ Ap[0])[:3]
    D = (Bp[:5] @ Ap[1:])[:, :3]
    B7 = np.concatenate([Bp, np.eye(4)[None]])  # carrier 6: W
    X4 = np.concatenate([X_CG, np.broadcast_to([0.0, 0, 0, 1], (len(X_CG), 1, 4))], axis=1)
    G = B7[carrier] @ X4  # each geometry in its turned frame
    ball_points = (B7[:, :3, :3] @ balls[:, :3, None])[..., 0] + B7[:, :3, 3]
    return W0, D, np.ascontiguousarray(G[:, :3, 3]), np.ascontiguousarray(G[:, :3, :3]), \
        ball_points


@numba.njit(cache=True, inline="always")
def _gap2(boxes, q, c0, c1, c2, e0, e1, e2) -> float:
    """The squared gap [m²] of box ``q`` of ``boxes`` and the box ``c ± e``."""
    d0 = max(boxes[q, 0, 0] - c0 - e0, c0 - e0 - boxes[q, 1, 0], 0.0)
    d1 = max(boxes[q, 0, 1] - c1 - e1, c1 - e1 - boxes[q, 1, 1], 0.0)
    d2 = max(boxes[q, 0, 2] - c2 - e2, c2 - e2 - boxes[q, 1, 2], 0.0)
    return d0 * d0 + d1 * d1 + d2 * d2


@numba.njit(cache=True)
def _env_free(Z, c, carrier, Rp, core, R, u, terms, radius, m, present, env, boxes,
              n_static, clearance, ball_c, ball_r, far, e) -> bool:
    """Every present moving geometry keeps more than ``clearance`` [m] from every unfiltered
    static box and every brick box (``boxes``: static, bricks, then the box of all bricks):
    by its carrier's bounding ball ``ball_c``, ``ball_r`` (7, 3), (7,), else its own, else its
    exact box (the bricks only where the box of all of them is near; the rotation ``R[g]``
    computed then; ``far`` (7,) bool, ``e`` (3,): scratch)."""
    union = len(boxes) - 1
    for k in range(6):  # far[k]: carrier k's ball keeps clear of every box
        reach2 = (clearance + ball_r[k]) ** 2
        far[k] = True
        for q in range(n_static + 1):
            if q == n_static and union == n_static:
                break  # no bricks
            box = union if q == n_static else q
            if _gap2(boxes, box, ball_c[k, 0], ball_c[k, 1], ball_c[k, 2], 0.0, 0.0,
                     0.0) <= reach2:
                far[k] = False
                break
    for g in range(m):
        if not present[g] or far[carrier[g]]:
            continue
        reach2, c2 = (clearance + radius[g]) ** 2, clearance * clearance
        x, y, z = c[g, 0], c[g, 1], c[g, 2]
        have_e = False
        p, bricks = 0, False
        while p < union:
            if p == n_static and not bricks:
                q = union  # the box of all bricks first
            elif p < n_static and not env[g, p]:
                p += 1
                continue
            else:
                q = p
            near = _gap2(boxes, q, x, y, z, 0.0, 0.0, 0.0) <= reach2
            if near:
                if not have_e:
                    _rotate(Z, carrier, Rp, core, g, R, u)
                    for k in range(3):
                        a = R[g, k, 2]
                        e[k] = (terms[g, 0] * abs(R[g, k, 0]) + terms[g, 1] * abs(R[g, k, 1])
                                + (terms[g, 2] + terms[g, 3]) * abs(a)
                                + terms[g, 4] * math.sqrt(max(1.0 - a * a, 0.0)) + terms[g, 5])
                    have_e = True
                near = _gap2(boxes, q, x, y, z, e[0], e[1], e[2]) <= c2
            if q == union:
                if not near:
                    break  # every brick is farther than the box of all of them
                bricks = True
                continue  # then each brick
            if near:
                return False
            p += 1
    return True


def pair_reach2(radius: np.ndarray, A: np.ndarray, B: np.ndarray, clearance: float
                ) -> np.ndarray:
    """``(p,)`` [m²]: the squared distance of two bounding balls' centres (radii ``radius``)
    above which the pair ``A[p]``, ``B[p]`` keeps more than ``clearance`` [m]."""
    reach = clearance + radius[A] + radius[B]
    return np.where(reach > 0.0, reach * reach, -1.0)


def carrier_balls(carrier: np.ndarray, X_CG: np.ndarray, radius: np.ndarray,
                  present: np.ndarray) -> np.ndarray:
    """``(7, 4)``: per carrier (6: W) a ball (centre in the carrier's frame, radius [m])
    containing the bounding balls of its present geometries (radius −1: none)."""
    out = np.zeros((7, 4))
    out[:, 3] = -1.0
    for k in range(7):
        mine = (carrier == k) & present
        if mine.any():
            p = X_CG[mine, :, 3]
            centre = p.mean(axis=0)
            out[k, :3] = centre
            out[k, 3] = (np.linalg.norm(p - centre, axis=1) + radius[mine]).max()
    return out


def pair_groups(carrier: np.ndarray, A: np.ndarray, B: np.ndarray, balls: np.ndarray,
                clearance: float) -> tuple:
    """``(order, groups (h, 4), group_reach2 (h,))``: the order of the pairs ``A``, ``B`` by
    the carriers of their geometries, each run of one carrier pair as (first, end, carrier,
    carrier) and the squared distance of the carriers' ball centres above which the whole
    run keeps more than ``clearance`` [m] (−1 within one carrier: never skipped)."""
    ka, kb = carrier[A], carrier[B]
    order = np.lexsort((kb, ka))
    ka, kb = ka[order], kb[order]
    starts = np.flatnonzero(np.r_[True, (np.diff(ka) != 0) | (np.diff(kb) != 0)])
    ends = np.r_[starts[1:], len(order)]
    groups = np.stack([starts, ends, ka[starts], kb[starts]], axis=1).astype(np.int64)
    reach = clearance + balls[ka[starts], 3] + balls[kb[starts], 3]
    same = ka[starts] == kb[starts]
    return order, groups, np.where(same, -1.0, reach * reach)


@numba.njit(cache=True)
def _angle_bound(q, p, tables) -> float:
    """The bound [m] of the :class:`~drake_masonry.scene.angles.AngleTable` of pair ``p`` at
    the configuration ``q`` (6,) [rad] (``tables``: :meth:`FarField._table_arrays
    <drake_masonry.scene.farfield.FarField._table_arrays>`), −inf for a pair without one."""
    joint, first_edge, first, cells, edges, lower = tables
    j = joint[p]
    if j < 0:
        return -math.inf
    theta = (q[j] + math.pi) % (2.0 * math.pi) - math.pi
    e = edges[first_edge[p]:first_edge[p] + cells[p] + 1]
    k = min(max(np.searchsorted(e, theta, side="right") - 1, 0), cells[p] - 1)
    return lower[first[p] + k]


@numba.njit(cache=True)
def _pairs_free(q, Z, c, carrier, Rp, core, R, u, terms, A, B, reach2, clearance, groups,
                group_reach2, ball_c, least, tables) -> bool:
    """Every robot pair ``A[p]``, ``B[p]`` keeps more than ``clearance`` [m] at ``q``: the
    pairs of one group (``groups`` (h, 4): first pair, end, the two carriers; pairs sorted by
    them) by their carriers' bounding balls (centres ``ball_c`` farther apart than
    ``√group_reach2``), else each by its bounding balls (farther than ``√reach2[p]``), its
    least distance over the angles of its one joint (``least``), its bound per angle
    (``tables``, :func:`_angle_bound`), else by the slab bound (rotations computed then)."""
    for h in range(len(groups)):
        ka, kb = groups[h, 2], groups[h, 3]
        d0 = ball_c[ka, 0] - ball_c[kb, 0]
        d1 = ball_c[ka, 1] - ball_c[kb, 1]
        d2 = ball_c[ka, 2] - ball_c[kb, 2]
        if d0 * d0 + d1 * d1 + d2 * d2 > group_reach2[h]:
            continue
        for p in range(groups[h, 0], groups[h, 1]):
            a, b = A[p], B[p]
            d0, d1, d2 = c[a, 0] - c[b, 0], c[a, 1] - c[b, 1], c[a, 2] - c[b, 2]
            if d0 * d0 + d1 * d1 + d2 * d2 > reach2[p] or least[p] > clearance:
                continue
            if _angle_bound(q, p, tables) > clearance:
                continue
            _rotate(Z, carrier, Rp, core, a, R, u)
            _rotate(Z, carrier, Rp, core, b, R, u)
            if _slab(terms[a], R[a], c[a], u[a], terms[b], R[b], c[b], u[b]) <= clearance:
                return False
    return True


CHUNK = 4096  # configurations per task of the parallel loop


@numba.njit(cache=True)
def _chunk(Q, lo, hi, out, W0, D, carrier, points, Rp, terms, radius, core, m, present, env,
           boxes, n_static, A, B, reach2, clearance, ball_points, ball_r, groups,
           group_reach2, least, tables) -> None:
    """:func:`free_kernel` for the configurations ``lo ≤ i < hi`` (its own scratch)."""
    g = len(carrier)
    Z = np.zeros((8, 3, 4))
    for i in range(3):
        Z[6, i, i] = 1.0
    R, c, u = np.empty((g, 3, 3)), np.empty((g, 3)), np.empty((g, 3))
    ball_c, far, e = np.empty((7, 3)), np.zeros(7, np.bool_), np.empty(3)
    for i in range(lo, hi):
        _chain(Q[i], W0, D, Z)
        for j in range(g):
            _at(Z, carrier[j], points[j], c, j)
        for k in range(7):
            _at(Z, k, ball_points[k], ball_c, k)
        out[i] = (_env_free(Z, c, carrier, Rp, core, R, u, terms, radius, m, present, env,
                            boxes, n_static, clearance, ball_c, ball_r, far, e)
                  and _pairs_free(Q[i], Z, c, carrier, Rp, core, R, u, terms, A, B, reach2,
                                  clearance, groups, group_reach2, ball_c, least, tables))


@numba.njit(cache=True, parallel=True)
def free_kernel(Q, W0, D, carrier, points, Rp, terms, radius, core, m, present, env,
                partners, n_static, A, B, reach2, clearance, ball_points, ball_r, groups,
                group_reach2, least, tables):
    """``(n,)`` bool: configurations of ``Q`` (n, 6) [rad] at which every bound of the module
    docstring exceeds ``clearance`` [m]. The chain ``W0``, ``D`` and the geometry's centres
    ``points`` (g, 3) and rotations ``Rp`` (g, 3, 3) in the turned frames of their carriers
    (index 6: W) of :func:`turned_chain`; its shape terms (g, 6), ball radii (g,), core
    vectors (g, 3) in G; the first ``m`` move, ``present`` (g,) marks those taking part;
    ``env`` (m, n_static) the unfiltered static partners; ``partners`` (p, 2, 3) the static
    boxes then the brick boxes; ``A``, ``B`` the robot pairs of present geometries sorted by
    carrier pair, ``reach2`` theirs (:func:`pair_reach2`); the carriers' balls (centres in
    the turned frames ``ball_points`` (7, 3), radii ``ball_r`` (7,)); ``groups``,
    ``group_reach2`` the pairs by carrier pair (:func:`pair_groups`); ``least`` and
    ``tables`` the bounds of the pairs of one joint (:func:`_pairs_free`)."""
    n = len(Q)
    out = np.zeros(n, np.bool_)
    boxes = np.empty((len(partners) + 1, 2, 3))
    boxes[:-1] = partners
    boxes[-1, 0], boxes[-1, 1] = np.inf, -np.inf  # the box of all bricks
    for p in range(n_static, len(partners)):
        for k in range(3):
            boxes[-1, 0, k] = min(boxes[-1, 0, k], partners[p, 0, k])
            boxes[-1, 1, k] = max(boxes[-1, 1, k], partners[p, 1, k])
    for t in numba.prange((n + CHUNK - 1) // CHUNK):
        _chunk(Q, t * CHUNK, min(n, (t + 1) * CHUNK), out, W0, D, carrier, points, Rp, terms,
               radius, core, m, present, env, boxes, n_static, A, B, reach2, clearance,
               ball_points, ball_r, groups, group_reach2, least, tables)
    return out
