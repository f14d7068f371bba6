"""The tool's collision geometry is built in one place (scene/tool.py) and is what the scene
checks and the sweep bound covers. Frames: F flange, T TCP. Units: metres."""

import numpy as np
import pytest
from conftest import CELLS, shipped
from pydrake.geometry import Box

import drake_masonry.scene.tool as mut
from drake_masonry.scene.diagram import Scene
from drake_masonry.tolerance.geometry import brick_box
from drake_masonry.tolerance.physics import ToolSweep


def _scene_tool_corners_F(scene, size=None):
    """name → corners (8, 3) in F of every collision box on the tool (and the held brick)."""
    scene.set_holding(size)
    qo = scene.query_object(scene.cell.robot.q_home)
    inspector = qo.inspector()
    X_FW = scene.X_W(scene.frame_F).inverse()
    out = {}
    for gid in scene.plant.GetCollisionGeometriesForBody(scene.tool_body) + (
            scene.plant.GetCollisionGeometriesForBody(scene.held_body) if size else []):
        shape = inspector.GetShape(gid)
        assert isinstance(shape, Box)
        h = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
        out[scene.geometry_name(gid)] = (X_FW @ qo.GetPoseInWorld(gid) @ c.T).T
    return out


@pytest.mark.parametrize("cell", CELLS)
def test_the_scene_registers_the_tool_boxes(cell):
    wall, c = shipped("running_bond_halves", cell)
    scene = Scene(c, wall)
    corners = _scene_tool_corners_F(scene)
    X_FT = c.tool.X_FT.to_rigid_transform()
    boxes = mut.tool_boxes(c.tool)
    assert sorted(corners) == sorted(b.name for b in boxes) == [
        "finger_left", "finger_right", "gripper_housing", "laser", "projector"]
    for b in boxes:
        np.testing.assert_allclose(corners[b.name], (X_FT @ b.corners_T().T).T, atol=1e-12)


@pytest.mark.parametrize("size", [None, (0.194, 0.092, 0.057), (0.0955, 0.092, 0.057)])
def test_tool_radius_is_the_farthest_checked_corner(size):
    wall, c = shipped("running_bond_halves", "ur10e_cell")
    scene = Scene(c, wall)
    pts = np.vstack(list(_scene_tool_corners_F(scene, size).values()))
    assert mut.tool_radius(c.tool, size) == pytest.approx(
        float(np.linalg.norm(pts, axis=1).max()), abs=1e-12)


def test_descent_sweeps_the_same_fingers():
    """The tolerance physics' swept fingers are the scene's fingers extended up by the rise."""
    _, c = shipped("running_bond_halves", "ur10e_cell")
    X_OT = c.tool.X_OT.to_rigid_transform()
    rise = 0.107
    X_WO = c.pickup_pose(0.057)
    held = brick_box("held_brick", X_WO, (0.194, 0.092, 0.057))
    swept = {b.name: b for b in ToolSweep(c).boxes(held, X_WO @ X_OT, rise)}
    for f in mut.finger_boxes(c.tool.gripper):
        box = swept[f.name]
        x0, y0, x1, y1 = box.rect.bounds()
        corners = (X_WO @ X_OT @ f.corners_T().T).T  # T's z is vertical at a flat grasp
        np.testing.assert_allclose([x0, y0, box.z_lo], corners.min(axis=0), atol=1e-12)
        np.testing.assert_allclose([x1, y1, box.z_hi], corners.max(axis=0) + [0.0, 0.0, rise],
                                   atol=1e-12)
