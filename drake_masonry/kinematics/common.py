"""Helpers shared by the solver families: IK records, branch names, angle wrapping, input checks
and the elementwise helpers their chains are written in (floats or arrays).

Frames: B base, F flange. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.spec.errors import InputError

TWO_PI = 2.0 * math.pi


DEG = math.pi / 180.0


#: |sin θ5| below this is treated as the wrist singularity (θ4, θ6 coupled).
WRIST_SINGULAR = 1e-10


#: Slack on acos arguments that leave [-1, 1] by rounding only.
ACOS_SLACK = 1e-10


#: Branch names by code: bit 2 = shoulder ``back``, bit 1 = elbow ``down``, bit 0 = wrist ``flip``.
BRANCHES = tuple(f"{s}/{e}/{w}" for s in ("front", "back") for e in ("up", "down")
                 for w in ("noflip", "flip"))


def branch_code(back, down, flip):
    """Branch code(s) (see :data:`BRANCHES`) from boolean shoulder/elbow/wrist flags (arrays)."""
    return (4 * np.asarray(back, np.int8) + 2 * np.asarray(down, np.int8)
            + np.asarray(flip, np.int8)).astype(np.int8)


@dataclass(frozen=True)
class IKSolution:
    """One analytic IK solution: controller joint angles ``q`` [rad], shape (6,), and its branch."""

    q: np.ndarray
    branch: str


@dataclass(frozen=True)
class IKBatch:
    """Every analytic IK solution of ``n`` flange poses, in fixed branch slots.

    ``q`` (n, 8, 6) float: controller angles [rad] wrapped into (-π, π], NaN where ``valid`` is
    False; ``valid`` (n, 8) bool: the slot holds a solution; ``branch`` (n, 8) int8: branch code
    of each slot (index into :data:`BRANCHES`, meaningful where ``valid``).
    """

    q: np.ndarray
    valid: np.ndarray
    branch: np.ndarray

    def solutions(self, i: int) -> list[IKSolution]:
        """The valid solutions of pose ``i`` in slot order."""
        return [IKSolution(self.q[i, k].copy(), BRANCHES[self.branch[i, k]])
                for k in np.flatnonzero(self.valid[i])]


def as_q(q) -> np.ndarray:
    """``q`` as a finite (6,) float array [rad]; :class:`InputError` otherwise."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (6,):
        raise InputError(f"joint vector must have 6 entries, got {q.shape[0]}")
    if not np.isfinite(q).all():
        raise InputError(f"joint vector must be finite, got {q.tolist()}")
    return q


def as_poses(X_BF) -> np.ndarray:
    """Flange poses as (n, 4, 4) float: from a RigidTransform, a list of them or an array."""
    if isinstance(X_BF, RigidTransform):
        T = X_BF.GetAsMatrix4()[None]
    elif isinstance(X_BF, (list, tuple)) and X_BF and isinstance(X_BF[0], RigidTransform):
        T = np.array([X.GetAsMatrix4() for X in X_BF])
    else:
        T = np.asarray(X_BF, dtype=float)
        if T.ndim == 2:
            T = T[None]
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise InputError(f"IK target poses must be (n, 4, 4), got shape {T.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(T), axis=(1, 2)))
    if bad.size:
        raise InputError(f"IK target pose X_BF[{bad[0]}] is not finite")
    return T


def pose_components(T: np.ndarray) -> np.ndarray:
    """(n, 4, 4) poses as contiguous components (3, 4, n): ``C[i, j]`` is entry (i, j) of every
    pose (columns 0–2 the rotation, column 3 the origin)."""
    return np.ascontiguousarray(T[:, :3, :].transpose(1, 2, 0))


def batch_result(q: np.ndarray, ok: np.ndarray, code: np.ndarray) -> IKBatch:
    """:class:`IKBatch` from branch-leading arrays: ``q`` (6, 2, 2, 2, n) [rad], ``ok``
    (2, 2, 2, n) and branch codes broadcastable to it."""
    n = q.shape[-1]
    valid = np.ascontiguousarray(ok.reshape(8, n).T)
    q = np.ascontiguousarray(q.reshape(6, 8, n).transpose(2, 1, 0))
    q[~valid] = np.nan
    code = np.broadcast_to(code, ok.shape).reshape(8, n).T
    return IKBatch(q, valid, np.ascontiguousarray(code))


def reference_angles(q_ref, n: int) -> np.ndarray | None:
    """``q_ref`` [rad] broadcast to (n, 6), or None."""
    if q_ref is None:
        return None
    q_ref = np.asarray(q_ref, float)
    if q_ref.ndim == 1:
        q_ref = as_q(q_ref)
    elif q_ref.shape != (n, 6) or not np.all(np.isfinite(q_ref)):
        raise InputError(f"q_ref must be (6,) or ({n}, 6) finite angles, got shape {q_ref.shape}")
    return np.broadcast_to(q_ref, (n, 6))


def wrap_pi(x, out: np.ndarray | None = None):
    """Angle(s) wrapped into (-π, π] [rad]: ``x − 2π ⌈(x − π) / 2π⌉``, into ``out`` if given
    (same shape as ``x``, not overlapping it; no temporaries)."""
    x = np.asarray(x, dtype=float)
    t = np.subtract(x, np.pi, out=out)
    t *= 1.0 / TWO_PI
    np.ceil(t, out=t)
    t *= -TWO_PI
    t += x
    return t


def acos_checked(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(acos(clip(x)), ok)`` elementwise; ``ok`` False where |x| > 1 beyond rounding or NaN."""
    ok = np.abs(x) <= 1.0 + ACOS_SLACK
    return np.arccos(np.clip(np.where(ok, x, 0.0), -1.0, 1.0)), ok


def wrap_to_limits(q, lower, upper, q_ref=None, tol: float = 1e-9) -> np.ndarray | None:
    """Shift each angle by multiples of 2π into ``[lower, upper]`` [rad]; None if impossible.

    Where several representatives fit (joints with a range wider than 2π), the one closest to
    ``q_ref`` (default: the representative closest to 0) is chosen. ``tol`` [rad] of slack is
    allowed at each limit (the result is clipped onto the limit).
    """
    out, ok = wrap_to_limits_batch(np.asarray(q, dtype=float)[None], lower, upper, q_ref, tol)
    return out[0] if ok[0] else None


def wrap_to_limits_batch(Q: np.ndarray, lower, upper, q_ref=None, tol: float = 1e-9,
                         ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`wrap_to_limits` of every row of ``Q`` (m, n) [rad] at once: ``(wrapped (m, n),
    ok (m,))``, rows with ``ok`` False (no representative fits) unspecified.

    Of the representatives ``q + 2πk`` inside the limits, the nearest to ``q_ref`` is one of
    the two bracketing it (clipped into the fitting range of k; on a tie the lower k).
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    ref = 0.0 if q_ref is None else np.asarray(q_ref, dtype=float)
    k_lo = np.ceil((lower - tol - Q) / TWO_PI)
    k_hi = np.floor((upper + tol - Q) / TWO_PI)
    ok = np.all(k_hi >= k_lo, axis=-1)
    k0 = np.floor((ref - Q) / TWO_PI)
    below = Q + TWO_PI * np.clip(k0, k_lo, k_hi)
    above = Q + TWO_PI * np.clip(k0 + 1.0, k_lo, k_hi)
    best = np.where(np.abs(above - ref) < np.abs(below - ref), above, below)
    return np.clip(best, lower, upper), ok


# ------------------------------------------------------ elementwise chain helpers
# A matrix is a tuple of 3 rows of 3 entries, a vector a tuple of 3 entries; entries are floats
# (one configuration, fast scalar arithmetic) or equal-shape arrays (a batch), so each family
# writes its chain once for both.
def signed_axes(signs, axes) -> list:
    """Joint axes (3-tuples) turned like q: each multiplied by its ±1 sign (kept when +1)."""
    if all(g == 1 for g in signs):
        return list(axes)
    return [tuple(g * v for v in axis) for g, axis in zip(signs, axes)]


def column(A, j: int):
    """Column ``j`` of a row-tuple 3×3 matrix."""
    return (A[0][j], A[1][j], A[2][j])


def jacobian(axes, points, p_BF) -> np.ndarray:
    """Geometric Jacobian (6, 6) ``[ω; v] = J q̇`` from unit joint axes and points on them (6
    3-tuples each, [-], [m]) and the flange origin ``p_BF`` (3-tuple [m]), all in B."""
    px, py, pz = p_BF
    cols = []
    for (ax, ay, az), (ox, oy, oz) in zip(axes, points):
        dx, dy, dz = px - ox, py - oy, pz - oz
        cols.append((ax, ay, az, ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx))
    return np.array(cols).T


def joint_rows(q, scale, shift):
    """Model angles ``θ = scale · q + shift`` [rad] row by row, for controller angles ``q``
    [rad] and per-joint ``scale`` (±1) and ``shift`` [rad] (6-tuples): (6,) → a list of 6
    floats; (n, 6) → a contiguous (6, n) array (a fresh copy either way, so a chain may
    overwrite rows with sums of angles)."""
    q = np.asarray(q, float)
    if q.ndim == 1:
        return [a * x + b for a, x, b in zip(scale, q.tolist(), shift)]
    rows = np.array(q.T, order="C")
    if any(a != 1 for a in scale):
        rows *= np.asarray(scale, float)[:, None]
    if any(b != 0 for b in shift):
        rows += np.asarray(shift, float)[:, None]
    return rows


def cos_sin(rows) -> tuple[list, list]:
    """Cosines and sines of :func:`joint_rows` output: lists of floats, or (6, n) arrays."""
    if isinstance(rows, list):
        return [math.cos(x) for x in rows], [math.sin(x) for x in rows]
    return np.cos(rows), np.sin(rows)


def to_matrix4(R, p) -> np.ndarray:
    """4×4 pose(s) from a row-tuple rotation and a 3-tuple origin: (4, 4), or (n, 4, 4)."""
    if isinstance(p[0], float):
        return np.array([R[0] + (p[0],), R[1] + (p[1],), R[2] + (p[2],), (0.0, 0.0, 0.0, 1.0)])
    n = np.shape(p[0])
    T = np.zeros(n + (4, 4))
    for i in range(3):
        for j in range(3):
            T[..., i, j] = R[i][j]
        T[..., i, 3] = p[i]
    T[..., 3, 3] = 1.0
    return T
