"""Drake ``InverseKinematics`` for a TCP pose, seeded by the analytic solution.

Frames: W world, T TCP. Units: m, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.kinematics.arm import ARMS, arm_kinematics
from drake_masonry.kinematics.base import ArmKinematics
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import pose_error


def polish_pose(plant, plant_context, frame_T, X_WT_target: RigidTransform, q_full: np.ndarray,
                 index: np.ndarray, iterations: int = 8) -> np.ndarray:
    """Gauss–Newton steps on the free positions ``index`` that drive T's pose error to ~1e-14.

    SNOPT meets a tight orientation bound (1 − cos θ ≤ 1e-12) only to its feasibility tolerance
    (θ ≈ 1e-5 rad); from there Newton's method converges quadratically. Assumes q̇ = v for the free
    joints (revolute/prismatic), which holds for the arms.
    """
    from pydrake.multibody.tree import JacobianWrtVariable

    world = plant.world_frame()
    lower = plant.GetPositionLowerLimits()[index]
    upper = plant.GetPositionUpperLimits()[index]
    q_full = q_full.copy()
    for _ in range(iterations):
        plant.SetPositions(plant_context, q_full)
        X_WT = plant.CalcRelativeTransform(plant_context, world, frame_T)
        angle_axis = (X_WT_target.rotation() @ X_WT.rotation().inverse()).ToAngleAxis()
        error = np.concatenate([angle_axis.angle() * angle_axis.axis(),
                                X_WT_target.translation() - X_WT.translation()])
        if np.max(np.abs(error)) < 1e-14:
            break
        J_WT = plant.CalcJacobianSpatialVelocity(plant_context, JacobianWrtVariable.kQDot,
                                                 frame_T, np.zeros(3), world, world)
        step = np.linalg.lstsq(J_WT[:, index], error, rcond=None)[0]
        q_full[index] = np.clip(q_full[index] + step, lower, upper)
    return q_full


@dataclass(frozen=True)
class PoseIKResult:
    """A converged :func:`solve_pose_ik`.

    ``q`` [rad] are the positions of the solved model instance; ``pos_error`` [m] and
    ``rot_error`` [rad] are the achieved errors of frame T; ``branch`` / ``same_branch`` compare
    the solution's IK branch with the seed's (None when the arm's kinematics are unknown).
    """

    q: np.ndarray
    pos_error: float
    rot_error: float
    branch: str | None
    same_branch: bool | None


def solve_pose_ik(plant, plant_context, frame_T, X_WT_target: RigidTransform, q_seed,
                  model_instance, pos_tol: float = 1e-6, rot_tol: float = 1e-6,
                  min_distance: float | None = None, arm: ArmKinematics | str | None = None,
                  ) -> PoseIKResult | None:
    """Solve for the positions of ``model_instance`` that put ``frame_T`` at ``X_WT_target``.

    Only ``model_instance``'s positions are free; every other position stays at its value in
    ``plant_context``. The position error of T's origin is bounded by ``pos_tol`` [m] (norm),
    the rotation error by ``rot_tol`` [rad]. ``min_distance`` [m], if given, adds Drake's
    minimum-distance constraint over all collision pairs; then ``plant_context`` must come from
    a diagram context with the plant connected to a SceneGraph. ``q_seed`` [rad] is the initial
    guess for ``model_instance`` (seed it from :meth:`ArmKinematics.ik_all`).
    ``arm`` (or the model instance's name, if it is a shipped arm) gives the branch labels.
    ``plant_context`` is not modified. Returns None if the solver does not converge to the
    tolerances.
    """
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import Solve

    if not np.all(np.isfinite(X_WT_target.GetAsMatrix4())):
        raise InputError("IK target pose X_WT_target is not finite")
    q_seed = np.asarray(q_seed, dtype=float)
    if q_seed.shape != (plant.num_positions(model_instance),) or not np.all(np.isfinite(q_seed)):
        raise InputError(f"q_seed must be {plant.num_positions(model_instance)} finite numbers")
    if pos_tol <= 0.0 or rot_tol <= 0.0:
        raise InputError("pos_tol and rot_tol must be positive")

    q_saved = plant.GetPositions(plant_context).copy()
    try:
        ik = InverseKinematics(plant, plant_context, with_joint_limits=True)
        prog = ik.get_mutable_prog()
        q_vars = ik.q()
        nq = plant.num_positions()
        index = plant.GetPositionsFromArray(model_instance, np.arange(nq, dtype=float))
        index = np.round(index).astype(int)
        fixed = np.setdiff1d(np.arange(nq), index)
        if fixed.size:
            prog.AddBoundingBoxConstraint(q_saved[fixed], q_saved[fixed], q_vars[fixed])
        world = plant.world_frame()
        p_WT = X_WT_target.translation()
        half_box = pos_tol / math.sqrt(3.0)  # box inscribed in the pos_tol ball
        ik.AddPositionConstraint(frame_T, np.zeros(3), world, p_WT - half_box, p_WT + half_box)
        ik.AddOrientationConstraint(world, X_WT_target.rotation(), frame_T, RotationMatrix(),
                                    rot_tol)
        if min_distance is not None:
            ik.AddMinimumDistanceLowerBoundConstraint(min_distance)
        q0 = q_saved.copy()
        q0[index] = q_seed
        prog.SetInitialGuess(q_vars, q0)
        # Pull towards the seed so the solution stays on its branch when it can.
        prog.AddQuadraticErrorCost(np.eye(index.size), q_seed, q_vars[index])
        result = Solve(prog)
        if not result.is_success():
            return None
        q_full = polish_pose(plant, plant_context, frame_T, X_WT_target,
                              result.GetSolution(q_vars), index)
        if not prog.CheckSatisfied(prog.GetAllConstraints(), q_full, 1e-6):
            return None
        plant.SetPositions(plant_context, q_full)
        X_WT = plant.CalcRelativeTransform(plant_context, world, frame_T)
    finally:
        plant.SetPositions(plant_context, q_saved)
    pos_err, rot_err = pose_error(X_WT_target, X_WT)
    if pos_err > pos_tol or rot_err > rot_tol:
        return None
    q = q_full[index]
    if isinstance(arm, str):
        arm = arm_kinematics(arm)
    if arm is None:
        name = plant.GetModelInstanceName(model_instance)
        arm = arm_kinematics(name) if name in ARMS else None
    if arm is None or q.shape != (6,):
        return PoseIKResult(q, pos_err, rot_err, None, None)
    branch = arm.branch_of(q)
    return PoseIKResult(q, pos_err, rot_err, branch, branch == arm.branch_of(q_seed))
