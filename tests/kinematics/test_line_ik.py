"""Dense IK along straight flange lines (``line_ik``): the batched analytic path equals the
Newton stepping sample for sample (same fractions, the same errors), follows wrist joints
continuously past ±π, and the line's poses equal Drake's ``PiecewisePose.MakeLinear``.

Frames: B arm base, F flange. Units: m, rad.
"""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.trajectories import PiecewisePose

from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.common import wrap_to_limits, wrap_to_limits_batch
from drake_masonry.kinematics.line_ik import LineIKError, line_ik, line_poses, newton_line_ik

ARMS = ["ur10e", "irb4600"]


def _random_lines(arm, n: int, seed: int):
    """``n`` lines (q0, X0, X1): random start within ±π, 0.3 m / 0.5 rad random moves."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q0 = rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi))
        X0 = arm.fk(q0)
        X1 = RigidTransform(X0.rotation() @ RotationMatrix(RollPitchYaw(rng.normal(size=3) * 0.5)),
                            X0.translation() + rng.normal(size=3) * 0.3)
        yield q0, X0, X1


def _outcome(fn, *args):
    try:
        return fn(*args), None
    except LineIKError as e:
        return None, str(e)


@pytest.mark.parametrize("name", ARMS)
def test_line_ik_equals_newton_stepping(name):
    """Same verdict and message, same samples; each sample within Newton's tolerance (1e-10
    per pose component) mapped through the Jacobian: |Δq| ≤ 3e-10 / σ_min(J)."""
    arm = arm_kinematics(name)
    counts = {"ok": 0, "refined": 0, "beyond_pi": 0, "error": 0}
    for q0, X0, X1 in _random_lines(arm, 120, seed=5):
        (path, err), (ref, ref_err) = _outcome(line_ik, arm, X0, X1, q0), _outcome(
            newton_line_ik, arm, X0, X1, q0)
        assert err == ref_err
        if err is not None:
            counts["error"] += 1
            continue
        assert path.shape == ref.shape
        np.testing.assert_array_equal(path[0], q0)
        for q, q_ref in zip(path, ref, strict=True):
            sigma_min = np.linalg.svd(arm.jacobian(q), compute_uv=False)[-1]
            assert np.max(np.abs(q - q_ref)) <= 1e-12 + 3e-10 / sigma_min
        assert np.max(np.abs(np.diff(path, axis=0))) <= 0.05
        counts["ok"] += 1
        n_uniform = max(1, math.ceil(max(np.linalg.norm(X1.translation() - X0.translation())
                                         / 0.01, (X0.rotation().inverse() @ X1.rotation())
                                         .ToAngleAxis().angle() / 0.05))) + 1
        counts["refined"] += len(path) > n_uniform
        counts["beyond_pi"] += bool(np.any(np.abs(path) > np.pi))
    assert min(counts.values()) >= 5, counts  # every kind of line was exercised


def test_line_ik_wrist_passes_pi_continuously():
    """A turn of 0.28 rad about the flange axis from q6 = π − 0.1: only q6 moves, to π + 0.18."""
    arm = arm_kinematics("ur10e")
    q0 = np.array([0.3, -1.9, 1.6, -1.3, -1.57, math.pi - 0.1])
    X0 = arm.fk(q0)
    X1 = X0 @ RigidTransform(RotationMatrix.MakeZRotation(0.28))
    path = line_ik(arm, X0, X1, q0)
    assert len(path) == 7  # 0.28 rad in 6 steps (≤ 0.05 rad each)
    np.testing.assert_allclose(path[:, :5], np.tile(q0[:5], (7, 1)), atol=1e-12)
    np.testing.assert_allclose(path[:, 5], q0[5] + np.linspace(0, 0.28, 7), atol=1e-12)
    np.testing.assert_allclose(path, newton_line_ik(arm, X0, X1, q0), rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ARMS)
def test_line_ik_errors(name):
    arm = arm_kinematics(name)
    q0 = {"ur10e": np.array([0.3, -1.9, 1.6, -1.3, -1.57, 0.0]),
          "irb4600": np.array([0.2, 0.3, 0.1, 0.4, 0.8, 0.0])}[name]
    X0 = arm.fk(q0)
    far = RigidTransform(X0.rotation(), X0.translation() + [3.0, 0.0, 0.0])
    with pytest.raises(LineIKError, match=r"^no IK along the straight line \(singularity or "
                                          r"out of reach\)$"):
        line_ik(arm, X0, far, q0)
    q0[5] = arm.upper[5] - 0.1
    X0 = arm.fk(q0)
    turned = X0 @ RigidTransform(RotationMatrix.MakeZRotation(0.3))
    with pytest.raises(LineIKError, match="^the straight line leaves the joint limits$"):
        line_ik(arm, X0, turned, q0)


def test_line_poses_equal_drakes_linear_pose_trajectory():
    X0 = RigidTransform(RollPitchYaw(0.3, -1.2, 2.5), [0.4, -0.2, 0.7])
    X1 = RigidTransform(RollPitchYaw(-2.9, 0.4, -0.6), [0.1, 0.5, 0.3])
    fs = np.linspace(0.0, 1.0, 23)
    line = PiecewisePose.MakeLinear([0.0, 1.0], [X0, X1])
    np.testing.assert_allclose(line_poses(X0, X1, fs),
                               [line.GetPose(f).GetAsMatrix4() for f in fs], rtol=0, atol=1e-14)


def test_wrap_to_limits_batch_equals_nearest_representative():
    """Against enumerating every representative q + 2πk in the limits (nearest to q_ref)."""
    rng = np.random.default_rng(3)
    lower = np.array([-2 * math.pi, -math.pi, -2.0, -7.0, -1.0, -4 * math.pi])
    upper = np.array([2 * math.pi, math.pi / 2, 3.0, 7.0, 1.0, 4 * math.pi])
    Q = rng.uniform(-10, 10, (300, 6))
    ref = rng.uniform(-8, 8, (300, 6))
    out, ok = wrap_to_limits_batch(Q, lower, upper, ref)
    for q, r, o, good in zip(Q, ref, out, ok, strict=True):
        expect = []
        for i in range(6):
            k = np.arange(math.ceil((lower[i] - 1e-9 - q[i]) / (2 * math.pi)),
                          math.floor((upper[i] + 1e-9 - q[i]) / (2 * math.pi)) + 1)
            cand = q[i] + 2 * math.pi * k
            expect.append(np.clip(cand[np.argmin(np.abs(cand - r[i]))], lower[i], upper[i])
                          if len(cand) else None)
        assert good == all(e is not None for e in expect)
        if good:
            np.testing.assert_array_equal(o, expect)
            np.testing.assert_array_equal(wrap_to_limits(q, lower, upper, r), expect)
    assert 0 < ok.sum() < len(ok)
