"""Wall generators: bonds, corners, openings; exact fills, bonding at the corner, lintels."""

import math

import numpy as np
import pytest

import drake_masonry.spec.bonds as mut
from drake_masonry import PLANNING_DIR
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.wall import US_MODULAR_BRICK, footprint_polygon

L, W, H = US_MODULAR_BRICK
GAP = 0.003


def test_fill_line_is_exact_and_gapped():
    units = mut.fill_line(0.0, 1.05, L, GAP)
    assert units[0].s0 == 0.0 and units[-1].s1 == 1.05
    for a, b in zip(units, units[1:]):
        assert b.s0 - a.s1 == pytest.approx(GAP, abs=1e-12)
    assert [round(u.length, 9) for u in units[:-1]] == [L] * (len(units) - 1)
    assert units[-1].length == pytest.approx(1.05 - 5 * (L + GAP), abs=1e-12)


def test_fill_line_half_bat_first_and_no_sliver():
    half = (L - GAP) / 2
    units = mut.fill_line(0.0, 5 * L + 4 * GAP, L, GAP, first=half)
    assert units[0].length == pytest.approx(half, abs=1e-12)
    assert units[-1].length == pytest.approx(half, abs=1e-12)
    # 2 mm would be left for a last bat: the last two units share the rest equally
    units = mut.fill_line(0.0, 2 * L + 2 * GAP + 0.002, L, GAP)
    assert len(units) == 3 and units[1].length == pytest.approx(units[2].length, abs=1e-12)
    assert min(u.length for u in units) >= mut.MIN_BAT
    with pytest.raises(InputError, match="shorter than the shortest bat"):
        mut.fill_line(0.0, 0.02, L, GAP)


def heads(wall, course):
    """Head-joint centres [m] along x of a straight course."""
    bricks = sorted((b for b in wall.bricks if b.course == course), key=lambda b: b.X_WO.xyz[0])
    return [0.5 * (a.X_WO.xyz[0] + a.size[0] / 2 + b.X_WO.xyz[0] - b.size[0] / 2)
            for a, b in zip(bricks, bricks[1:])]


def test_running_bond_laps_half_a_brick_and_stack_bond_none():
    run = mut.generate(mut.WallSpec(name="r", courses=2, length=5 * L + 4 * GAP))
    lap = np.subtract.outer(heads(run, 1), heads(run, 0))
    assert np.min(np.abs(lap)) == pytest.approx((L + GAP) / 2, abs=1e-9)
    stack = mut.generate(mut.WallSpec(name="s", bond="stack", courses=2,
                                      length=5 * L + 4 * GAP))
    np.testing.assert_allclose(heads(stack, 1), heads(stack, 0), atol=1e-12)


@pytest.mark.parametrize("bond, n", [("english", 3), ("flemish", 3)])
def test_two_wythe_bonds_validate_with_headers(bond, n):
    wall = mut.generate(mut.WallSpec(name=bond, bond=bond, courses=n, length=1.0))
    yaws = {round(b.X_WO.rpy_deg[2]) for b in wall.bricks}
    assert yaws == {0, 90}  # stretchers and headers
    depth = max(b.X_WO.xyz[1] + 0.5 * (b.size[1] if round(b.X_WO.rpy_deg[2]) == 0 else b.size[0])
                for b in wall.bricks)
    assert depth == pytest.approx(L, abs=1e-9)  # wall thickness = one brick length


def test_l_corner_alternates_which_leg_runs_through():
    wall = mut.generate(mut.WallSpec(name="l", courses=4, length=0.488, corner="L",
                                     corner_length=W + GAP + L))
    corner = footprint_polygon(
        __import__("drake_masonry.spec.poses", fromlist=["yaw_transform"]).yaw_transform(
            0.0, (0.488 - W / 2, W / 2, 0.0)), (W, W, 1.0))
    for c in range(4):
        owner = [b for b in wall.bricks if b.course == c
                 and footprint_polygon(b.X_WOdesign, b.size).intersection(corner).area
                 > 0.99 * W * W]
        assert len(owner) == 1
        assert ("a" in owner[0].id) == (c % 2 == 0), (c, owner[0].id)
        # the leg that runs through is laid first in its course
        first = min((b for b in wall.bricks if b.course == c), key=lambda b: b.order)
        assert ("a" in first.id) == (c % 2 == 0)


def test_window_has_a_lintel_bearing_on_both_jambs_and_an_opening():
    wall = mut.generate(mut.shipped_specs()["window"])
    o = mut.shipped_specs()["window"].openings[0]
    lintel = wall.brick("c4lintel0")
    assert lintel.size[0] == pytest.approx(o.width + 2 * o.bearing, abs=1e-12)
    assert lintel.X_WO.xyz[0] == pytest.approx(o.x_start + o.width / 2, abs=1e-12)
    for c in (2, 3):  # nothing in the opening
        for b in wall.bricks:
            if b.course == c:
                x0, x1 = b.X_WO.xyz[0] - b.size[0] / 2, b.X_WO.xyz[0] + b.size[0] / 2
                assert x1 <= o.x_start - GAP + 1e-9 or x0 >= o.x_start + o.width + GAP - 1e-9


def test_every_shipped_wall_regenerates_byte_identically(tmp_path):
    from drake_masonry.spec.shipped import regenerate

    written = regenerate(tmp_path)
    assert sorted(p.name for p in written) == sorted(
        p.name for p in (PLANNING_DIR / "walls").glob("*.yaml"))
    for p in written:
        assert p.read_bytes() == (PLANNING_DIR / "walls" / p.name).read_bytes(), p.name


@pytest.mark.parametrize("kwargs, match", [
    (dict(length=1.0, corner="L"), "corner_length must be > 0"),
    (dict(length=1.0, bond="english", corner="L", corner_length=0.3), "single-wythe"),
    (dict(length=0.5, courses=3, openings=[dict(x_start=0.2, width=0.2, sill=1, head=3)]),
     r"head \(3\) must be below the top course"),
    (dict(length=0.5, openings=[dict(x_start=0.05, width=0.2, sill=1, head=3)]),
     "must lie within the wall's length"),
    (dict(length=float("nan")), "finite"),
])
def test_bad_specs_are_refused(kwargs, match):
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match=match):
        mut.WallSpec(name="bad", **kwargs)


def test_piers_between_openings():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match=r"the pier between openings 0 and 1 is 20.0 mm"):
        mut.WallSpec(name="p", courses=5, length=1.2, openings=[
            dict(x_start=0.1, width=0.3, sill=0, head=3),
            dict(x_start=0.42, width=0.3, sill=0, head=3)])
    with pytest.raises(ValidationError, match="lintels of openings 0 and 1 overlap"):
        mut.WallSpec(name="p", courses=5, length=1.2, openings=[
            dict(x_start=0.1, width=0.3, sill=0, head=3),
            dict(x_start=0.55, width=0.3, sill=0, head=3)])
    wall = mut.generate(mut.WallSpec(name="p", courses=5, length=1.3, openings=[
        dict(x_start=0.1, width=0.3, sill=0, head=3),
        dict(x_start=0.75, width=0.3, sill=0, head=3)]))
    pier = [b for b in wall.bricks if b.course == 1 and 0.4 < b.X_WO.xyz[0] < 0.75]
    assert sum(b.size[0] for b in pier) + GAP * (len(pier) - 1) == pytest.approx(
        0.75 - 0.4 - 2 * GAP, abs=1e-9)
    assert math.isfinite(wall.bricks[0].size[0])
