"""The ``pickup_long:`` block of a workcell: which pose a brick is picked at, bad values."""

import math

import numpy as np
import pytest
import yaml

from drake_masonry import PLANNING_DIR
from drake_masonry.spec.cell import Workcell, shipped_irb4600_cell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import load_yaml_model, model_to_yaml
from drake_masonry.spec.poses import yaw_of

TRACK_CELL = PLANNING_DIR / "cells" / "irb4600_track_cell.yaml"


def test_bricks_from_min_length_on_lie_across_the_track_cells_platform():
    """Shorter than 0.2 m: at pickup_X_WO (yaw 0); from 0.2 m (the facade's 0.9 m lintel):
    turned by 90°, the same centre; both ride on the carriage, top face at the brick height."""
    cell = Workcell.load(TRACK_CELL)
    assert cell.pickup_long.min_length == 0.2
    for length, yaw in ((0.194, 0.0), (0.2 - 1e-9, 0.0), (0.2, math.pi / 2), (0.9, math.pi / 2)):
        X_WO = cell.pickup_pose(0.057, 2.5, length)
        assert yaw_of(X_WO.rotation()) == pytest.approx(yaw, abs=1e-12), length
        np.testing.assert_allclose(X_WO.translation(), [1.9, -1.0, 0.657], atol=1e-12)
    # without a length (the fixed-base jobs): the pallet pose
    assert yaw_of(cell.pickup_pose(0.057).rotation()) == pytest.approx(0.0, abs=1e-12)


def test_a_cell_without_a_long_brick_pickup_picks_every_brick_at_pickup_X_WO():
    cell = shipped_irb4600_cell()
    assert cell.pickup_long is None
    assert "pickup_long" not in model_to_yaml(cell)
    assert cell.pickup_pose(0.057, 0.0, 0.9).IsExactlyEqualTo(cell.pickup_pose(0.057))


@pytest.mark.parametrize(("change", "message"), [
    ({"X_WO": {"xyz": [-0.6, -0.7, 0.657]}},
     r"pickup_long\.X_WO xy = \[-0\.6, -0\.7\] m is off the pickup platform"),
    ({"X_WO": {"xyz": [-0.6, -1.0, 0.6]}},
     r"pickup_long\.X_WO z = 0\.6 m must be above the pickup platform top 0\.6 m"),
    ({"min_length": 0.0}, r"field 'pickup_long\.min_length'"),
    ({"min_length": float("nan")}, r"field 'pickup_long\.min_length': must be finite"),
])
def test_bad_long_brick_pickups_are_one_line_errors_naming_the_field(tmp_path, change, message):
    data = yaml.safe_load(TRACK_CELL.read_text())
    data["pickup_long"].update(change)
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match=message) as e:
        load_yaml_model(path, Workcell)
    assert "\n" not in str(e.value)
    assert str(path) in str(e.value)


def test_a_pallet_pose_off_the_platform_is_refused_too(tmp_path):
    data = yaml.safe_load(TRACK_CELL.read_text())
    data["pickup_X_WO"]["xyz"] = [-0.2, -1.0, 0.657]
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match=r"pickup_X_WO xy = \[-0\.2, -1\.0\] m is off the pickup "
                                         r"platform \(the brick's centre must rest on it\)"):
        load_yaml_model(path, Workcell)
