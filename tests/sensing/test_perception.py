"""Tests of drake_masonry.sensing: rasters, simulated/recorded scans, brick and course estimates.

Frames: W world, T TCP, S laser (+z along the beam), O brick (top-face centre). Units: m, rad.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from pydantic import ValidationError
from pydrake.math import RigidTransform, RotationMatrix
from shapely.geometry import Polygon

from drake_masonry.sensing.brick_estimate import estimate_brick
from drake_masonry.sensing.course_top import estimate_course_top
from drake_masonry.sensing.raster import (
    brick_scan_raster,
    course_top_raster,
    scan_raster,
    sensor_down,
)
from drake_masonry.sensing.scan import ScanData
from drake_masonry.sensing.scan_sim import brick_mesh, simulate_scan
from drake_masonry.spec.cell import LaserSpec
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import model_to_yaml, validate_model
from drake_masonry.spec.poses import pose, pose_error, yaw_transform

SIZE_NOM = np.array([0.240, 0.115, 0.071])  # [m] length, width, height
PLATFORM_Z = 0.40  # [m] pickup platform surface
NOM_YAW = 0.3  # [rad]
X_WOnom = yaw_transform(NOM_YAW, [0.5, 0.0, PLATFORM_Z + SIZE_NOM[2]])


def platform_mesh(z=PLATFORM_Z):
    X = trimesh.transformations.translation_matrix([0.5, 0.0, z - 0.01])
    return trimesh.creation.box(extents=[0.8, 0.6, 0.02], transform=X)


def random_brick(rng, scatter_xy=0.01, scatter_yaw=math.radians(3), tol=0.002):
    """A true brick near X_WOnom: (X_WO, size) with pickup scatter and size deviation."""
    size = SIZE_NOM + rng.uniform(-tol, tol, 3)
    dxy = rng.uniform(-scatter_xy, scatter_xy, 2)
    X_WO = X_WOnom @ yaw_transform(rng.uniform(-scatter_yaw, scatter_yaw),
                                   [dxy[0], dxy[1], size[2] - SIZE_NOM[2]])
    return X_WO, size


def scan_brick(X_WO, size, laser, seed, extra=(), passes=None, nominal=X_WOnom):
    mesh = trimesh.util.concatenate([platform_mesh(), brick_mesh(X_WO, size), *extra])
    if passes is None:
        passes = brick_scan_raster(nominal, SIZE_NOM, laser)
    return simulate_scan(passes, mesh, laser, np.random.default_rng(seed))


def brick_errors(X_WO, size, est):
    dp, da = pose_error(X_WO, est.X_WO)
    return dp, da, np.abs(est.size - size)


# ---------------------------------------------------------------------------- LaserSpec
def test_laser_spec_defaults_and_yaml_round_trip():
    dut = LaserSpec()
    assert dut.noise_sigma == pytest.approx(5e-5)
    assert dut.sample_spacing == pytest.approx(1e-4)
    back = validate_model(__import__("yaml").safe_load(model_to_yaml(dut)), LaserSpec, "x")
    assert back == dut


def test_laser_spec_rejects_bad_values():
    with pytest.raises(ValidationError, match="range_max"):
        LaserSpec(range_min=0.3, range_max=0.2)
    with pytest.raises(InputError, match="field 'noise_sigma'"):
        validate_model({"noise_sigma": -1.0}, LaserSpec, "cell.yaml")
    with pytest.raises(InputError, match="field 'dropout_prob'"):
        validate_model({"dropout_prob": 1.0}, LaserSpec, "cell.yaml")


# ---------------------------------------------------------------------------- rasters
def test_scan_raster_axis_aligned_boustrophedon():
    dut = scan_raster([1.0, 2.0, 0.5], 0.0, [0.2, 0.1], 0.15, 0.01, margin=0.0)
    assert len(dut) == 10
    for k, (X_a, X_b) in enumerate(dut):
        p_a, p_b = X_a.translation(), X_b.translation()
        assert p_a[2] == pytest.approx(0.65) and p_b[2] == pytest.approx(0.65)
        assert p_a[1] == pytest.approx(p_b[1])
        assert p_a[1] == pytest.approx(2.0 - 0.045 + 0.01 * k)
        assert abs(p_b[0] - p_a[0]) == pytest.approx(0.2)
        assert np.sign(p_b[0] - p_a[0]) == (1 if k % 2 == 0 else -1)  # alternating
        # Beam points down.
        assert np.allclose(X_a.rotation().matrix()[:, 2], [0, 0, -1])


def test_scan_raster_angled_chords_stay_in_rectangle():
    c, yaw, ext, m = np.array([0.5, 0.0, 0.471]), 0.3, np.array([0.24, 0.115]), 0.03
    dut = scan_raster(c, yaw, ext, 0.15, 0.01, margin=m, pass_angle=math.pi / 4)
    X_WL = yaw_transform(yaw, c)
    half = ext / 2 + m
    total = 0.0
    for X_a, X_b in dut:
        for X in (X_a, X_b):
            p_L = X_WL.inverse() @ X.translation()
            assert np.all(np.abs(p_L[:2]) <= half + 1e-9)
            assert p_L[2] == pytest.approx(0.15)
        d_L = X_WL.rotation().inverse() @ (X_b.translation() - X_a.translation())
        assert abs(abs(math.atan2(d_L[1], d_L[0])) % math.pi - math.pi / 4) < 1e-9 or \
            abs(abs(math.atan2(d_L[1], d_L[0])) - 3 * math.pi / 4) < 1e-9
        total += np.linalg.norm(d_L)
    # Path length ≈ area / pass_spacing.
    assert total == pytest.approx(4 * half[0] * half[1] / 0.01, rel=0.02)


def test_scan_raster_rejects_bad_input():
    with pytest.raises(InputError, match="pass_spacing"):
        scan_raster([0, 0, 0], 0.0, [0.1, 0.1], 0.15, 0.0)
    with pytest.raises(InputError, match="center_W"):
        scan_raster([0, 0, math.nan], 0.0, [0.1, 0.1], 0.15, 0.01)


# ---------------------------------------------------------------------------- simulation
def test_simulate_scan_flat_plate_distances_and_sampling():
    laser = LaserSpec(noise_sigma=0.0)
    passes = scan_raster([0.5, 0.0, PLATFORM_Z], 0.0, [0.1, 0.05], 0.2, 0.01)
    dut = simulate_scan(passes, [platform_mesh()], laser, np.random.default_rng(0))
    assert len(dut) == len(dut.t) == dut.X_WS.shape[0] == dut.p_W.shape[0]
    assert np.allclose(dut.distance, 0.2, atol=1e-9)
    assert np.allclose(dut.p_W[:, 2], PLATFORM_Z, atol=1e-9)
    step = np.linalg.norm(np.diff(dut.p_WS[dut.pass_index == 0], axis=0), axis=1)
    assert np.allclose(step, laser.sample_spacing)
    assert np.all(np.diff(dut.t) > 0)
    # X_WT is consistent with X_TS (identity by default).
    assert np.allclose(dut.X_WT, dut.X_WS)


def test_simulate_scan_range_noise_dropout_and_repeatability():
    far = scan_raster([0.5, 0.0, PLATFORM_Z], 0.0, [0.1, 0.05], 0.40, 0.01)
    out = simulate_scan(far, platform_mesh(), LaserSpec(), np.random.default_rng(0))
    assert np.all(np.isnan(out.distance)) and np.all(np.isnan(out.p_W))  # beyond range_max

    laser = LaserSpec(dropout_prob=0.2)
    passes = scan_raster([0.5, 0.0, PLATFORM_Z], 0.0, [0.1, 0.05], 0.2, 0.01)
    a = simulate_scan(passes, platform_mesh(), laser, np.random.default_rng(7))
    b = simulate_scan(passes, platform_mesh(), laser, np.random.default_rng(7))
    np.testing.assert_array_equal(a.distance, b.distance)
    drop = np.mean(np.isnan(a.distance))
    assert 0.17 < drop < 0.23
    err = a.distance[np.isfinite(a.distance)] - 0.2
    assert np.std(err) == pytest.approx(laser.noise_sigma, rel=0.05)


# ---------------------------------------------------------------------------- brick estimate
def test_estimate_brick_default_noise_within_0p2mm_0p1deg():
    laser = LaserSpec()
    rng = np.random.default_rng(2024)
    worst = np.zeros(3)
    for i in range(20):
        X_WO, size = random_brick(rng)
        scan = scan_brick(X_WO, size, laser, seed=i)
        est = estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM, label=f"b{i}")
        dp, da, dsize = brick_errors(X_WO, size, est)
        worst = np.maximum(worst, [dp, da, dsize.max()])
        assert est.n_points > 1000 and min(est.n_edge_points) >= 5
        # 45° passes cross the long edges (±y of O) about twice as often as the ends (±x).
        assert min(est.n_edge_points[1::2]) > max(est.n_edge_points[0::2])
        assert est.residual_rms == pytest.approx(laser.noise_sigma, rel=0.2)
    assert worst[0] <= 2e-4, f"translation error {worst[0] * 1e3:.3f} mm"
    assert worst[1] <= math.radians(0.1), f"yaw error {math.degrees(worst[1]):.4f} deg"
    assert worst[2] <= 2e-4, f"size error {worst[2] * 1e3:.3f} mm"


def zero_noise_bound(laser: LaserSpec, width: float, corner: float = 1e-3):
    """The sampling bound (module docstring): (translation [m], yaw [rad], size [m]).

    e = ds/2 per transition; transitions along an edge are h = pass_spacing / sin(40°) apart
    (45° passes, brick within ±5° of nominal), so the shortest edge's transitions span
    D ≥ width − 2(h + c); yaw ≤ 3e/D; edge offsets ≤ e + (h/2 + c)·yaw; centre per axis the
    same (√2 for the norm); length/width ≤ twice the edge offset bound.
    """
    e = laser.sample_spacing / 2
    h = laser.pass_spacing / math.sin(math.radians(40))
    D = width - 2 * (h + corner)
    yaw = 3 * e / D
    edge = e + (h / 2 + corner) * yaw
    return math.sqrt(2) * edge, yaw, 2 * edge


def test_estimate_brick_zero_noise_within_sampling_bound():
    laser = LaserSpec(noise_sigma=0.0)
    b_p, b_yaw, b_size = zero_noise_bound(laser, SIZE_NOM[1])
    # Stated numbers for the defaults: ≈ 0.09 mm, 0.105°, 0.13 mm.
    assert b_p < 1e-4 and b_yaw < math.radians(0.11) and b_size < 1.4e-4
    rng = np.random.default_rng(5)
    for i in range(10):
        X_WO, size = random_brick(rng, scatter_yaw=math.radians(5))
        scan = scan_brick(X_WO, size, laser, seed=i)
        est = estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM)
        dp, da, dsize = brick_errors(X_WO, size, est)
        assert dp <= b_p and da <= b_yaw
        assert np.all(dsize[:2] <= b_size)
        assert dsize[2] <= 1e-9  # height is exact without noise
        # Every transition lies within ds/2 of the fitted edge (up to the fit's own error).
        assert est.edge_residual <= laser.sample_spacing / 2


@pytest.mark.parametrize("factor", [0.1, 1.0, 10.0])
def test_estimate_brick_noise_levels(factor):
    laser = LaserSpec(noise_sigma=5e-5 * factor)
    X_WO, size = random_brick(np.random.default_rng(11))
    est = estimate_brick(scan_brick(X_WO, size, laser, 3), PLATFORM_Z, X_WOnom, SIZE_NOM)
    dp, da, dsize = brick_errors(X_WO, size, est)
    assert dp <= 2e-4 and da <= math.radians(0.1) and dsize.max() <= 2e-4


def test_estimate_brick_with_dropouts_tilted_sensor_and_unknown_platform():
    laser = LaserSpec(dropout_prob=0.05)
    X_WO, size = random_brick(np.random.default_rng(12))
    R_WS = RotationMatrix.MakeYRotation(math.radians(5)) @ sensor_down(NOM_YAW + math.pi / 4)
    passes = scan_raster(X_WOnom.translation(), NOM_YAW, SIZE_NOM[:2], 0.15, 0.01, 0.03,
                             R_WS=R_WS, pass_angle=math.pi / 4)
    scan = scan_brick(X_WO, size, laser, 4, passes=passes)
    est = estimate_brick(scan, None, X_WOnom, SIZE_NOM)
    dp, da, dsize = brick_errors(X_WO, size, est)
    assert est.platform_z == pytest.approx(PLATFORM_Z, abs=1e-5)
    assert dp <= 2e-4 and da <= math.radians(0.1) and dsize.max() <= 2e-4


def test_estimate_brick_resolves_180deg_symmetry_toward_nominal():
    laser = LaserSpec()
    X_WO = X_WOnom @ yaw_transform(math.radians(2.0))
    scan = scan_brick(X_WO, SIZE_NOM, laser, 0)
    # Nominal pointing the other way: the estimate is the same brick turned by 180°.
    X_WOflip = X_WOnom @ yaw_transform(math.pi)
    est = estimate_brick(scan, PLATFORM_Z, X_WOflip, SIZE_NOM)
    dp, da = pose_error(X_WO @ yaw_transform(math.pi), est.X_WO)
    assert dp <= 2e-4 and da <= math.radians(0.1)
    _, da_nom = pose_error(X_WOflip, est.X_WO)
    assert da_nom <= math.radians(2.5)
    # And with the nominal as is, the estimate matches the truth directly.
    est2 = estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM)
    assert pose_error(X_WO, est2.X_WO)[1] <= math.radians(0.1)
    np.testing.assert_allclose(est.size, est2.size)


def test_estimate_brick_ignores_a_neighbouring_brick():
    laser = LaserSpec()
    X_WO, size = random_brick(np.random.default_rng(3))
    X_WOnext = X_WOnom @ RigidTransform([0.0, SIZE_NOM[1] + 0.025, 0.0])  # 25 mm clearance
    scan = scan_brick(X_WO, size, laser, 1, extra=[brick_mesh(X_WOnext, SIZE_NOM)])
    est = estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM)
    dp, da, dsize = brick_errors(X_WO, size, est)
    assert dp <= 2e-4 and da <= math.radians(0.1) and dsize.max() <= 2e-4


def test_estimate_brick_too_few_points():
    laser = LaserSpec()
    passes = scan_raster([0.5, 0.25, PLATFORM_Z], 0.0, [0.1, 0.05], 0.2, 0.01)  # beside it
    scan = scan_brick(X_WOnom, SIZE_NOM, laser, 0, passes=passes)
    with pytest.raises(InputError, match=r"scan of brick B7: only 0 points on the top face, "
                                         r"need ≥ 50"):
        estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM, label="B7")


def test_estimate_brick_no_returns():
    laser = LaserSpec()
    passes = scan_raster(X_WOnom.translation(), NOM_YAW, SIZE_NOM[:2], 0.5, 0.01, 0.03)
    scan = scan_brick(X_WOnom, SIZE_NOM, laser, 0, passes=passes)  # all beyond range_max
    with pytest.raises(InputError, match="no laser returns"):
        estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM, label="B1")


def test_estimate_brick_partly_outside_the_scan():
    laser = LaserSpec()
    X_WO = X_WOnom @ RigidTransform([0.05, 0.0, 0.0])  # 50 mm off, margin 30 mm
    with pytest.raises(InputError, match="B2: brick partly outside the scan"):
        estimate_brick(scan_brick(X_WO, SIZE_NOM, laser, 0), PLATFORM_Z, X_WOnom, SIZE_NOM,
                           label="B2")


def test_estimate_brick_not_a_rectangle():
    laser = LaserSpec()
    # An L of two blocks of equal height (e.g. a broken brick next to a piece).
    X_WA = X_WOnom @ RigidTransform([-0.04, -0.02, 0.0])
    X_WB = X_WOnom @ RigidTransform([0.06, 0.02, 0.0])
    mesh = trimesh.util.concatenate([platform_mesh(), brick_mesh(X_WA, [0.14, 0.06, 0.071]),
                                     brick_mesh(X_WB, [0.1, 0.1, 0.071])])
    scan = simulate_scan(brick_scan_raster(X_WOnom, SIZE_NOM, laser), mesh, laser,
                             np.random.default_rng(0))
    with pytest.raises(InputError, match="B3: points do not form a rectangle"):
        estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM, label="B3")


def test_estimate_brick_passes_parallel_to_an_edge_are_refused():
    laser = LaserSpec()
    passes = brick_scan_raster(X_WOnom, SIZE_NOM, laser, pass_angle=0.0)
    scan = scan_brick(X_WOnom, SIZE_NOM, laser, 0, passes=passes)
    with pytest.raises(InputError, match="scan passes cross a long edge, need ≥ 3"):
        estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM, label="B4")


def test_estimate_brick_size_far_from_nominal():
    laser = LaserSpec()
    X_WO = X_WOnom @ yaw_transform(math.pi / 2)  # lying across: 90° from nominal
    scan = scan_brick(X_WO, SIZE_NOM, laser, 0,
                      passes=scan_raster(X_WOnom.translation(), NOM_YAW, [0.24, 0.24],
                                             0.15, 0.01, 0.03, pass_angle=math.pi / 4))
    with pytest.raises(InputError, match="does not match the nominal"):
        estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM, label="B5")


def test_estimate_brick_rejects_bad_nominal_size():
    scan = scan_brick(X_WOnom, SIZE_NOM, LaserSpec(), 0)
    with pytest.raises(InputError, match="size must be 3 positive numbers"):
        estimate_brick(scan, PLATFORM_Z, X_WOnom, [0.24, 0.115])


# ---------------------------------------------------------------------------- CSV
def test_csv_round_trip_gives_the_same_estimate(tmp_path):
    laser = LaserSpec(dropout_prob=0.01)
    X_TS = pose([0.03, -0.02, 0.05], [180.0, 0.0, 0.0])
    X_WO, size = random_brick(np.random.default_rng(8))
    mesh = trimesh.util.concatenate([platform_mesh(), brick_mesh(X_WO, size)])
    passes = brick_scan_raster(X_WOnom, SIZE_NOM, laser)
    scan = simulate_scan(passes, mesh, laser, np.random.default_rng(0), X_TS=X_TS)
    path = tmp_path / "scan.csv"
    scan.to_csv(path)
    back = ScanData.from_csv(path, X_TS)
    np.testing.assert_allclose(back.X_WS, scan.X_WS, atol=1e-12)
    np.testing.assert_array_equal(np.isnan(back.distance), np.isnan(scan.distance))
    np.testing.assert_allclose(back.p_W, scan.p_W, atol=1e-12)
    np.testing.assert_array_equal(back.pass_index, scan.pass_index)
    a = estimate_brick(scan, PLATFORM_Z, X_WOnom, SIZE_NOM)
    b = estimate_brick(back, PLATFORM_Z, X_WOnom, SIZE_NOM)
    assert a.X_WO.IsNearlyEqualTo(b.X_WO, 1e-9)
    assert pose_error(X_WO, b.X_WO)[0] <= 2e-4


def _write(tmp_path, text):
    p = tmp_path / "rec.csv"
    p.write_text(text)
    return p


def test_csv_bad_input(tmp_path):
    X_TS = RigidTransform()
    with pytest.raises(InputError, match=r"rec.csv: missing column 'qz'"):
        ScanData.from_csv(_write(tmp_path, "t,x,y,z,qw,qx,qy,distance\n0,0,0,0,1,0,0,0.1\n"),
                              X_TS)
    head = "t,x,y,z,qw,qx,qy,qz,distance\n"
    good = "0.0,0,0,1,0,1,0,0,0.2\n"
    with pytest.raises(InputError, match=r"rec.csv:3: column 'qx': must be finite"):
        ScanData.from_csv(_write(tmp_path, head + good + "0.001,0,0,1,0,nan,0,0,0.2\n"), X_TS)
    with pytest.raises(InputError, match=r"rec.csv:2: column 'y': not a number 'abc'"):
        ScanData.from_csv(_write(tmp_path, head + "0,0,abc,1,0,1,0,0,0.2\n"), X_TS)
    with pytest.raises(InputError, match="rec.csv:2: columns qw, qx, qy, qz: quaternion norm 2 "):
        ScanData.from_csv(_write(tmp_path, head + "0,0,0,1,0,2,0,0,0.2\n"), X_TS)
    with pytest.raises(InputError, match="rec.csv:3: column 't': time goes backwards"):
        ScanData.from_csv(_write(tmp_path, head + "1,0,0,1,0,1,0,0,0.2\n" + good), X_TS)
    with pytest.raises(InputError, match="rec.csv: no samples after the header"):
        ScanData.from_csv(_write(tmp_path, head), X_TS)
    with pytest.raises(InputError, match="file not found"):
        ScanData.from_csv(tmp_path / "nope.csv", X_TS)
    with pytest.raises(InputError, match=r"rec.csv:4: column 'distance': negative \(-0.2\)"):
        ScanData.from_csv(_write(tmp_path, head + good * 2 + "0,0,0,1,0,1,0,0,-0.2\n"), X_TS)
    with pytest.raises(InputError, match=r"rec.csv:3: column 'distance': must be finite, got inf"):
        ScanData.from_csv(_write(tmp_path, head + good + "0,0,0,1,0,1,0,0,inf\n"), X_TS)
    with pytest.raises(InputError, match=r"rec.csv:5: column 'z': not a number '1m'"):
        ScanData.from_csv(_write(tmp_path, head + good * 3 + "0,0,0,1m,0,1,0,0,1\n"), X_TS)
    with pytest.raises(InputError, match=r"rec.csv:3: 10 cells, the header has 9 columns"):
        ScanData.from_csv(_write(tmp_path, head + good + "0,0,0,1,5,0,1,0,0,0.2\n"), X_TS)
    # No return is allowed: empty or nan distance.
    ok = ScanData.from_csv(_write(tmp_path, head + good + "0.001,0,0,1,0,1,0,0,\n"), X_TS)
    assert np.isnan(ok.distance[1]) and ok.p_W[0, 2] == pytest.approx(0.8)


# ---------------------------------------------------------------------------- course top
def course_scene(heights, spill=True):
    """Three bricks along +x with 3 mm gaps on a lower course; (footprints, meshes)."""
    z0 = 1.0  # [m] top of the course below
    foot, meshes = [], []
    for k, h in enumerate(heights):
        X_WO = yaw_transform(0.0, [k * (SIZE_NOM[0] + 0.003), 0.0, z0 + 0.0008 + h])
        meshes.append(brick_mesh(X_WO, [SIZE_NOM[0], SIZE_NOM[1], h]))
        foot.append((yaw_transform(0.0, [k * (SIZE_NOM[0] + 0.003), 0.0, z0 + 0.0718]), SIZE_NOM))
    lower = trimesh.creation.box(extents=[1.0, SIZE_NOM[1], 0.071],
                                 transform=trimesh.transformations.translation_matrix(
                                     [0.243, 0.0, z0 - 0.0355]))
    meshes.append(lower)
    if spill:  # a 4 mm blob of adhesive on the middle brick's top
        X = trimesh.transformations.translation_matrix([0.243, 0.02, z0 + 0.0008 + heights[1]
                                                        + 0.002])
        meshes.append(trimesh.creation.box(extents=[0.02, 0.06, 0.004], transform=X))
    return foot, meshes


def test_course_top_raster_runs_along_the_course():
    foot, _ = course_scene([0.071] * 3)
    dut = course_top_raster(foot, 0.15, n_passes=2, margin=0.01)
    assert len(dut) == 2
    for X_a, X_b in dut:
        p_a, p_b = X_a.translation(), X_b.translation()
        assert abs(p_a[1]) == pytest.approx(SIZE_NOM[1] / 4, abs=1e-9)
        assert abs(p_b[0] - p_a[0]) == pytest.approx(3 * SIZE_NOM[0] + 0.006 + 0.02, abs=1e-9)
        assert p_a[2] == pytest.approx(1.0718 + 0.15)


def test_estimate_course_top_mean_height_excludes_gaps_edges_and_spill():
    laser = LaserSpec()
    heights = [0.0710, 0.0716, 0.0704]
    foot, meshes = course_scene(heights)
    passes = course_top_raster(foot, laser.working_distance, n_passes=2)
    scan = simulate_scan(passes, meshes, laser, np.random.default_rng(0))
    dut = estimate_course_top(scan, foot, exclude_edge=0.005, label="course 2")
    tops = 1.0008 + np.array(heights)
    np.testing.assert_allclose(dut.z_top_per_brick, tops, atol=3e-5)
    # The mean weights each brick by its scanned length (equal here).
    assert dut.z_top_mean == pytest.approx(tops.mean(), abs=3e-5)
    assert dut.n_rejected > 0  # the spill
    assert dut.n_points > 5000
    # Zero noise: exact mean of the tops.
    clean = simulate_scan(passes, meshes, LaserSpec(noise_sigma=0.0),
                              np.random.default_rng(0))
    dut0 = estimate_course_top(clean, foot)
    np.testing.assert_allclose(dut0.z_top_per_brick, tops, atol=1e-9)
    assert tops.min() < dut0.z_top_mean < tops.max()
    foot, meshes = course_scene(heights, spill=False)
    clean = simulate_scan(passes, meshes, LaserSpec(noise_sigma=0.0),
                              np.random.default_rng(0))
    dut0 = estimate_course_top(clean, foot)
    assert dut0.n_rejected == 0
    assert dut0.z_top_mean == pytest.approx(tops.mean(), abs=1e-6)  # equal lengths scanned
    # Polygons work too.
    polys = [Polygon([(x - 0.12, -0.0575), (x + 0.12, -0.0575), (x + 0.12, 0.0575),
                      (x - 0.12, 0.0575)]) for x in (0.0, 0.243, 0.486)]
    assert estimate_course_top(clean, polys).z_top_mean == pytest.approx(dut0.z_top_mean)


def test_estimate_course_top_too_few_points():
    laser = LaserSpec()
    foot, meshes = course_scene([0.071] * 3, spill=False)
    passes = scan_raster([2.0, 0.0, 1.07], 0.0, [0.1, 0.01], 0.15, 0.01)  # off the course
    scan = simulate_scan(passes, meshes + [platform_mesh(0.9)], laser,
                             np.random.default_rng(0))
    with pytest.raises(InputError, match="course top scan C3: only 0 points"):
        estimate_course_top(scan, foot, label="C3")


def test_course_top_keeps_bricks_of_different_heights():
    """Per-brick outlier rejection: a brick 0.5 mm taller than its neighbours is kept."""
    laser = LaserSpec(noise_sigma=5e-5)
    rng = np.random.default_rng(3)
    sizes = [(0.194, 0.092, 0.057), (0.194, 0.092, 0.0575), (0.194, 0.092, 0.057)]
    footprints = []
    meshes = []
    x = 0.0
    for L, w, h in sizes:
        X_WO = RigidTransform([x + L / 2, 0.0, h])
        footprints.append((X_WO, (L, w, h)))
        meshes.append(brick_mesh(X_WO, (L, w, h)))
        x += L + 0.003
    passes = course_top_raster(footprints, laser.working_distance, n_passes=2)
    scan = simulate_scan(passes, meshes, laser, rng)
    est = estimate_course_top(scan, footprints)
    np.testing.assert_allclose(est.z_top_per_brick, [0.057, 0.0575, 0.057], atol=3e-5)
    assert est.n_rejected < 0.01 * est.n_points
