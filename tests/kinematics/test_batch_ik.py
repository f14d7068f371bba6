"""Batched analytic IK (``ArmKinematics.ik_batch``): agrees with the per-pose solver and with
FK on every branch, labels its branches like ``branch_of``, and rejects bad input.

Frames: B arm base, F flange. Units: m, rad.
"""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drake_masonry.kinematics.arm import ARMS, arm_kinematics
from drake_masonry.kinematics.common import BRANCHES, wrap_pi
from drake_masonry.spec.errors import InputError

N = 400


def random_poses(arm, n: int, seed: int):
    """``n`` flange poses (n, 4, 4) from random q within the limits (each angle within ±π)."""
    rng = np.random.default_rng(seed)
    Q = rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), size=(n, 6))
    return Q, arm.fk_batch(Q)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_batch_agrees_with_per_pose_solver_and_fk(name):
    dut = arm_kinematics(name)
    Q, T = random_poses(dut, N, seed=3)
    T[: N // 4, :3, 3] *= 3.0  # a quarter out of reach (or nearly): fewer or no solutions
    batch = dut.ik_batch(T)
    assert batch.q.shape == (N, 8, 6) and batch.valid.shape == (N, 8)
    assert np.all(np.isnan(batch.q[~batch.valid]))
    assert np.all(np.abs(batch.q[batch.valid]) <= math.pi)
    for i in range(N):
        per_pose = dut.ik_raw(RigidTransform(T[i]))
        assert len(per_pose) == batch.valid[i].sum()
        for sol, k in zip(per_pose, np.flatnonzero(batch.valid[i])):
            assert BRANCHES[batch.branch[i, k]] == sol.branch
            # same angles; FK of the batched solution reaches the pose within 1e-9 m
            assert np.max(np.abs(wrap_pi(sol.q - batch.q[i, k]))) < 1e-12
    T_sol = dut.fk_batch(batch.q[batch.valid])
    T_goal = np.repeat(T, 8, axis=0)[batch.valid.reshape(-1)]
    assert np.max(np.linalg.norm(T_sol[:, :3, 3] - T_goal[:, :3, 3], axis=1)) < 1e-9
    assert np.max(np.abs(T_sol[:, :3, :3] - T_goal[:, :3, :3])) < 1e-9
    # In-reach poses: every branch label appears once, computed without FK, as branch_of says.
    reachable = batch.valid[N // 4:]
    assert np.mean(reachable.sum(axis=1) == 8) > 0.6
    codes = dut.branch_codes(batch.q[batch.valid])
    assert np.array_equal(codes, batch.branch[batch.valid])
    for i in range(N // 4, N):
        ks = np.flatnonzero(batch.valid[i])
        assert len(set(batch.branch[i, ks])) == len(ks)
    # The configuration each pose came from is among its solutions.
    d = np.abs(wrap_pi(batch.q[N // 4:] - Q[N // 4:, None, :])).max(axis=2)
    assert np.all(np.nanmin(d, axis=1) < 1e-7)


@pytest.mark.parametrize("name", ["ur10e", "irb4600"])
def test_batch_wrist_singularity_takes_reference_per_pose(name):
    dut = arm_kinematics(name)
    Q = np.deg2rad([[10, -80 if name == "ur10e" else 20, 60, 40, 0, 25],
                    [-30, -100 if name == "ur10e" else 30, 45, -20, 0, -60]])
    batch = dut.ik_batch(dut.fk_batch(Q), q_ref=Q)
    for i in range(2):
        d = np.abs(wrap_pi(batch.q[i] - Q[i])).max(axis=1)
        assert np.nanmin(d) < 1e-9
    T_sol = dut.fk_batch(batch.q[batch.valid])
    assert np.allclose(T_sol, np.repeat(dut.fk_batch(Q), 8, 0)[batch.valid.reshape(-1)],
                       atol=1e-9)


def test_batch_matches_the_peer_solver():
    """ur-analytic-ik (an independent C++ implementation) finds the same UR10e solutions."""
    peer = pytest.importorskip("ur_analytic_ik")
    dut = arm_kinematics("ur10e")
    _, T = random_poses(dut, 200, seed=5)
    batch = dut.ik_batch(T)
    for i in range(len(T)):
        theirs = np.array(peer.ur10e.inverse_kinematics(np.ascontiguousarray(T[i])))
        ours = batch.q[i, batch.valid[i]]
        assert len(theirs) == len(ours)
        d = np.abs(wrap_pi(ours[:, None, :] - theirs[None, :, :])).max(axis=2)
        assert np.all(d.min(axis=1) < 1e-7)


def test_batch_bad_input():
    dut = arm_kinematics("ur10e")
    T = np.tile(np.eye(4), (3, 1, 1))
    T[2, 0, 3] = math.nan
    with pytest.raises(InputError, match=r"X_BF\[2\] is not finite"):
        dut.ik_batch(T)
    with pytest.raises(InputError, match=r"must be \(n, 4, 4\)"):
        dut.ik_batch(np.zeros((3, 3, 3)))
    with pytest.raises(InputError, match=r"q_ref must be \(6,\) or \(3, 6\)"):
        dut.ik_batch(np.tile(np.eye(4), (3, 1, 1)), q_ref=np.zeros((2, 6)))
    assert not dut.ik_batch(RigidTransform([5.0, 0.0, 0.0])).valid.any()


@pytest.mark.parametrize("name", sorted(ARMS))
def test_batch_in_parts_is_the_batch_at_once(name, monkeypatch):
    """A batch larger than ``IK_CHUNK`` is solved in parts with the solutions, validity and
    branch codes of one batch, bit for bit, with and without per-pose references."""
    arm = arm_kinematics(name)
    q, X = random_poses(arm, 50, 7)
    monkeypatch.setattr(type(arm), "IK_CHUNK", 7)
    for ref in (None, q):
        parts, whole = arm.ik_batch(X, ref), arm._ik_batch(X, ref)
        assert np.array_equal(parts.q, whole.q, equal_nan=True)
        assert np.array_equal(parts.valid, whole.valid)
        assert np.array_equal(parts.branch, whole.branch)
        assert parts.valid.sum() >= 50
