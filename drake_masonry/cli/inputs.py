"""Loading the user's inputs (wall + cell) once, with the cross-checks between them, and the
argument types that mark which command-line values are inputs.

Frames: W world, B robot base. Units: as in :mod:`drake_masonry.spec.wall` and
:mod:`drake_masonry.spec.cell` (metres). Used by every command that takes ``WALL [--cell CELL]``.

Every input path argument is typed :class:`InputFile` (or :class:`InputImage`,
:class:`InputImageOrFolder`); :func:`check_inputs` checks them all before a command starts:
regular files only (no folder, device, FIFO), at most ``MAX_INPUT_BYTES``, UTF-8 text (images:
a readable header of at most ``MAX_IMAGE_PIXELS``). Numeric options use :func:`number`: finite
and in range.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from drake_masonry.spec.errors import InputError

if TYPE_CHECKING:  # the schemas (and pydrake under them) load when a command runs
    from drake_masonry.spec.cell import Workcell
    from drake_masonry.spec.wall import WallDesign

MAX_IMAGE_PIXELS = 50_000_000
"""Largest input image accepted [px] (width x height; a 50-megapixel photo)."""
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


class InputFile(str):
    """A command-line value that names an input file (checked by :func:`check_inputs`)."""


class InputBinaryFile(InputFile):
    """An argparse ``type``: an input file that is not text (a Rhino .3dm): checked regular and
    size-capped, not decoded."""


class InputImage(InputFile):
    """An input image (PNG/JPEG/...): its header must declare at most MAX_IMAGE_PIXELS."""


class InputImageOrFolder(InputImage):
    """An input image, or a folder whose images are each checked like :class:`InputImage`."""


def check_image(path: Path) -> None:
    """Refuse a file that is not a readable image or declares more than MAX_IMAGE_PIXELS.

    Only the header is read (a PNG claiming 100000 x 100000 px is refused, never decoded).
    """
    from PIL import Image, UnidentifiedImageError

    from drake_masonry.spec.io import check_input_file

    check_input_file(path)
    try:
        with Image.open(path) as im:
            w, h = im.size
    except (Image.DecompressionBombError, UnidentifiedImageError, OSError, ValueError) as e:
        raise InputError(f"{path}: not a readable image ({str(e).splitlines()[0][:120]})"
                         ) from None
    if w * h > MAX_IMAGE_PIXELS:
        raise InputError(f"{path}: image of {w} x {h} px is larger than the "
                         f"{MAX_IMAGE_PIXELS}-pixel limit")


def check_inputs(args: argparse.Namespace) -> list[Path]:
    """Check every input-typed value of ``args`` (InputError naming the option and file).

    Returns the input files (for :func:`drake_masonry.cli.outputs.check_outputs`).
    """
    from drake_masonry.spec.io import check_input_file, read_text

    files = []
    for value in vars(args).values():
        for v in value if isinstance(value, list) else [value]:
            if not isinstance(v, InputFile):
                continue
            p = Path(v)
            if isinstance(v, InputImageOrFolder) and p.is_dir():
                for f in sorted(p.iterdir()):
                    if f.suffix.lower() in IMAGE_SUFFIXES:
                        check_image(f)
                        files.append(f)
                continue
            if isinstance(v, InputImage):
                check_image(p)
            elif isinstance(v, InputBinaryFile):
                check_input_file(p)
            else:
                read_text(p)  # a regular file, size-capped, UTF-8
            files.append(p)
    return files


def number(lo: float, hi: float, integer: bool = False):
    """An argparse ``type``: a finite number in ``[lo, hi]`` (an int if ``integer``).

    A NaN, an infinity or a value out of range is a usage error (exit 2, one line).
    """
    # integer bounds exactly (a seed's 4294967295, not 4.29497e+09)
    bounds = f"{int(lo)}, {int(hi)}" if integer else f"{lo:g}, {hi:g}"

    def parse(text: str) -> float | int:
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        if not math.isfinite(v) or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is not in [{bounds}]")
        return v

    parse.__name__ = "integer" if integer else "number"
    return parse


def check_reach(wall: WallDesign, cell: Workcell, source: str) -> None:
    """O(N) reach pre-check before any planning, over every track position of a track cell
    (:func:`drake_masonry.planner.stations.reach_precheck`); InputError naming the first brick
    out of reach."""
    from drake_masonry.planner.stations import reach_precheck

    reach_precheck(wall, cell, source)


def load_inputs(wall_path: str | Path, cell_path: str | Path | None = None,
                ) -> tuple[WallDesign, Workcell]:
    """Load and validate a wall design and a workcell (default: the UR10e cell).

    The cheap checks (platform, reach) run before the wall's pairwise validation.
    Raises :class:`~drake_masonry.spec.errors.InputError` with one line naming file and field.
    """
    from drake_masonry.spec.cell import Workcell, default_cell_path
    from drake_masonry.spec.io import load_yaml_model
    from drake_masonry.spec.wall import WallDesign

    wall = load_yaml_model(wall_path, WallDesign)
    cell_file = Path(cell_path) if cell_path else default_cell_path("ur10e")
    cell = Workcell.load(cell_file)
    cell.check_wall(wall, str(wall_path))
    check_reach(wall, cell, str(wall_path))
    wall.validate(str(wall_path))
    return wall, cell


def add_wall_cell_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("wall", metavar="WALL", type=InputFile,
                        help="wall design YAML (planning/walls/...)")
    parser.add_argument("--cell", metavar="CELL", default=None, type=InputFile,
                        help="workcell YAML (default: planning/cells/ur10e_cell.yaml)")
