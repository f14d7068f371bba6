"""``drake-masonry design KIND [options] -o WALL.yaml``: write a wall design.

Kinds: ``running-bond``, ``stack-bond``, ``english-bond``, ``flemish-bond``, ``rotated-bond``
(every brick turned about the vertical) and ``spec SPEC.yaml`` (every option of
:class:`drake_masonry.spec.bonds.WallSpec` in a file: corners, openings, …). Lengths on the
command line are metres unless the option says mm. The result is validated (overlaps, gaps,
support, build order, alignment planes) and checked against the cell's construction platform
(``--cell``, default the UR10e cell) before it is written.

Examples::

    drake-masonry design running-bond --courses 3 --per-course 5 -o build/w.yaml
    drake-masonry design running-bond --courses 5 --length 0.488 --corner L \\
        --corner-length 0.289 -o build/corner.yaml
    drake-masonry design running-bond --courses 6 --per-course 4 \\
        --opening 0.294 0.197 2 4 -o build/window.yaml
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from drake_masonry.cli.inputs import InputFile
from drake_masonry.cli.outputs import OutputFile
from drake_masonry.spec.errors import InputError

KINDS = ("running-bond", "stack-bond", "english-bond", "flemish-bond", "rotated-bond", "spec")


def register(subparsers) -> None:
    p = subparsers.add_parser("design", help="write a wall design YAML (bonds, corners, "
                              "openings)", description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=KINDS, help="what to generate")
    p.add_argument("spec", nargs="?", metavar="SPEC", type=InputFile,
                   help="spec YAML (kind 'spec' only)")
    p.add_argument("-o", "--output", required=True, metavar="WALL", type=OutputFile,
                   help="wall YAML to write")
    p.add_argument("--name", help="wall name (default from the output file)")
    p.add_argument("--courses", type=int, default=7, help="number of courses (default 7)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--per-course", type=int, metavar="N",
                      help="full bricks per course of leg A (sets its length)")
    size.add_argument("--length", type=float, metavar="M", help="leg A length [m]")
    p.add_argument("--brick", type=float, nargs=3, metavar=("L", "W", "H"),
                   default=[194.0, 92.0, 57.0], help="brick size [mm] (default 194 92 57)")
    p.add_argument("--gap", type=float, default=3.0, help="head gap [mm] (default 3)")
    p.add_argument("--adhesive", type=float, default=0.8, help="bed [mm] (default 0.8)")
    p.add_argument("--origin", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   default=[0.0, 0.0, 0.4], help="start of the front face on the platform [m]")
    p.add_argument("--corner", choices=("L", "T"), help="add a leg B at the end (L) or at "
                   "--corner-at (T), along +y")
    p.add_argument("--corner-length", type=float, default=0.0, metavar="M", help="leg B [m]")
    p.add_argument("--corner-at", type=float, metavar="M", help="T corner position on leg A [m]")
    p.add_argument("--opening", type=float, nargs=4, action="append", default=[],
                   metavar=("X", "WIDTH", "SILL", "HEAD"),
                   help="an opening: start and width along leg A [m], first open course and "
                        "the lintel's course (repeatable)")
    p.add_argument("--max-yaw", type=float, default=15.0, help="rotated bond: yaw [deg]")
    p.add_argument("--cell", metavar="CELL", type=InputFile, help="check the wall stands on "
                   "this cell's construction platform (default: the UR10e cell)")
    p.set_defaults(func=run)


def _spec_from_args(args):
    from drake_masonry.spec.bonds import MAX_BRICK, OpeningSpec, WallSpec

    for name in ("brick", "gap", "adhesive", "origin", "length", "corner_length", "corner_at",
                 "max_yaw"):
        v = getattr(args, name)
        values = v if isinstance(v, list) else [v]
        if any(x is not None and not math.isfinite(x) for x in values):
            raise InputError(f"--{name.replace('_', '-')}: must be finite, got {v}")
    # the options given in mm, checked in mm against the design's limits (held in metres)
    if not all(0.0 < x <= MAX_BRICK * 1e3 for x in args.brick):
        raise InputError(f"--brick: each size must be in (0, {MAX_BRICK * 1e3:g}] mm, got "
                         f"{' '.join(f'{x:g}' for x in args.brick)}")
    for name in ("gap", "adhesive"):
        hi = next(m.le for m in WallSpec.model_fields[name].metadata
                  if getattr(m, "le", None) is not None) * 1e3
        if not 0.0 <= getattr(args, name) <= hi:
            raise InputError(f"--{name}: must be in [0, {hi:g}] mm, got {getattr(args, name):g}")
    brick = [x * 1e-3 for x in args.brick]
    gap = args.gap * 1e-3
    if args.per_course is not None:
        if args.per_course < 1:
            raise InputError(f"--per-course: must be >= 1, got {args.per_course}")
        length = args.per_course * brick[0] + (args.per_course - 1) * gap
    elif args.length is not None:
        length = args.length
    else:
        raise InputError("design: give --per-course N or --length M")
    openings = [OpeningSpec(x_start=x, width=wd, sill=int(sill), head=int(head))
                for x, wd, sill, head in args.opening]
    return WallSpec(name=args.name or Path(args.output).stem, courses=args.courses,
                    bond="running" if args.kind == "rotated-bond" else args.kind.split("-")[0],
                    length=length, brick=brick, gap=gap,
                    adhesive=args.adhesive * 1e-3, origin=args.origin,
                    corner=args.corner or "none", corner_length=args.corner_length,
                    corner_at=args.corner_at, openings=openings)


def build(args):
    """The wall design the arguments describe (raises InputError naming the option)."""
    from pydantic import ValidationError

    from drake_masonry.spec.bonds import WallSpec, generate
    from drake_masonry.spec.io import format_validation_error, load_yaml_model
    from drake_masonry.spec.wall import rotated_bond

    if args.kind == "spec":
        if not args.spec:
            raise InputError("design spec: give the SPEC.yaml to read")
        return generate(load_yaml_model(args.spec, WallSpec))
    if args.spec:
        raise InputError(f"design {args.kind}: unexpected argument {args.spec!r}")
    try:
        spec = _spec_from_args(args)
    except ValidationError as e:
        raise InputError(format_validation_error("design options", e)) from None
    if args.kind == "rotated-bond":
        if spec.corner != "none" or spec.openings or args.per_course is None:
            raise InputError("design rotated-bond: takes --per-course, no corner or openings")
        return rotated_bond(spec.courses, args.per_course, spec.brick, spec.gap,
                            spec.adhesive, args.max_yaw, spec.origin, spec.name)
    return generate(spec)


def run(args) -> int:
    from drake_masonry.spec.cell import Workcell, default_cell_path

    wall = build(args)
    cell = Workcell.load(args.cell or default_cell_path("ur10e"))
    cell.check_wall(wall, f"design {wall.name}")
    wall.save(args.output)
    print(f"wrote {args.output}: {len(wall.bricks)} bricks in {wall.n_courses} courses, "
          f"{len({tuple(b.size) for b in wall.bricks})} brick size(s)")
    return 0
