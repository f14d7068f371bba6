import math

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drake_masonry.planner.projection_pose import (
    bounding_box_centre,
    projection_pose,
    projection_pose_candidates,
)
from drake_masonry.sensing.projector import (
    Projector,
    footprint_distortion,
    image_margin,
    surface_error,
)
from drake_masonry.spec.cell import ProjectorSpec
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import PoseSpec, pose

# A 215 x 102.5 mm brick footprint on a course top at z = 0.3 m.
Q_W = np.array([[-0.1075, 0.05125, 0.3], [0.1075, 0.05125, 0.3],
                [0.1075, -0.05125, 0.3], [-0.1075, -0.05125, 0.3]])


def make_projector(X_TP=None):
    return Projector.from_spec(ProjectorSpec()).with_X_TP(
        X_TP if X_TP is not None else pose([0.05, 0.0, 0.08], [0, 0, 90]))


def test_mapping_matches_design_formula_and_K_P():
    dut = make_projector()
    X_WP = pose([0.01, -0.02, 0.7], [175, 4, 30])
    p_W = np.array([[0.03, 0.05, 0.3], [-0.1, 0.02, 0.28]])
    uv, px = dut.project(p_W, X_WP)
    X, Y, Z = (X_WP.inverse() @ p_W.T)
    np.testing.assert_allclose(uv[:, 0], 0.5 * (1 + X / (Z * math.tan(dut.fov_x / 2))), atol=1e-15)
    np.testing.assert_allclose(uv[:, 1], 0.5 * (1 + Y / (Z * math.tan(dut.fov_y / 2))), atol=1e-15)
    np.testing.assert_allclose(px, uv * [1280, 720], atol=1e-12)
    hom = (dut.K_P @ np.vstack([X, Y, Z])) / Z
    np.testing.assert_allclose(hom[:2].T, px, atol=1e-9)


def test_optical_axis_hits_image_centre_and_fov_edges():
    dut = make_projector()
    X_WP = RigidTransform()
    z = 2.0
    edge = np.array([[z * math.tan(dut.fov_x / 2), 0, z], [0, -z * math.tan(dut.fov_y / 2), z],
                     [0, 0, z]])
    uv, _ = dut.project(edge, X_WP)
    np.testing.assert_allclose(uv, [[1.0, 0.5], [0.5, 0.0], [0.5, 0.5]], atol=1e-12)


def test_displayable_margin_and_behind():
    dut = make_projector()
    X_WP = projection_pose(Q_W, 0.35)
    m = image_margin(dut, Q_W, X_WP)
    assert 0.05 < m < 0.2
    assert dut.displayable(Q_W, X_WP, margin=m - 1e-9)
    assert not dut.displayable(Q_W, X_WP, margin=m + 1e-9)
    X_WPup = projection_pose(Q_W, 0.35) @ RigidTransform(pose([0, 0, 0], [180, 0, 0]))
    uv, _ = dut.project(Q_W, X_WPup)
    assert np.all(np.isnan(uv))
    assert not dut.displayable(Q_W, X_WPup)


def test_projection_pose_points_at_centroid_from_standoff():
    for a, roll in [((0, 0, 1), 0.0), ((0.3, -0.2, 1.0), 0.7), ((1, 0, 0), -1.0)]:
        X_WP = projection_pose(Q_W, 0.4, a, roll)
        c = bounding_box_centre(Q_W)
        a = np.asarray(a, float) / np.linalg.norm(a)
        np.testing.assert_allclose(X_WP.translation(), c + 0.4 * a, atol=1e-12)
        np.testing.assert_allclose(X_WP.rotation().col(2), -a, atol=1e-12)
        uv, _ = make_projector().project(c, X_WP)
        np.testing.assert_allclose(uv, [[0.5, 0.5]], atol=1e-12)
    X0 = projection_pose(Q_W, 0.4, (0, 0, 1), 0.0)
    X1 = projection_pose(Q_W, 0.4, (0, 0, 1), 0.5)
    assert math.isclose((X0.rotation().inverse() @ X1.rotation()).ToAngleAxis().angle(), 0.5)
    Xv = projection_pose(Q_W, np.array([0.1, 0.0, 0.3]))
    np.testing.assert_allclose(Xv.translation(), [0.1, 0.0, 0.6], atol=1e-12)
    with pytest.raises(InputError, match="standoff"):
        projection_pose(Q_W, -0.1)
    with pytest.raises(InputError, match="approach_direction"):
        projection_pose(Q_W, 0.3, (0, 0, 0))
    with pytest.raises(InputError, match="Q_W"):
        projection_pose(np.full((4, 3), np.nan), 0.3)


def test_candidates_tcp_and_fit():
    dut = make_projector()
    cands = projection_pose_candidates(Q_W, dut, standoffs=[0.2, 0.35],
                                           approach_dirs=[(0, 0, 1)], n_roll=4, margin=0.05)
    assert len(cands) == 8
    for c in cands:
        assert c.X_WT.multiply(dut.X_TP).IsNearlyEqualTo(c.X_WP, 1e-12)
        assert c.fits == dut.displayable(Q_W, c.X_WP, 0.05)
    # Brick long side along the image's long side fits at 0.35 m, across it does not.
    fits = {(round(c.X_WP.translation()[2], 3), round(c.roll, 3)): c.fits for c in cands}
    assert fits[(0.65, 0.0)] and fits[(0.65, round(math.pi, 3))]
    assert not fits[(0.65, round(math.pi / 2, 3))]
    assert not any(c.fits for c in cands if abs(c.X_WP.translation()[2] - 0.5) < 1e-9)
    # explicit rolls [rad] in the given order, roll fastest
    rolled = projection_pose_candidates(Q_W, dut, standoffs=[0.35], approach_dirs=[(0, 0, 1)],
                                        rolls=[0.3, -0.3], margin=0.05)
    assert [c.roll for c in rolled] == [0.3, -0.3]
    assert rolled[0].X_WP.IsNearlyEqualTo(projection_pose(Q_W, 0.35, (0, 0, 1), 0.3), 1e-12)


def test_projector_spec_schema():
    spec = ProjectorSpec(X_TP=PoseSpec(xyz=[0, 0, 0.1], rpy_deg=[0, 0, 0]))
    p = Projector.from_spec(spec)
    assert (p.width, p.height) == (1280, 720)
    assert math.isclose(p.fov_x, math.radians(42.0)) and spec.standoff == 0.35
    with pytest.raises(ValueError, match="extra"):
        ProjectorSpec(fov_deg=3)
    with pytest.raises(InputError, match="fov_x"):
        Projector(fov_x=0.0, fov_y=0.3)


def test_distortion_square_view_is_zero_and_tilt_grows():
    dut = make_projector()
    X_WP = projection_pose(Q_W, 0.35)
    d = footprint_distortion(dut, Q_W, X_WP)
    fx = dut.K_P[0, 0]
    np.testing.assert_allclose(d.ratio[[0, 2]], fx / 0.35, rtol=1e-12)
    assert d.figure == pytest.approx(dut.K_P[0, 0] / dut.K_P[1, 1] - 1, abs=1e-12)
    tilted = footprint_distortion(dut, Q_W, projection_pose(Q_W, 0.35, (0.5, 0, 1)))
    assert tilted.figure > d.figure + 0.05


def test_surface_error_from_X_TP_error():
    dut = make_projector()
    X_WP = projection_pose(Q_W, 0.35)
    zero = surface_error(dut, Q_W, X_WP, dut)
    np.testing.assert_allclose(zero.corner_error, 0.0, atol=1e-12)
    # 1 mm shift of P in T across the axis moves the whole footprint 1 mm.
    shifted = dut.with_X_TP(dut.X_TP @ RigidTransform([0.001, 0.0, 0.0]))
    e = surface_error(dut, Q_W, X_WP, shifted)
    np.testing.assert_allclose(e.corner_error, 0.001, atol=1e-12)
    # 0.1 deg about P's x at 0.35 m: about 0.35 * tan(0.1 deg) = 0.61 mm, more at the far edge.
    rot = dut.with_X_TP(dut.X_TP @ pose([0, 0, 0], [0.1, 0, 0]))
    e = surface_error(dut, Q_W, X_WP, rot)
    assert 0.55e-3 < e.corner_error.min() < e.corner_error.max() < 0.75e-3
    assert e.edge_error.max() <= e.corner_error.max() + 1e-12
