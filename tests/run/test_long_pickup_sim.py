"""A fixed cell with a long-brick pickup pose (``pickup_long``): the simulated cell and the
tolerance study take each brick from the pose for its length, like the planner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.run.backend import SimBackend
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.pickup import LongPickupSpec
from drake_masonry.spec.poses import PoseSpec, yaw_of
from drake_masonry.spec.tolerance import load_config
from drake_masonry.spec.wall import running_bond


@pytest.fixture(scope="module")
def cells():
    pallet = Workcell.load(PLANNING_DIR / "cells" / "ur10e_cell.yaml")
    r, pch, yaw = pallet.pickup_X_WO.rpy_deg  # the pallet pose turned by 90° about +z
    across = PoseSpec(xyz=pallet.pickup_X_WO.xyz, rpy_deg=[r, pch, yaw + 90.0])
    return pallet, pallet.model_copy(update={
        "pickup_long": LongPickupSpec(min_length=0.15, X_WO=across)})


def test_the_simulated_cell_lays_a_long_brick_across_the_platform(cells):
    pallet, turned = cells
    p = pallet.construction_platform
    wall = running_bond(1, 2, origin=(p.X_WC.xyz[0] - 0.2, 0.0, p.top_z))
    cfg = load_config(None)
    yaws = [math.degrees(yaw_of(SimBackend(wall, c, cfg, 7).true_pickup(0).rotation()))
            for c in (pallet, turned)]
    # the same seeded scatter about the two nominal poses: 90° apart
    assert (yaws[1] - yaws[0]) % 360.0 == pytest.approx(90.0, abs=1e-9)
    nominal = pallet.pickup_X_WO.rpy_deg[2]
    assert abs((yaws[0] - nominal + 180.0) % 360.0 - 180.0) < 5.0


def test_the_tolerance_study_takes_the_long_pose(cells):
    from drake_masonry.tolerance.study import Simulator

    _, turned = cells
    p = turned.construction_platform
    wall = running_bond(1, 2, origin=(p.X_WC.xyz[0] - 0.2, 0.0, p.top_z))
    sim = Simulator(wall, turned, load_config(None))
    nominal = turned.pickup_pose(0.0, length=wall.bricks[0].size[0])
    R, p0 = sim._X_pick0[0]
    np.testing.assert_allclose(R.matrix(), nominal.rotation().matrix(), atol=1e-12)
    np.testing.assert_allclose(p0, nominal.translation(), atol=1e-12)
    turn = math.degrees(yaw_of(R)) - turned.pickup_X_WO.rpy_deg[2]
    assert turn % 360.0 == pytest.approx(90.0, abs=1e-9)
