"""Loading the user's inputs (wall + cell) once, with the cross-checks between them.

Frames: W world. Units: as in :mod:`drake_masonry.design` and :mod:`drake_masonry.workcell`.
Used by every command that takes ``WALL [--cell CELL]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from drake_masonry.spec.cell import Workcell, default_cell_path
from drake_masonry.spec.wall import WallDesign


def load_inputs(wall_path: str | Path, cell_path: str | Path | None = None,
                ) -> tuple[WallDesign, Workcell]:
    """Load and validate a wall design and a workcell (default: the UR10e cell).

    Raises :class:`~drake_masonry.errors.InputError` with one line naming file and field.
    """
    wall = WallDesign.load(wall_path)
    cell_file = Path(cell_path) if cell_path else default_cell_path("ur10e")
    cell = Workcell.load(cell_file)
    cell.check_wall(wall, str(wall_path))
    return wall, cell


def add_wall_cell_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("wall", metavar="WALL", help="wall design YAML (planning/walls/...)")
    parser.add_argument("--cell", metavar="CELL", default=None,
                        help="workcell YAML (default: planning/cells/ur10e_cell.yaml)")
