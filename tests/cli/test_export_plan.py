"""``export PLAN.json``: exporting the reviewed plan file without planning, and its refusals."""

import functools
import json

import pytest

import drake_masonry.spec.wall as design
from drake_masonry import PLANNING_DIR
from drake_masonry.cli.main import main

IRB = str(PLANNING_DIR / "cells" / "irb4600_cell.yaml")


@functools.lru_cache(maxsize=None)
def _validated(tmp_root: str) -> tuple[str, str]:
    """A 2-brick wall and its plan file with trajectories (validated once)."""
    from pathlib import Path

    root = Path(tmp_root)
    wall = root / "w.yaml"
    design.running_bond(1, 2).save(wall)
    plan = root / "p.json"
    assert main(["validate", str(wall), "--json", str(plan), "--trajectories", "--quiet"]) == 0
    return str(wall), str(plan)


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    return _validated(str(tmp_path_factory.mktemp("plan")))


def _one_line_error(capsys, rc, pattern):
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("error: "), err
    assert pattern in err, err


@pytest.mark.parametrize("fmt", ["urscript", "json", "csv"])
def test_export_of_the_plan_file_equals_export_of_the_wall(validated, tmp_path, fmt, capsys):
    wall, plan = validated
    a, b = tmp_path / "from_plan", tmp_path / "from_wall"
    assert main(["export", plan, "--format", fmt, "-o", str(a)]) == 0
    assert main(["export", wall, "--format", fmt, "-o", str(b)]) == 0
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir()) and len(names) >= 2
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n
    assert "exported 2 bricks" in capsys.readouterr().out


def test_refuses_an_edited_plan(validated, tmp_path, capsys):
    _, plan = validated
    doc = json.loads(open(plan).read())
    doc["bricks"][0]["steps"][0]["q_end"][0] += 0.01  # [rad] a hand edit of a checked motion
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(doc))
    out = tmp_path / "out"
    rc = main(["export", str(edited), "--format", "urscript", "-o", str(out)])
    _one_line_error(capsys, rc, "edited.json: digest mismatch: the plan was edited")
    assert not out.exists()


def test_refuses_another_cell_or_wall(validated, tmp_path, capsys):
    wall, plan = validated
    rc = main(["export", plan, "--cell", IRB, "--format", "rapid", "-o", str(tmp_path / "o")])
    _one_line_error(capsys, rc, "the plan was made for another cell")
    other = tmp_path / "other.yaml"
    design.running_bond(1, 3).save(other)
    rc = main(["export", plan, "--wall", str(other), "--format", "urscript",
               "-o", str(tmp_path / "o")])
    _one_line_error(capsys, rc, "the plan was made for another wall")
    rc = main(["export", plan, "--wall", wall, "--cell",
               str(PLANNING_DIR / "cells" / "ur10e_cell.yaml"), "--format", "urscript",
               "-o", str(tmp_path / "ok")])
    assert rc == 0 and (tmp_path / "ok" / "export_manifest.json").is_file()
    assert not (tmp_path / "o").exists()


def test_refuses_a_failed_plan_and_a_plan_without_trajectories(tmp_path, capsys):
    from drake_masonry.spec.cell import shipped_ur10e_cell
    from drake_masonry.spec.poses import PoseSpec

    cell = shipped_ur10e_cell()
    cell.tool.projector.X_TP = PoseSpec(xyz=[0.0, -0.12, -0.12], rpy_deg=[-30.0, 0.0, 0.0])
    cp, wp, pj = tmp_path / "c.yaml", tmp_path / "w.yaml", tmp_path / "p.json"
    cell.save(cp)
    design.running_bond(1, 1).save(wp)
    assert main(["validate", str(wp), "--cell", str(cp), "--json", str(pj), "--quiet"]) == 1
    capsys.readouterr()
    rc = main(["export", str(pj), "--format", "urscript", "-o", str(tmp_path / "o")])
    _one_line_error(capsys, rc, "p.json: plan failed validation (bricks c0b0): not exported")
    good = tmp_path / "good.json"
    assert main(["validate", str(wp), "--json", str(good), "--quiet"]) == 0
    capsys.readouterr()
    rc = main(["export", str(good), "--format", "urscript", "-o", str(tmp_path / "o")])
    _one_line_error(capsys, rc, "good.json: written without --trajectories")
    assert not (tmp_path / "o").exists()
