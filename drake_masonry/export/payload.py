"""The payload a controller is told about: the tool and the held brick.

Frames: F flange (tool0), T TCP, O brick (top-face centre, +z up), A principal axes of a load.
Units: kg, m, kg m².

:func:`tool_load`: the tool is ``tool.gripper.mass`` at ``p_FCm`` with
``payload.tool_inertia`` (or a solid box of the gripper housing) along the TCP axes.
:func:`brick_load`: the held brick is a solid box of its size (length and width from the
projected footprint, height from the pickup pose's top above the pickup platform) whose
centre lies at ``p_OCm = (0, 0, −h/2)`` in the brick frame, i.e. at ``X_OT⁻¹ · p_OCm`` in T
(below the TCP by half the height minus the grasp depth).
:func:`combined_load` adds the two about the flange (the whole payload a UR expects).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import RotationalInertia, SpatialInertia, UnitInertia

from drake_masonry.export import names
from drake_masonry.plan import BrickTask, Project
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import PlanningError


@dataclass(frozen=True)
class Load:
    """A rigid load in a frame X: ``mass`` [kg], centre of mass ``p_XCm`` (3,) [m], principal
    axes ``R_XA`` and principal moments ``moments`` (3,) [kg m²] about the centre of mass."""

    mass: float
    p_XCm: np.ndarray
    R_XA: RotationMatrix
    moments: np.ndarray

    def spatial_inertia(self) -> SpatialInertia:
        """About X's origin, expressed in X."""
        I_A = RotationalInertia(*[float(v) for v in self.moments])
        return SpatialInertia.MakeFromCentralInertia(self.mass, self.p_XCm,
                                                     I_A.ReExpress(self.R_XA))


def tool_load(cell: Workcell) -> Load:
    """The tool alone, in the flange frame F (see the module docstring)."""
    g = cell.tool.gripper
    R_FT = cell.tool.X_FT.to_rigid_transform().rotation()
    if cell.payload.tool_inertia is not None:
        moments = np.asarray(cell.payload.tool_inertia, float)
    else:
        moments = g.mass * UnitInertia.SolidBox(*g.housing_size).get_moments()
    return Load(float(g.mass), np.asarray(g.p_FCm, float), R_FT, moments)


def brick_load(task: BrickTask, cell: Workcell, mass: float) -> Load:
    """The held brick of ``mass`` [kg] in the TCP frame T (see the module docstring)."""
    project = next((s for s in task.steps if isinstance(s, Project)), None)
    if project is None or task.X_WOpickup is None:
        raise PlanningError(f"brick '{names.comment_text(task.brick_id)}': no projected "
                            "footprint or pickup pose to size the payload")
    Q = np.asarray(project.footprint_W, float)
    # O's +x is along the brick's length: the longer side of the footprint
    length, width = sorted((float(np.linalg.norm(Q[(k + 1) % 4] - Q[k])) for k in range(2)),
                           reverse=True)
    height = float(task.X_WOpickup.translation()[2]) - cell.pickup_platform.top_z
    X_TO = cell.tool.X_OT.to_rigid_transform().inverse()
    moments = mass * UnitInertia.SolidBox(length, width, height).get_moments()
    return Load(float(mass), X_TO @ np.array([0.0, 0.0, -0.5 * height]), X_TO.rotation(),
                moments)


def combined_load(cell: Workcell, brick: Load | None) -> tuple[float, np.ndarray, np.ndarray]:
    """Tool plus held brick in F: (mass [kg], p_FCm (3,) [m], central inertia (3, 3) [kg m²]
    along F's axes) — the whole payload a UR controller expects."""
    M = tool_load(cell).spatial_inertia()
    if brick is not None:
        X_FT = cell.tool.X_FT.to_rigid_transform()
        M_F = brick.spatial_inertia().ReExpress(X_FT.rotation()).Shift(-X_FT.translation())
        M += M_F
    m = M.get_mass()
    p = M.get_com()
    I_F = M.CalcRotationalInertia().ShiftToCenterOfMass(m, p)
    return float(m), np.asarray(p, float), I_F.CopyToFullMatrix3()
