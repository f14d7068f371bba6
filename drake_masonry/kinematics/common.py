"""Helpers shared by the solver families: IK solution records, angle wrapping, pose checks.

Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.spec.errors import InputError

TWO_PI = 2.0 * math.pi


DEG = math.pi / 180.0


#: |sin θ5| below this is treated as the wrist singularity (θ4, θ6 coupled).
WRIST_SINGULAR = 1e-10


#: Slack on acos arguments that leave [-1, 1] by rounding only.
_ACOS_SLACK = 1e-10


@dataclass(frozen=True)
class IKSolution:
    """One analytic IK solution: controller joint angles ``q`` [rad], shape (6,), and its branch."""

    q: np.ndarray
    branch: str


def as_q(q) -> np.ndarray:
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (6,):
        raise InputError(f"joint vector must have 6 entries, got {q.shape[0]}")
    if not np.all(np.isfinite(q)):
        raise InputError(f"joint vector must be finite, got {q.tolist()}")
    return q


def check_pose(X_BF: RigidTransform) -> None:
    if not np.all(np.isfinite(X_BF.GetAsMatrix4())):
        raise InputError("IK target pose X_BF is not finite")


def wrap_pi(x):
    """Angle(s) wrapped into (-π, π] [rad]."""
    return np.pi - np.mod(np.pi - np.asarray(x, dtype=float), TWO_PI)


def safe_acos(x: float) -> float | None:
    if abs(x) > 1.0 + _ACOS_SLACK or not math.isfinite(x):
        return None
    return math.acos(min(1.0, max(-1.0, x)))


def _rot_x(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def homogeneous(R: np.ndarray, p) -> RigidTransform:
    return RigidTransform(RotationMatrix(R), np.asarray(p, dtype=float))


def wrap_to_limits(q, lower, upper, q_ref=None, tol: float = 1e-9) -> np.ndarray | None:
    """Shift each angle by multiples of 2π into ``[lower, upper]`` [rad]; None if impossible.

    Where several representatives fit (joints with a range wider than 2π), the one closest to
    ``q_ref`` (default: the representative closest to 0) is chosen. ``tol`` [rad] of slack is
    allowed at each limit (the result is clipped onto the limit).
    """
    q = np.asarray(q, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    ref = np.zeros_like(q) if q_ref is None else np.asarray(q_ref, dtype=float)
    out = np.empty_like(q)
    for i in range(q.size):
        k_lo = math.ceil((lower[i] - tol - q[i]) / TWO_PI)
        k_hi = math.floor((upper[i] + tol - q[i]) / TWO_PI)
        if k_hi < k_lo:
            return None
        candidates = q[i] + TWO_PI * np.arange(k_lo, k_hi + 1)
        best = candidates[np.argmin(np.abs(candidates - ref[i]))]
        out[i] = min(upper[i], max(lower[i], best))
    return out


def branch_label(h, shoulder, elbow, wrist, wrist_centre, q5: float) -> str:
    front = float(h @ wrist_centre) >= 0.0

    def plane(p):
        return np.array([h @ p, p[2]])

    e = plane(elbow) - plane(shoulder)
    w = plane(wrist) - plane(elbow)
    cross = e[0] * w[1] - e[1] * w[0]
    up = (cross <= 0.0) if front else (cross >= 0.0)
    return "/".join(("front" if front else "back", "up" if up else "down",
                     "noflip" if math.sin(q5) >= 0.0 else "flip"))


def rot_batch(axis: str, t: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations about a principal axis by angles ``t`` (n,) [rad]."""
    c, s = np.cos(t), np.sin(t)
    z, o = np.zeros_like(t), np.ones_like(t)
    if axis == "z":
        rows = [[c, -s, z], [s, c, z], [z, z, o]]
    else:  # "y"
        rows = [[c, z, s], [z, o, z], [-s, z, c]]
    return np.moveaxis(np.array(rows), [0, 1], [1, 2])
