"""``drake-masonry validate WALL [--cell CELL] [--json FILE] [--html FILE] [--figure FILE]``.

Plans the whole build as the robot would run it and says, brick by brick, whether it can be
built, with what clearance and in how long. Exit codes: 0 every brick buildable, 1 some are
not (named in the table and on stderr), 2 bad input.
"""

from __future__ import annotations

import sys

from drake_masonry.cli.inputs import add_wall_cell_arguments, load_inputs
from drake_masonry.cli.outputs import OutputFile


def register(subparsers) -> None:
    p = subparsers.add_parser("validate", help="plan and check a whole build (the main job)",
                              description=__doc__)
    add_wall_cell_arguments(p)
    p.add_argument("--json", metavar="FILE", type=OutputFile,
                   help="write the full plan and results as JSON")
    p.add_argument("--trajectories", action="store_true",
                   help="include every motion's timed samples (t, q, qd) in the JSON")
    p.add_argument("--html", metavar="FILE", type=OutputFile,
                   help="write a Meshcat animation of the build")
    p.add_argument("--figure", metavar="FILE", type=OutputFile,
                   help="write the per-brick time breakdown (PNG)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from drake_masonry.planner.planner import plan_build
    from drake_masonry.reports.figures import plot_breakdown
    from drake_masonry.reports.meshcat import write_plan_html
    from drake_masonry.reports.table import format_table
    from drake_masonry.spec.io import atomic_write_text

    wall, cell = load_inputs(args.wall, args.cell)
    plan = plan_build(wall, cell, progress=not args.quiet and sys.stderr.isatty())
    print(format_table(plan))
    if args.json:
        atomic_write_text(args.json, plan.to_json(trajectories=args.trajectories) + "\n")
        print(f"wrote {args.json}")
    if args.figure:
        plot_breakdown(plan, args.figure)
        print(f"wrote {args.figure}")
    if args.html:
        write_plan_html(plan, wall, cell, args.html)
        print(f"wrote {args.html}")
    if not plan.ok:
        names = ", ".join(t.brick_id for t in plan.failed())
        print(f"not buildable: {names}", file=sys.stderr)
        return 1
    return 0
