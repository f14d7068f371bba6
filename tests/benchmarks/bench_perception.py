"""Benchmark of the brick scan: simulate_scan + estimate_brick at the default laser settings,
and reading a recorded scan CSV back.

Frames: W world, S laser, O brick (top-face centre). Units in code: m, rad, s; printed figures
in mm, degrees, ms; times are CPU seconds (``time.process_time``). Prints figures only (no
timed assertions). Run: ``pytest tests/benchmarks/bench_perception.py -m benchmark -s``.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import trimesh

from drake_masonry.sensing.brick_estimate import estimate_brick
from drake_masonry.sensing.raster import brick_scan_raster
from drake_masonry.sensing.scan import ScanData
from drake_masonry.sensing.scan_sim import brick_mesh, simulate_scan
from drake_masonry.spec.cell import LaserSpec
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import pose_error, yaw_transform

SIZE_NOM = np.array([0.240, 0.115, 0.071])  # [m]
PLATFORM_Z = 0.40  # [m]
X_WOnom = yaw_transform(0.3, [0.5, 0.0, PLATFORM_Z + SIZE_NOM[2]])


def _platform():
    X = trimesh.transformations.translation_matrix([0.5, 0.0, PLATFORM_Z - 0.01])
    return trimesh.creation.box(extents=[0.8, 0.6, 0.02], transform=X)


def _run(laser: LaserSpec, n: int, seed: int):
    """(worst [translation [m], yaw [rad], size [m]], t_sim [s], t_est [s], rays, scan time [s])
    per scan; times in CPU seconds."""
    rng = np.random.default_rng(seed)
    platform = _platform()
    passes = brick_scan_raster(X_WOnom, SIZE_NOM, laser)
    worst = np.zeros(3)
    t_sim = t_est = 0.0
    rays = 0
    duration = 0.0
    for i in range(n):
        size = SIZE_NOM + rng.uniform(-0.002, 0.002, 3)
        dxy = rng.uniform(-0.01, 0.01, 2)
        X_WO = X_WOnom @ yaw_transform(rng.uniform(-0.05, 0.05),
                                       [dxy[0], dxy[1], size[2] - SIZE_NOM[2]])
        mesh = trimesh.util.concatenate([platform, brick_mesh(X_WO, size)])
        t0 = time.process_time()
        scan = simulate_scan(passes, mesh, laser, np.random.default_rng(i))
        t1 = time.process_time()
        est = estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM, label=f"b{i}")
        t2 = time.process_time()
        t_sim += t1 - t0
        t_est += t2 - t1
        rays += len(scan)
        duration = float(scan.t[-1])  # same passes every time
        dp, da = pose_error(X_WO, est.X_WO)
        worst = np.maximum(worst, [dp, da, float(np.max(np.abs(est.size - size)))])
    return worst, t_sim / n, t_est / n, rays / n, duration


@pytest.mark.benchmark
def test_bench_brick_scan():
    print(f"\ntrimesh ray backend: {'embree' if trimesh.ray.has_embree else 'rtree'}")
    print("setting                      rays/scan  sim [ms CPU]  est [ms CPU]  sim rays/s [M]  "
          "sim+est rays/s [M]  scan time [s]  worst dp [mm]  worst yaw [deg]  "
          "worst size [mm]  (20 seeded poses)")
    cases = [("default (σ 0.05 mm)", LaserSpec()),
             ("zero noise", LaserSpec(noise_sigma=0.0)),
             ("σ 0.5 mm, 5 % dropouts", LaserSpec(noise_sigma=5e-4, dropout_prob=0.05)),
             ("pass spacing 20 mm", LaserSpec(pass_spacing=0.02)),
             ("pass spacing 30 mm", LaserSpec(pass_spacing=0.03)),
             ("scan speed 0.25 m/s", LaserSpec(scan_speed=0.25))]
    for name, laser in cases:
        try:
            worst, t_sim, t_est, rays, dur = _run(laser, 20, seed=2024)
        except InputError as e:  # a setting too sparse for the estimate: report, do not time
            print(f"{name:28s} refused: {e}")
            continue
        print(f"{name:28s} {rays:9.0f}  {t_sim * 1e3:12.1f}  {t_est * 1e3:12.1f}  "
              f"{rays / t_sim / 1e6:14.2f}  {rays / (t_sim + t_est) / 1e6:18.2f}  "
              f"{dur:13.1f}  {worst[0] * 1e3:13.4f}  "
              f"{math.degrees(worst[1]):15.5f}  {worst[2] * 1e3:15.4f}")


@pytest.mark.benchmark
def test_bench_scan_csv_round_trip(tmp_path):
    laser = LaserSpec()
    mesh = trimesh.util.concatenate([_platform(), brick_mesh(X_WOnom, SIZE_NOM)])
    scan = simulate_scan(brick_scan_raster(X_WOnom, SIZE_NOM, laser), mesh, laser,
                         np.random.default_rng(0))
    path = tmp_path / "scan.csv"
    t0 = time.process_time()
    scan.to_csv(path)
    t1 = time.process_time()
    back = ScanData.from_csv(path, laser.X_TS.to_rigid_transform())
    t2 = time.process_time()
    assert len(back) == len(scan)
    print(f"\nscan CSV: {len(scan)} samples, {path.stat().st_size / 1e6:.2f} MB; write "
          f"{(t1 - t0) * 1e3:.0f} ms CPU, read {(t2 - t1) * 1e3:.0f} ms CPU "
          f"({len(scan) / (t2 - t1) / 1e3:.0f} k samples/s)")
