"""Dense IK along a straight flange line: the line's poses (linear position, rotation at a
constant rate about the fixed axis of the shortest turn: the quaternion slerp of Drake's
``PiecewisePose.MakeLinear`` and the controller's MoveL interpolation), solved for every sample
at once by the batched analytic IK on the start's branch; Newton steps on the analytic Jacobian
from sample to sample where that gives no continuous path, failing on a branch flip, a joint
limit or a singularity.

Frames: B base, F flange. Units: m, rad.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.trajectories import PiecewisePose

from drake_masonry.kinematics.base import ArmKinematics
from drake_masonry.kinematics.common import TWO_PI, wrap_pi


# ------------------------------------------------------------------------ LinearMove IK
class LineIKError(Exception):
    """The straight TCP line cannot be followed on one branch (reason in the message)."""


def newton_ik(arm: ArmKinematics, X_BF_goal: RigidTransform, q_seed: np.ndarray,
              tol: float = 1e-10, max_iter: int = 20) -> np.ndarray | None:
    """Local IK: Newton steps on the analytic Jacobian from ``q_seed`` (stays on its branch).

    Converges when the flange position error is < ``tol`` [m] and the rotation error
    (‖vee(R_err − R_errᵀ)/2‖ = sin of the angle) < ``tol``; None if it does not.
    """
    q = np.array(q_seed, float)
    R_goal = X_BF_goal.rotation().matrix()
    p_goal = X_BF_goal.translation()
    e = np.empty(6)
    for _ in range(max_iter):
        T, J = arm.fk_jacobian(q)
        R_err = R_goal @ T[:3, :3].T
        e[0] = 0.5 * (R_err[2, 1] - R_err[1, 2])
        e[1] = 0.5 * (R_err[0, 2] - R_err[2, 0])
        e[2] = 0.5 * (R_err[1, 0] - R_err[0, 1])
        e[3:] = p_goal - T[:3, 3]
        if abs(e[3:]).max() < tol and abs(e[:3]).max() < tol and np.trace(R_err) > 1.0:
            return q
        try:
            q = q + np.linalg.solve(J, e)
        except np.linalg.LinAlgError:
            return None
    return None


def line_poses(X_BF_start: RigidTransform, X_BF_end: RigidTransform, fs) -> np.ndarray:
    """Flange poses ``X_BF`` (m, 4, 4) at fractions ``fs`` (m,) ∈ [0, 1] of the straight line:
    ``p = p0 + f (p1 − p0)``, ``R = R0 · exp(f θ [k]×)`` with ``(k, θ)`` the angle-axis of
    ``R0ᵀ R1`` (θ ≤ π; equal to Drake's slerp of the shortest quaternion arc)."""
    fs = np.asarray(fs, float)
    p0, p1 = X_BF_start.translation(), X_BF_end.translation()
    R0 = X_BF_start.rotation().matrix()
    aa = (X_BF_start.rotation().inverse() @ X_BF_end.rotation()).ToAngleAxis()
    kx, ky, kz = aa.axis()
    K = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    phi = fs * aa.angle()
    R_rel = (np.eye(3) + np.sin(phi)[:, None, None] * K
             + (1.0 - np.cos(phi))[:, None, None] * (K @ K))
    T = np.zeros((len(fs), 4, 4))
    T[:, :3, :3] = R0 @ R_rel
    T[:, :3, 3] = p0 + fs[:, None] * (p1 - p0)
    T[:, 3, 3] = 1.0
    return T


def line_ik(arm: ArmKinematics, X_BF_start: RigidTransform, X_BF_end: RigidTransform,
            q_start: np.ndarray, tcp_step: float = 0.01, max_joint_step: float = 0.05,
            ) -> np.ndarray:
    """Dense IK ``(k, 6)`` [rad] of the straight flange line, starting exactly at ``q_start``.

    Samples every ``tcp_step`` [m] of flange travel (and every 0.05 rad of rotation), refined
    (midpoints inserted) where a joint would move more than ``max_joint_step`` [rad] between
    samples. Each sample is the analytic solution on ``q_start``'s branch, each angle the
    representative nearest the previous sample's (so a joint may pass ±π continuously): the
    solution Newton steps from sample to sample converge to. Where that does not give a
    continuous path within the limits (near a singularity, out of reach), the Newton stepping
    (:func:`newton_line_ik`) runs instead: its path, or its error naming the reason. The collision check then runs along the joint-space polyline
    through these samples; its deviation from the exact line IK is second order in the spacing
    (measured < 3e-5 m at 10 mm, see ``tests/scene/test_sweep.py``). Raises
    :class:`LineIKError` on a branch change, a joint limit or a singularity.
    """
    fs = _fractions(X_BF_start, X_BF_end, tcp_step)
    q_start = np.asarray(q_start, float)
    path = _analytic_line(arm, X_BF_start, X_BF_end, fs, q_start, max_joint_step)
    if path is not None:
        return path
    return _newton_line(arm, X_BF_start, X_BF_end, list(fs), q_start, max_joint_step)


def newton_line_ik(arm: ArmKinematics, X_BF_start: RigidTransform, X_BF_end: RigidTransform,
                   q_start: np.ndarray, tcp_step: float = 0.01, max_joint_step: float = 0.05,
                   ) -> np.ndarray:
    """:func:`line_ik` by Newton steps from sample to sample only (each seeded by a quadratic
    predictor): the same samples, each within the Newton tolerance (1e-10 m, 1e-10 rad) of
    the analytic one; the reference the batched path is tested and benchmarked against."""
    fs = list(_fractions(X_BF_start, X_BF_end, tcp_step))
    return _newton_line(arm, X_BF_start, X_BF_end, fs, np.asarray(q_start, float),
                        max_joint_step)


def _fractions(X_BF_start: RigidTransform, X_BF_end: RigidTransform, tcp_step: float,
               ) -> np.ndarray:
    """Uniform sample fractions (n + 1,) of the line: ≤ ``tcp_step`` [m] and ≤ 0.05 rad apart."""
    p0, p1 = X_BF_start.translation(), X_BF_end.translation()
    length = float(np.linalg.norm(p1 - p0))
    ang = float((X_BF_start.rotation().inverse() @ X_BF_end.rotation()).ToAngleAxis().angle())
    n = max(1, int(np.ceil(max(length / tcp_step, ang / 0.05))))
    return np.linspace(0.0, 1.0, n + 1)


def _branch_solutions(arm: ArmKinematics, X_BF: np.ndarray, code: int,
                      q_ref: np.ndarray) -> np.ndarray:
    """The analytic solution (m, 6) [rad] in (-π, π] on branch ``code`` of each pose ``X_BF``
    (m, 4, 4); NaN where the pose has none."""
    batch = arm.ik_batch(X_BF, q_ref)
    match = batch.valid & (batch.branch == code)
    q = batch.q[np.arange(len(X_BF)), np.argmax(match, axis=1)]
    q[~match.any(axis=1)] = np.nan
    return q


def _unwrapped(Q: np.ndarray) -> np.ndarray:
    """``Q`` (k, 6) [rad] with each angle of rows 1… shifted by 2π multiples to the
    representative nearest the previous row's (row 0 kept)."""
    steps = wrap_pi(np.diff(Q, axis=0))
    guess = Q[0] + np.cumsum(steps, axis=0)  # continuous, up to rounding
    out = Q.copy()
    out[1:] += TWO_PI * np.round((guess - Q[1:]) / TWO_PI)
    return out


def _analytic_line(arm: ArmKinematics, X_BF_start: RigidTransform, X_BF_end: RigidTransform,
                   fs: np.ndarray, q_start: np.ndarray, max_joint_step: float,
                   ) -> np.ndarray | None:
    """The path of :func:`line_ik` from the batched analytic IK (refined by midpoints in
    passes, which gives the same fractions as refining sample by sample); None where it is not
    a continuous path on ``q_start``'s branch within the limits (the caller then steps)."""
    code = int(arm.branch_codes(q_start))
    F = fs
    Q = np.vstack([q_start, _branch_solutions(
        arm, line_poses(X_BF_start, X_BF_end, F[1:]), code, q_start)])
    while True:
        if np.isnan(Q).any():
            return None
        path = _unwrapped(Q)
        bad = np.flatnonzero(np.max(np.abs(np.diff(path, axis=0)), axis=1) > max_joint_step)
        if not bad.size:
            break
        if np.any(F[bad + 1] - F[bad] < 1e-5):
            return None
        mid = 0.5 * (F[bad] + F[bad + 1])
        F = np.insert(F, bad + 1, mid)
        Q = np.insert(Q, bad + 1, _branch_solutions(
            arm, line_poses(X_BF_start, X_BF_end, mid), code, q_start), axis=0)
    inside = np.all(path[1:] >= arm.lower) and np.all(path[1:] <= arm.upper)
    if not inside or int(arm.branch_codes(path[-1])) != code:
        return None
    return path


def _newton_line(arm: ArmKinematics, X_BF_start: RigidTransform, X_BF_end: RigidTransform,
                 fs: list, q_start: np.ndarray, max_joint_step: float) -> np.ndarray:
    """The path of :func:`line_ik` by Newton steps from sample to sample (fractions ``fs``,
    refined in place), raising :class:`LineIKError` where it cannot be followed."""
    line = PiecewisePose.MakeLinear([0.0, 1.0], [X_BF_start, X_BF_end])
    qs = [q_start]
    fs_done = [0.0]
    branch0 = arm.branch_of(q_start)
    i = 1
    f_prev = 0.0
    while i < len(fs):
        f = fs[i]
        seed = qs[-1]
        if len(qs) >= 3 and f - f_prev > 0:
            # quadratic (Lagrange) predictor from the last three samples: O(h³) seed error,
            # so one Newton step usually meets the 1e-10 tolerance
            f0, f1, f2 = fs_done[-3], fs_done[-2], f_prev
            w0 = (f - f1) * (f - f2) / ((f0 - f1) * (f0 - f2))
            w1 = (f - f0) * (f - f2) / ((f1 - f0) * (f1 - f2))
            w2 = (f - f0) * (f - f1) / ((f2 - f0) * (f2 - f1))
            seed = w0 * qs[-3] + w1 * qs[-2] + w2 * qs[-1]
        elif len(qs) >= 2 and f - f_prev > 0:  # linear predictor from the last two samples
            seed = qs[-1] + (qs[-1] - qs[-2]) * (f - f_prev) / max(f_prev - fs_done[-2], 1e-12)
        X_goal = line.GetPose(f)
        q = newton_ik(arm, X_goal, seed)
        if seed is not qs[-1] and (q is None or float(np.max(np.abs(q - qs[-1])))
                                   > max_joint_step):
            q = newton_ik(arm, X_goal, qs[-1])
        if q is None or float(np.max(np.abs(q - qs[-1]))) > max_joint_step:
            if f - f_prev < 1e-5:
                raise LineIKError("no IK along the straight line (singularity or out of reach)"
                                  if q is None else
                                  "configuration jump along the straight line (singularity)")
            fs.insert(i, 0.5 * (f_prev + f))
            continue
        if not arm.within_limits(q):
            raise LineIKError("the straight line leaves the joint limits")
        qs.append(q)
        fs_done.append(f)
        f_prev = f
        i += 1
    path = np.array(qs)
    if arm.branch_of(path[-1]) != branch0:
        raise LineIKError(f"configuration branch changes along the line ({branch0} -> "
                          f"{arm.branch_of(path[-1])})")
    return path

