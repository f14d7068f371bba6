"""The tool's collision geometry, built in one place: the gripper housing, the two open fingers
and the projector and laser housings as boxes in the TCP frame.

Frames: F flange, T TCP, P projector optical frame, S laser, C the centre of one box, O brick
(top-face centre). Units: metres.

The scene diagram registers these boxes on the tool body, the sweep checker bounds their
extent from the flange (:func:`tool_radius`) and the tolerance physics sweeps the fingers; all
three read them from :func:`tool_boxes`, so the geometry that is checked is the geometry that
is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.spec.cell import GripperSpec, ToolSpec

#: [m] between the projector's optical (the laser's beam) origin and the front of its housing.
HOUSING_GAP = 0.002


#: Signs of the 8 corners of a box, ``(8, 3)``.
_CORNER_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                         float)


@dataclass(frozen=True)
class ToolBox:
    """One box of the tool: ``name``, pose of its centre ``X_TC`` and full extents ``size``
    ``(3,)`` [m]."""

    name: str
    X_TC: RigidTransform
    size: np.ndarray

    def corners_T(self) -> np.ndarray:
        """The 8 corners ``(8, 3)`` [m] in T."""
        return (self.X_TC @ (_CORNER_SIGNS * (np.asarray(self.size) / 2)).T).T


def finger_boxes(gripper: GripperSpec) -> list[ToolBox]:
    """The two open fingers (``finger_left``, ``finger_right``) in T."""
    size = np.asarray(gripper.finger_size, float)
    return [ToolBox(side, RigidTransform(p_TC), size)
            for side, p_TC in zip(("finger_left", "finger_right"), gripper.finger_centres_T(),
                                  strict=True)]


def tool_boxes(tool: ToolSpec) -> list[ToolBox]:
    """Every collision box of the tool in T: housing, fingers, projector, laser.

    The projector and laser housings sit behind their optical/beam origin (along −z of P and
    S), ``HOUSING_GAP`` from it.
    """
    g = tool.gripper
    out = [ToolBox("gripper_housing", g.X_TH.to_rigid_transform(),
                   np.asarray(g.housing_size, float))]
    out += finger_boxes(g)
    for name, X_TA, size in (("projector", tool.projector.X_TP, tool.projector_body_size),
                             ("laser", tool.laser.X_TS, tool.laser_body_size)):
        dz = size[2] / 2 + HOUSING_GAP
        out.append(ToolBox(name, X_TA.to_rigid_transform() @ RigidTransform([0.0, 0.0, -dz]),
                           np.asarray(size, float)))
    return out


def held_brick_box(tool: ToolSpec, size) -> ToolBox:
    """The held brick of ``size`` (3,) [m] in T: its top face at ``X_TO = X_OT⁻¹``."""
    s = np.asarray(size, float)
    X_TO = tool.X_OT.to_rigid_transform().inverse()
    return ToolBox("held_brick", X_TO @ RigidTransform([0.0, 0.0, -s[2] / 2]), s)


def tool_radius(tool: ToolSpec, held_size=None) -> float:
    """Distance [m] from the flange origin to the farthest corner of the tool's boxes and of
    the held brick of ``held_size`` (3,) [m] (None: an empty gripper)."""
    boxes = tool_boxes(tool)
    if held_size is not None:
        boxes.append(held_brick_box(tool, held_size))
    X_FT = tool.X_FT.to_rigid_transform()
    p_F = np.vstack([(X_FT @ b.corners_T().T).T for b in boxes])
    return float(np.max(np.linalg.norm(p_F, axis=1)))
