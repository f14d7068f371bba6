"""Tests of drake_masonry.sensing.footprint_image: the projected footprint picture.

Frames: W world, T TCP, P projector optical frame. Units: m, px.
"""

import math

import numpy as np
import pytest
from PIL import Image

from drake_masonry.planner.projection_pose import projection_pose
from drake_masonry.sensing.footprint_image import (
    RenderStyle,
    render_footprint,
    write_footprint_pngs,
)
from drake_masonry.sensing.projector import (
    Projector,
    fit_plane,
    pixel_footprint,
    unproject_to_plane,
)
from drake_masonry.spec.cell import ProjectorSpec
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import pose

# A 215 x 102.5 mm brick footprint on a course top at z = 0.3 m.
Q_W = np.array([[-0.1075, 0.05125, 0.3], [0.1075, 0.05125, 0.3],
                [0.1075, -0.05125, 0.3], [-0.1075, -0.05125, 0.3]])


def make_projector():
    return Projector.from_spec(ProjectorSpec()).with_X_TP(pose([0.05, 0.0, 0.08], [0, 0, 90]))


def test_rendered_corners_reproject_within_one_pixel():
    dut = make_projector()
    X_WP = projection_pose(Q_W, 0.35, (0.15, -0.1, 1.0), 0.2)
    img = render_footprint(dut, Q_W, X_WP, style=RenderStyle(
        line_width_px=1, fill_color=(255, 255, 255)))
    lit = np.argwhere(np.asarray(img)[..., 0] > 0)[:, ::-1] + 0.5  # (i, j) pixel centres
    _, px = dut.project(Q_W, X_WP)
    centre = px.mean(axis=0)
    c, n, _ = fit_plane(Q_W)
    foot = max(pixel_footprint(dut, 0.35 * 1.05))
    for k in range(4):
        corner_px = lit[np.argmax((lit - centre) @ (px[k] - centre))]
        p_W = unproject_to_plane(dut, corner_px[None], X_WP, c, n)[0]
        assert np.linalg.norm(p_W - Q_W[k]) < math.sqrt(2) * foot


def test_render_with_id_and_write(tmp_path):
    dut = make_projector()
    X_WP = projection_pose(Q_W, 0.35)
    paths = write_footprint_pngs(dut, [("c0b1", Q_W, X_WP), ("c0b2", Q_W, X_WP)], tmp_path)
    assert [p.name for p in paths] == ["footprint_c0b1.png", "footprint_c0b2.png"]
    with Image.open(paths[0]) as im:
        a = np.asarray(im)
    assert a.shape == (720, 1280, 3)
    assert a[0, 0].sum() == 0
    assert a[340:380, 600:680].sum() > 0  # id text at the centre
    with pytest.raises(InputError, match="brick c0b3: footprint does not fit"):
        render_footprint(dut, Q_W, projection_pose(Q_W, 0.1), "c0b3")
