"""Wall designs: generators, validation messages, YAML round trip."""

import math

import numpy as np
import pytest

import drake_masonry.spec.wall as mut
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import model_to_yaml


def test_running_bond_counts_and_gaps():
    dut = mut.running_bond(7, 3)
    assert len(dut.bricks) == 21
    assert dut.n_courses == 7
    assert [len(dut.course(c)) for c in range(7)] == [3] * 7
    gaps = mut.neighbour_gaps(dut)
    assert len(gaps) == 7 * 2
    for a, b, d in gaps:
        assert d == pytest.approx(0.003, abs=1e-12), (a, b)
    # Course tops: platform + (c + 1) (h + adhesive).
    for c in range(7):
        assert dut.course_top_z(c) == pytest.approx(0.4 + (c + 1) * (0.057 + 0.0008), abs=1e-12)
    # Odd courses are shifted by half a pitch.
    x0 = dut.course(0)[0].X_WO.xyz[0]
    x1 = dut.course(1)[0].X_WO.xyz[0]
    assert x1 - x0 == pytest.approx((0.194 + 0.003) / 2, abs=1e-12)


@pytest.mark.parametrize("n_courses, per_course", [(1, 1), (2, 5), (9, 2)])
def test_generators_any_size(n_courses, per_course):
    for gen in (mut.running_bond, mut.rotated_bond):
        dut = gen(n_courses, per_course)
        assert len(dut.bricks) == n_courses * per_course
        assert sorted(b.order for b in dut.bricks) == list(range(n_courses * per_course))
    dut = mut.running_bond(n_courses, per_course, half_bats=True)
    n = n_courses * per_course + n_courses // 2
    assert len(dut.bricks) == n
    assert sorted(b.order for b in dut.bricks) == list(range(n))


def test_rotated_bond_gaps_and_yaw():
    dut = mut.rotated_bond(7, 4, max_yaw_deg=15.0)
    assert len(dut.bricks) == 28
    for a, b, d in mut.neighbour_gaps(dut):
        assert d == pytest.approx(0.003, abs=1e-9), (a, b)
    yaws = np.array([b.X_WO.rpy_deg[2] for b in dut.bricks])
    assert np.max(np.abs(yaws)) <= 15.0 + 1e-12
    assert np.max(np.abs(yaws)) > 10.0  # really rotated


def test_running_bond_halves_closes_odd_courses_with_half_bats():
    dut = mut.running_bond(7, 3, half_bats=True)
    assert len(dut.bricks) == 4 * 3 + 3 * 4
    half = (0.194 - 0.003) / 2
    for c in range(7):
        lengths = [b.size[0] for b in sorted(dut.course(c), key=lambda b: b.X_WO.xyz[0])]
        assert lengths == ([0.194] * 3 if c % 2 == 0 else [half, 0.194, 0.194, half]), c
        lo = min(b.footprint()[:, 0].min() for b in dut.course(c))
        hi = max(b.footprint()[:, 0].max() for b in dut.course(c))
        assert (lo, hi) == (pytest.approx(0.0, abs=1e-12), pytest.approx(0.588, abs=1e-12))
    for a, b, d in mut.neighbour_gaps(dut):
        assert d == pytest.approx(0.003, abs=1e-12), (a, b)
    # every head joint of course 1 sits over the middle of a course-0 brick
    joints = [b.footprint()[:, 0].max() + 0.0015 for b in dut.course(1)[:-1]]
    middles = [b.X_WO.xyz[0] for b in dut.course(0)]
    np.testing.assert_allclose(joints, middles, atol=1e-12)
    assert dut.alignment.end.point[0] == pytest.approx(0.588, abs=1e-12)


def test_default_brick_is_us_modular():
    dut = mut.running_bond(1, 1)
    assert dut.bricks[0].size == [0.194, 0.092, 0.057]


def test_yaml_round_trip_is_lossless(tmp_path):
    for dut in mut.shipped_walls().values():
        p = tmp_path / "w.yaml"
        dut.save(p)
        back = mut.WallDesign.load(p)
        assert back == dut
        assert model_to_yaml(back) == model_to_yaml(dut)


def _write(tmp_path, wall):
    p = tmp_path / "bad.yaml"
    wall.save(p)
    return p


def test_overlap_is_rejected_with_ids(tmp_path):
    wall = mut.running_bond(1, 3)
    wall.bricks[1].X_WO.xyz = [wall.bricks[0].X_WO.xyz[0] + 0.1, *wall.bricks[1].X_WO.xyz[1:]]
    with pytest.raises(InputError, match=r"brick 'c0b1' overlaps brick 'c0b0'"):
        mut.WallDesign.load(_write(tmp_path, wall))


def test_too_small_gap_is_rejected(tmp_path):
    wall = mut.running_bond(1, 2)
    x = wall.bricks[0].X_WO.xyz[0] + 0.194 + 0.002  # 2 mm gap < 3 mm
    wall.bricks[1].X_WO.xyz = [x, *wall.bricks[1].X_WO.xyz[1:]]
    with pytest.raises(InputError, match=r"brick 'c0b1' is 2\.000 mm from brick 'c0b0'"):
        mut.WallDesign.load(_write(tmp_path, wall))



def test_first_gap_fault_in_design_order_is_named_on_a_large_wall(tmp_path):
    """Of two faults far apart, the one of the earlier brick pair in design order is named
    (the neighbours come from a spatial index, the order from the design)."""
    wall = mut.running_bond(10, 20)
    late, early = wall.brick("c8b11"), wall.brick("c2b4")
    x = wall.brick("c8b10").X_WO.xyz[0] + 0.194 + 0.002  # 2 mm gap < 3 mm
    late.X_WO.xyz = [x, *late.X_WO.xyz[1:]]
    early.X_WO.xyz = [wall.brick("c2b3").X_WO.xyz[0] + 0.1, *early.X_WO.xyz[1:]]
    with pytest.raises(InputError, match=r"brick 'c2b4' overlaps brick 'c2b3'"):
        mut.WallDesign.load(_write(tmp_path, wall))
    early.X_WO.xyz = [wall.brick("c2b3").X_WO.xyz[0] + 0.197, *early.X_WO.xyz[1:]]
    with pytest.raises(InputError, match=r"brick 'c8b11' is 2\.000 mm from brick 'c8b10'"):
        mut.WallDesign.load(_write(tmp_path, wall))


def test_support_laid_later_is_named_on_a_large_wall(tmp_path):
    """A brick built before one of the bricks under it names that brick (its supports come
    from the spatial index; the first in design order is named)."""
    wall = mut.running_bond(6, 15)
    above, below = wall.brick("c4b7"), wall.brick("c3b7")
    above.order, below.order = below.order, above.order
    with pytest.raises(InputError, match=r"brick 'c4b7' is built before brick 'c3b7'"):
        mut.WallDesign.load(_write(tmp_path, wall))

def test_floating_brick_is_rejected(tmp_path):
    wall = mut.running_bond(2, 2)
    b = wall.brick("c1b1")
    b.X_WO.xyz = [b.X_WO.xyz[0], b.X_WO.xyz[1], b.X_WO.xyz[2] + 0.01]
    with pytest.raises(InputError, match=r"brick 'c1b1' is unsupported"):
        mut.WallDesign.load(_write(tmp_path, wall))


def test_nan_pose_is_rejected_naming_brick_field(tmp_path):
    text = mut.running_bond(1, 2).model_dump(mode="json")
    text["bricks"][1]["X_WO"]["xyz"][0] = float("nan")
    import yaml

    p = tmp_path / "nan.yaml"
    p.write_text(yaml.safe_dump(text))
    with pytest.raises(InputError, match=r"nan\.yaml: field 'bricks\.1\.X_WO\.xyz\.0'"):
        mut.WallDesign.load(p)


def test_negative_size_and_duplicate_id(tmp_path):
    import yaml

    data = mut.running_bond(1, 2).model_dump(mode="json")
    data["bricks"][0]["size"][2] = -0.057
    p = tmp_path / "neg.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match=r"field 'bricks\.0\.size': every dimension must be > 0"):
        mut.WallDesign.load(p)
    data = mut.running_bond(1, 2).model_dump(mode="json")
    data["bricks"][1]["id"] = data["bricks"][0]["id"]
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match=r"duplicate brick id 'c0b0'"):
        mut.WallDesign.load(p)


def test_malformed_yaml_and_unknown_field(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("bricks: [1, 2\nname: x\n")
    with pytest.raises(InputError, match=r"broken\.yaml: malformed YAML at line"):
        mut.WallDesign.load(p)
    import yaml

    data = mut.running_bond(1, 1).model_dump(mode="json")
    data["colour"] = "red"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match=r"field 'colour': Extra inputs are not permitted"):
        mut.WallDesign.load(p)


def test_tilted_brick_rejected(tmp_path):
    wall = mut.running_bond(1, 1)
    wall.bricks[0].X_WO.rpy_deg = [5.0, 0.0, 0.0]
    with pytest.raises(InputError, match=r"brick 'c0b0'.*laid flat"):
        mut.WallDesign.load(_write(tmp_path, wall))


def test_brick_corners_top_face_frame():
    wall = mut.running_bond(1, 1)
    b = wall.bricks[0]
    top = mut.brick_corners(b.X_WOdesign, b.size, "top")
    bottom = mut.brick_corners(b.X_WOdesign, b.size, "bottom")
    assert np.allclose(top.mean(axis=0), b.X_WO.xyz, atol=1e-12)
    assert np.allclose(top[:, 2] - bottom[:, 2], 0.057, atol=1e-12)
    assert math.isclose(np.ptp(top[:, 0]), 0.194, abs_tol=1e-12)
