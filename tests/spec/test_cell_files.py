"""The shipped cell files are exactly what their generator writes."""

import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.spec.cell import regenerate_cells


def test_shipped_cells_regenerate_byte_identically(tmp_path):
    written = regenerate_cells(tmp_path)
    assert sorted(p.name for p in written) == ["irb4600_cell.yaml", "irb4600_track_cell.yaml",
                                                "ur10e_cell.yaml"]
    for p in written:
        assert p.read_bytes() == (PLANNING_DIR / "cells" / p.name).read_bytes(), p.name


@pytest.mark.parametrize("name", ["ur10e_cell", "irb4600_cell", "irb4600_track_cell"])
def test_shipped_cells_load(name):
    from drake_masonry.spec.cell import Workcell

    cell = Workcell.load(PLANNING_DIR / "cells" / f"{name}.yaml")
    assert cell.name == name


def test_check_wall_names_the_first_corner_off_the_platform():
    """Of the bricks off the construction platform, the first in the design's order is named
    with its first corner off it (counter-clockwise from the rear left)."""
    from drake_masonry.cli.inputs import load_inputs
    from drake_masonry.spec.errors import InputError

    wall, cell = load_inputs(PLANNING_DIR / "walls" / "running_bond_21.yaml")
    platform = cell.construction_platform
    x_edge = platform.X_WC.xyz[0] + 0.5 * platform.size[0]
    for b in ("c5b1", "c2b2"):  # c2b2 comes first in the design; both pushed past the edge
        brick = wall.brick(b)
        brick.X_WO.xyz = [x_edge, *brick.X_WO.xyz[1:]]
    corner = wall.brick("c2b2").footprint()[1]  # +x, −y: the first corner past x_edge
    with pytest.raises(InputError, match=(
            rf"brick 'c2b2': its corner at \({corner[0]:.4f}, {corner[1]:.4f}\) m is off")):
        cell.check_wall(wall)
    assert cell.construction_platform.contains_xy(wall.brick("c0b0").footprint()).all()
