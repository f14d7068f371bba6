"""Tolerance studies on a wall of two brick sizes (whole bricks and half bats): sensing,
correction and sampling each use the brick's own size.

Frames: W world, O brick (top-face centre). Units: metres.
"""

import numpy as np
import pytest

from drake_masonry.spec.cell import shipped_ur10e_cell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.tolerance import load_config
from drake_masonry.spec.wall import running_bond
from drake_masonry.tolerance.correction import Corrector
from drake_masonry.tolerance.geometry import BoxSet, brick_box
from drake_masonry.tolerance.study import Simulator
from drake_masonry.tolerance.world import TrialSeeds, sample_world

CELL = shipped_ur10e_cell()
WALL = running_bond(3, 2, half_bats=True)  # 2 + (half, whole, half) + 2 bricks


def _measured(rows_mm):
    cfg = load_config()
    bd = cfg.brick_dimensions.model_copy(update={"source": "measured", "measured_mm": rows_mm})
    return cfg.model_copy(update={"brick_dimensions": bd})


def test_measured_sizes_are_drawn_per_nominal_size():
    rows = [[195.1, 92.4, 57.3], [193.2, 91.8, 56.9], [96.0, 92.1, 57.2]]
    world = sample_world(WALL, _measured(rows), np.random.default_rng(0))
    for b, s in zip(WALL.in_build_order(), world.size, strict=True):
        mine = [np.array(r) * 1e-3 for r in rows if abs(r[0] * 1e-3 - b.size[0]) < 0.02]
        assert any(np.allclose(s, r, atol=1e-12) for r in mine), (b.id, s)


def test_measured_sizes_must_cover_every_size():
    with pytest.raises(InputError, match="no measured size within 10 % of the nominal size of "
                                         "brick 'c1b0'"):
        sample_world(WALL, _measured([[195.1, 92.4, 57.3]]), np.random.default_rng(0))
    with pytest.raises(InputError, match="row 1 is more than 10 % off every nominal size"):
        sample_world(WALL, _measured([[195.1, 92.4, 57.3], [150.0, 92.0, 57.0],
                                      [96.0, 92.1, 57.2]]), np.random.default_rng(0))


def test_nominal_measurements_reproduce_the_mixed_design():
    dut = Corrector(WALL)
    est = BoxSet(len(WALL.bricks))
    for b in WALL.in_build_order():
        corr = dut.correct(b, b.size, est)
        assert corr.X_WOtarget.IsNearlyEqualTo(b.X_WOdesign, 1e-9), b.id
        est.add(brick_box(b.id, b.X_WOdesign, b.size), b.course)


@pytest.mark.parametrize("sensor", ["model", "raycast"])
def test_zero_noise_adaptive_build_of_the_mixed_wall_meets_its_targets(sensor):
    """The laser scans each brick (half bats too) at its own nominal raster and the corrected
    placement lands on target: heights equal to the targets, every brick laid."""
    cfg = load_config().model_copy(update={"seed": 3, "sensor": sensor}).zero_noise()
    # one size per trial and nominal size: bricks lie level (a within-batch spread tilts them)
    cfg.brick_dimensions.source, cfg.brick_dimensions.spread = "en771", "none"
    r = Simulator(WALL, CELL, cfg).run_trial("adaptive", 0)
    assert r.status == "completed", r.message()
    assert len(r.placed) == len(WALL.bricks)
    assert max(abs(e) for e in r.height_error.values()) < 1e-9
    true = sample_world(WALL, cfg, np.random.default_rng(TrialSeeds.of(3, 0).world)).size
    for placed, s in zip(r.placed, true, strict=True):
        np.testing.assert_allclose(placed.size, s, atol=0)
