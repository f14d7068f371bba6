"""``drake-masonry show WALL [--cell CELL] [--html FILE]``: the cell with the wall.

Prints a one-screen summary (bricks, courses, robot, reach margin) and writes a standalone
Meshcat HTML of the cell with the finished wall.
"""

from __future__ import annotations

import numpy as np

from drake_masonry.cli.inputs import add_wall_cell_arguments, load_inputs
from drake_masonry.cli.outputs import OutputFile


def register(subparsers) -> None:
    p = subparsers.add_parser("show", help="summarise a wall in a cell and draw it (HTML)",
                              description=__doc__)
    add_wall_cell_arguments(p)
    p.add_argument("--html", metavar="FILE", type=OutputFile,
                   help="write a standalone Meshcat HTML here")
    p.set_defaults(func=run)


def summary(wall, cell) -> str:
    from drake_masonry.kinematics.arm import arm_kinematics

    arm = arm_kinematics(cell.robot.model)
    X_WB = cell.robot.X_WBase
    X_OT = cell.tool.X_OT.to_rigid_transform()
    X_FT = cell.tool.X_FT.to_rigid_transform()
    X_BW = X_WB.inverse()
    # Flange positions at every placement (release) pose, measured from the shoulder axis.
    d = []
    for b in wall.bricks:
        X_BF = X_BW @ b.X_WOdesign @ X_OT @ X_FT.inverse()
        d.append(np.linalg.norm(X_BF.translation() - arm.p_B_shoulder))
    lo, hi = wall.bounds()
    L, w, h = wall.bricks[0].size
    lines = [
        f"wall   {wall.name}: {len(wall.bricks)} bricks in {wall.n_courses} courses, "
        f"brick {L * 1e3:.0f} x {w * 1e3:.0f} x {h * 1e3:.0f} mm, gap {wall.gap * 1e3:.1f} mm, "
        f"adhesive {wall.adhesive * 1e3:.1f} mm",
        f"       extent x {lo[0]:.3f}..{hi[0]:.3f} m, y {lo[1]:.3f}..{hi[1]:.3f} m, "
        f"z {lo[2]:.3f}..{hi[2]:.3f} m",
        f"cell   {cell.name}: robot {cell.robot.model} at "
        f"({', '.join(f'{x:.3f}' for x in cell.robot.X_WB.xyz)}) m, "
        f"TCP cap {cell.motion.tcp_speed_max * 1e3:.0f} mm/s",
        f"reach  shoulder-to-flange at placement {min(d):.3f}..{max(d):.3f} m of "
        f"{arm.reach:.3f} m reach: margin {arm.reach - max(d):.3f} m",
    ]
    return "\n".join(lines)


def run(args) -> int:
    wall, cell = load_inputs(args.wall, args.cell)
    print(summary(wall, cell))
    if args.html:
        from drake_masonry.reports.meshcat import new_meshcat, write_cell_html
        from drake_masonry.scene.diagram import Scene
        from drake_masonry.state import AsBuiltWall

        scene = Scene(cell, wall, meshcat=new_meshcat())
        scene.set_as_built(AsBuiltWall.from_design(wall))
        path = write_cell_html(scene, args.html)
        print(f"wrote  {path}")
    return 0
