"""``drake-masonry export WALL [--cell CELL] --format rapid|urscript|json|csv -o DIR``.

Plans and validates the wall in the cell, then writes the robot program (or the neutral
JSON/CSV) of exactly the checked motions into DIR. A plan with any brick that did not validate
is refused: exit code 1, the failing bricks named, nothing written.
Frames/units: see :mod:`drake_masonry.export` (RAPID mm/deg, URScript m/rad, JSON/CSV SI).
"""

from __future__ import annotations

import sys

from drake_masonry.cli.inputs import add_wall_cell_arguments, load_inputs, number
from drake_masonry.cli.outputs import OutputFolder
from drake_masonry.export import FORMATS, ExportRefused, check_format, export_plan


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="robot program (RAPID, URScript) or JSON/CSV of a validated plan",
        description=__doc__.splitlines()[0])
    add_wall_cell_arguments(p)
    p.add_argument("--format", required=True, choices=FORMATS, help="output format")
    p.add_argument("-o", "--out", required=True, metavar="DIR", type=OutputFolder,
                   help="output folder")
    p.add_argument("--rate", type=number(1.0, 1000.0), default=None, metavar="HZ",
                   help="trajectory sampling rate [Hz], 1..1000 (CSV default 250, JSON 50)")
    p.set_defaults(func=run)


def make_plan(wall, cell):
    """The validated plan of ``wall`` in ``cell`` (the planner; replaced in tests)."""
    from drake_masonry.planner.planner import plan_build

    return plan_build(wall, cell, progress=False)


def run(args) -> int:
    wall, cell = load_inputs(args.wall, args.cell)
    check_format(args.format, cell)  # before the (slow) planning
    plan = make_plan(wall, cell)
    try:
        paths = export_plan(plan, cell, args.format, args.out, rate_hz=args.rate)
    except ExportRefused as e:
        print(f"error: {e}", file=sys.stderr)
        print(f"not exported: {', '.join(e.bricks)}", file=sys.stderr)
        return 1
    print(f"exported {len(plan.tasks)} bricks ({args.format}, max verified TCP speed "
          f"{plan.max_tcp_speed * 1e3:.1f} mm/s) to {args.out}: "
          + ", ".join(p.name for p in paths[:4]) + (" ..." if len(paths) > 4 else ""))
    return 0
