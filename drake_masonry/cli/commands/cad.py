"""``drake-masonry cad WALL [--cell CELL] [--validate] -o OUT.3dm|OUT.glb``: the wall for CAD.

Writes the as-designed wall to Rhino ``.3dm`` (a layer per course) or binary glTF ``.glb``
(a node per brick). With ``--validate`` the wall is validated first (as ``validate`` does) and
the file shows the plan: bricks at their planned placement, the failing bricks on their own
layer in red, and every motion's TCP target as a point (layer ``tcp_targets``).
"""

from __future__ import annotations

from pathlib import Path

from drake_masonry.cli.inputs import add_wall_cell_arguments, load_inputs
from drake_masonry.cli.outputs import OutputFile
from drake_masonry.spec.errors import InputError

SUFFIXES = (".3dm", ".glb", ".gltf")


def register(subparsers) -> None:
    p = subparsers.add_parser("cad", help="write the wall (and plan) as Rhino .3dm or glTF",
                              description=__doc__)
    add_wall_cell_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT", type=OutputFile,
                   help=".3dm or .glb file")
    p.add_argument("--validate", action="store_true",
                   help="plan the build and show failures and TCP targets")
    p.set_defaults(func=run)


def run(args) -> int:
    from drake_masonry.formats.cad import cad_bricks, tcp_targets, write_3dm, write_gltf

    out = Path(args.output)
    if out.suffix.lower() not in SUFFIXES:
        raise InputError(f"{args.output}: the output must end in {', '.join(SUFFIXES)}")
    wall, cell = load_inputs(args.wall, args.cell)
    plan = None
    if args.validate:
        from drake_masonry.planner.planner import plan_build

        plan = plan_build(wall, cell)
    bricks, targets = cad_bricks(wall, plan), tcp_targets(plan)
    (write_3dm if out.suffix.lower() == ".3dm" else write_gltf)(out, bricks, targets)
    failed = [b.id for b in bricks if b.failed]
    print(f"wrote {out}: {len(bricks)} bricks, {len(targets)} TCP targets"
          + (f", failed: {', '.join(failed)}" if failed else ""))
    return 1 if failed else 0
