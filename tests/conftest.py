"""Shared, seeded fixtures: shipped inputs and (cached) validated plans."""

import functools

import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.cli.inputs import load_inputs

WALLS = ("running_bond_21", "nonstandard_28", "running_bond_halves")
CELLS = ("ur10e_cell", "irb4600_cell")


@functools.lru_cache(maxsize=None)
def shipped(wall: str, cell: str):
    return load_inputs(PLANNING_DIR / "walls" / f"{wall}.yaml",
                       PLANNING_DIR / "cells" / f"{cell}.yaml")


@functools.lru_cache(maxsize=None)
def shipped_plan(wall: str, cell: str):
    """The validated plan of a shipped wall in a shipped cell (computed once per session)."""
    from drake_masonry.planner.planner import Planner

    w, c = shipped(wall, cell)
    planner = Planner(w, c)
    return planner, planner.plan()


@pytest.fixture
def rng():
    import numpy as np

    return np.random.default_rng(0)
