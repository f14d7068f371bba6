"""Benchmark (prints, never asserts a time): analytic IK, all 8 branches, poses per CPU second.

Our batched solver (``ArmKinematics.ik_batch``) on the UR10e and the IRB 4600, the per-pose
``ik_raw``, and the peer ``ur-analytic-ik`` (C++ with Python bindings, test extra) on the same
UR10e poses in the same run when it is installed.

Run: ``pytest tests/benchmarks/bench_ik.py -m benchmark -s``
"""

import time

import numpy as np
import pytest

from drake_masonry.kinematics.arm import arm_kinematics

N_POSES = 100_000


def _cpu_rate(fn, n: int, repeats: int = 5) -> float:
    """Best of ``repeats``: ``n`` / CPU seconds of ``fn()``."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return n / best


def _poses(arm, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lower, upper = np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi)
    return arm.fk_batch(rng.uniform(lower, upper, size=(n, 6)))


@pytest.mark.benchmark
def test_bench_ik_all_branches():
    print(f"\n[bench_ik] {time.strftime('%Y-%m-%d')} 2-core machine, {N_POSES:,} random poses, "
          "all branches, best of 5 (CPU s)")
    for name in ("ur10e", "irb4600"):
        arm = arm_kinematics(name)
        T = _poses(arm, N_POSES)
        result = arm.ik_batch(T)
        rate = _cpu_rate(lambda arm=arm, T=T: arm.ik_batch(T), N_POSES)
        few = [arm.fk(q) for q in np.random.default_rng(1).uniform(-3, 3, (500, 6))]
        rate_one = _cpu_rate(lambda arm=arm, few=few: [arm.ik_raw(X) for X in few], len(few),
                             repeats=3)
        print(f"  {name:8s} ik_batch: {rate:12,.0f} poses/s ({result.valid.sum() / N_POSES:.2f} "
              f"solutions per pose); ik_raw per pose: {rate_one:,.0f} poses/s")
    try:
        import ur_analytic_ik
    except ImportError:
        print("  ur-analytic-ik: not installed (pip install ur-analytic-ik)")
        return
    arm = arm_kinematics("ur10e")
    T = _poses(arm, N_POSES)
    peer = [np.ascontiguousarray(t) for t in T]
    rate_peer = _cpu_rate(lambda: [ur_analytic_ik.ur10e.inverse_kinematics(t) for t in peer],
                          N_POSES, repeats=3)
    n_peer = sum(len(ur_analytic_ik.ur10e.inverse_kinematics(t)) for t in peer)
    n_ours = int(arm.ik_batch(T).valid.sum())
    print(f"  ur10e    ur-analytic-ik (per-pose calls, same poses): {rate_peer:12,.0f} poses/s "
          f"({n_peer / N_POSES:.3f} solutions per pose; ours {n_ours / N_POSES:.3f})")
