"""Dense IK along a straight flange line: the line's poses from Drake's
``PiecewisePose.MakeLinear`` (linear position, quaternion slerp: the controller's MoveL
interpolation), Newton steps on the analytic Jacobian from sample to sample, failing on a
branch flip or a singularity.

Frames: B base, F flange. Units: m, rad.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.trajectories import PiecewisePose

from drake_masonry.kinematics.base import ArmKinematics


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


def line_ik(arm: ArmKinematics, X_BF_start: RigidTransform, X_BF_end: RigidTransform,
            q_start: np.ndarray, tcp_step: float = 0.01, max_joint_step: float = 0.05,
            ) -> np.ndarray:
    """Dense IK ``(k, 6)`` [rad] of the straight flange line, starting exactly at ``q_start``.

    Samples every ``tcp_step`` [m] of flange travel (and every 0.05 rad of rotation), refined
    where a joint would move more than ``max_joint_step`` [rad] between samples. The
    collision check then runs along the joint-space polyline through these samples; its
    deviation from the exact line IK is second order in the spacing (measured < 3e-5 m at
    10 mm, see ``tests/scene/test_sweep.py``). Raises :class:`LineIKError` on a branch change, a
    joint limit or a singularity.
    """
    p0, p1 = X_BF_start.translation(), X_BF_end.translation()
    length = float(np.linalg.norm(p1 - p0))
    ang = float((X_BF_start.rotation().inverse() @ X_BF_end.rotation()).ToAngleAxis().angle())
    n = max(1, int(np.ceil(max(length / tcp_step, ang / 0.05))))
    fs = list(np.linspace(0.0, 1.0, n + 1))
    line = PiecewisePose.MakeLinear([0.0, 1.0], [X_BF_start, X_BF_end])
    qs = [np.asarray(q_start, float)]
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

