"""design, import and cad on the command line: the walls they write validate, errors are one
line with exit 2, nothing is written on bad input."""

import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.cli.main import main
from drake_masonry.spec.wall import WallDesign


def one_line_error(capsys, *parts):
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    for p in parts:
        assert p in err, err


def test_design_running_bond_then_validate(tmp_path, capsys):
    out = tmp_path / "w.yaml"
    assert main(["design", "running-bond", "--courses", "3", "--per-course", "5",
                 "-o", str(out)]) == 0
    wall = WallDesign.load(out)
    assert len(wall.bricks) == 16 and wall.n_courses == 3
    assert sorted({round(b.size[0], 6) for b in wall.bricks}) == [0.0955, 0.194]
    capsys.readouterr()
    assert main(["validate", str(out)]) == 0
    assert "bricks buildable: 16 of 16" in capsys.readouterr().out


@pytest.mark.parametrize("extra", [
    ["--corner", "L", "--corner-length", "0.289", "--length", "0.488"],
    ["--per-course", "4", "--opening", "0.294", "0.197", "2", "4"],
    ["--per-course", "4", "--max-yaw", "10"],
])
def test_design_variants_write_valid_walls(extra, tmp_path):
    kind = "rotated-bond" if "--max-yaw" in extra else "running-bond"
    out = tmp_path / "w.yaml"
    assert main(["design", kind, "--courses", "5", *extra, "-o", str(out)]) == 0
    WallDesign.load(out)


@pytest.mark.parametrize("args, parts", [
    (["running-bond", "--courses", "3"], ["give --per-course N or --length M"]),
    (["running-bond", "--courses", "3", "--per-course", "3", "--gap", "nan"],
     ["--gap: must be finite"]),
    (["running-bond", "--courses", "3", "--per-course", "12"],
     ["off the cell's construction platform", "size 1.4000 x 0.5000 m"]),
    (["spec"], ["give the SPEC.yaml"]),
    (["running-bond", "--courses", "0", "--per-course", "3"], ["field 'courses'"]),
    # the options given in mm are refused in mm (the design's limits are in metres)
    (["running-bond", "--courses", "3", "--per-course", "3", "--brick", "0", "0.1", "0.05"],
     ["--brick: each size must be in (0, 2000] mm, got 0 0.1 0.05"]),
    (["running-bond", "--courses", "3", "--per-course", "3", "--gap", "30.5"],
     ["--gap: must be in [0, 30] mm, got 30.5"]),
    (["running-bond", "--courses", "3", "--per-course", "3", "--adhesive", "-0.1"],
     ["--adhesive: must be in [0, 30] mm, got -0.1"]),
])
def test_design_errors(args, parts, tmp_path, capsys):
    out = tmp_path / "w.yaml"
    assert main(["design", *args, "-o", str(out)]) == 2
    one_line_error(capsys, *parts)
    assert not out.exists()


def test_design_from_a_spec_file_and_refusing_to_overwrite_it(tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text("name: t\ncourses: 4\nlength: 1.0\ncorner: T\ncorner_length: 0.2\n")
    out = tmp_path / "t.yaml"
    assert main(["design", "spec", str(spec), "-o", str(out)]) == 0
    assert WallDesign.load(out).n_courses == 4
    assert main(["design", "spec", str(spec), "-o", str(spec)]) == 2
    one_line_error(capsys, "output would overwrite the input")
    spec.write_text("name: t\ncourses: 4\nlength: 1.0\nbrick: [0.2, 0.1]\n")
    assert main(["design", "spec", str(spec), "-o", str(out)]) == 2
    one_line_error(capsys, "spec.yaml", "brick")


@pytest.mark.parametrize("suffix", [".3dm", ".glb"])
def test_cad_then_import_round_trip(suffix, tmp_path, capsys):
    wall_path = PLANNING_DIR / "walls" / "window.yaml"
    out = tmp_path / f"w{suffix}"
    assert main(["cad", str(wall_path), "-o", str(out)]) == 0
    assert out.stat().st_size > 1000
    if suffix == ".3dm":
        back = tmp_path / "back.yaml"
        assert main(["import", str(out), "-o", str(back), "--platform-z", "0.4"]) == 0
        a, b = WallDesign.load(wall_path), WallDesign.load(back)
        for x in a.bricks:
            assert x.X_WOdesign.IsNearlyEqualTo(b.brick(x.id).X_WOdesign, 1e-9)


def test_import_errors(tmp_path, capsys):
    bad = tmp_path / "w.txt"
    bad.write_text("x")
    assert main(["import", str(bad), "-o", str(tmp_path / "o.yaml")]) == 2
    one_line_error(capsys, "unknown format")
    csv = tmp_path / "w.csv"
    csv.write_text("id,x_mm\n")
    assert main(["import", str(csv), "-o", str(tmp_path / "o.yaml")]) == 2
    one_line_error(capsys, "w.csv", "missing column 'yaw_deg'")
    assert main(["import", str(tmp_path / "none.3dm"), "-o", str(tmp_path / "o.yaml")]) == 2
    one_line_error(capsys, "file not found")
    assert not (tmp_path / "o.yaml").exists()
