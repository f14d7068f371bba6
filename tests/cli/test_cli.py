"""The command line: show, exit codes, one-line errors, no partial files."""

import subprocess
import sys

import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.cli.main import main
from drake_masonry.spec.wall import running_bond

WALL = PLANNING_DIR / "walls" / "nonstandard_28.yaml"


def test_show_prints_summary_and_writes_html(tmp_path, capsys):
    out = tmp_path / "cell.html"
    assert main(["show", str(WALL), "--html", str(out)]) == 0
    text = capsys.readouterr().out
    assert "wall   nonstandard_28: 28 bricks in 7 courses" in text
    assert "robot ur10e" in text and "margin" in text
    html = out.read_text()
    assert html.startswith("<!DOCTYPE html>") or "<html" in html[:500]
    assert "<title>nonstandard_28 in ur10e_cell</title>" in html and "Drake MeshCat" not in html
    assert out.stat().st_size > 1_000_000  # the viewer is inlined


def test_show_on_the_abb_cell(capsys):
    assert main(["show", str(WALL), "--cell",
                 str(PLANNING_DIR / "cells" / "irb4600_cell.yaml")]) == 0
    assert "robot irb4600" in capsys.readouterr().out


def test_bad_inputs_exit_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("bricks: [\n")
    html = tmp_path / "x.html"
    assert main(["show", str(bad), "--html", str(html)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "bad.yaml" in err
    assert not html.exists()
    assert main(["show", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml: file not found" in capsys.readouterr().err
    wall = tmp_path / "w.yaml"
    running_bond(1, 1).save(wall)
    cell = tmp_path / "c.yaml"
    cell.write_text((PLANNING_DIR / "cells" / "ur10e_cell.yaml").read_text()
                    .replace("tcp_speed_max: 0.25", "tcp_speed_max: -1"))
    assert main(["show", str(wall), "--cell", str(cell)]) == 2
    assert "field 'motion.tcp_speed_max'" in capsys.readouterr().err


def test_wall_off_the_platform_is_named(tmp_path, capsys):
    wall = running_bond(1, 1, origin=(3.0, 0.0, 0.4))
    p = tmp_path / "far.yaml"
    wall.save(p)
    assert main(["show", str(p)]) == 2
    err = capsys.readouterr().err
    assert "brick 'c0b0': its corner at (3.0000, 0.0000) m is off the cell's construction " \
           "platform (centre (0.4500, 0.0500) m, size 1.4000 x 0.5000 m, yaw 0 deg)" in err


def test_console_script_has_no_traceback(tmp_path):
    bad = tmp_path / "nan.yaml"
    bad.write_text("name: x\nplatform_z: .nan\n")
    r = subprocess.run([sys.executable, "-m", "drake_masonry.cli", "show", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert r.stderr.strip() == f"error: {bad}: field 'platform_z': must be finite, got nan"


def test_console_script_refuses_hostile_inputs_and_options(tmp_path):
    """The real entry point (no in-process shortcuts): an alias bomb, /dev/zero, a NaN gate."""
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("l0: &l0 [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]\n" for i in range(1, 9)))
    out = tmp_path / "out.json"
    for argv, message in (
            (["show", str(bomb)], "nodes after expanding aliases"),
            (["cycle", "/dev/zero", "-o", str(tmp_path / "c")], "/dev/zero: not a regular file"),
            (["tolerance", str(WALL), "--max-adaptive-collision-rate", "nan", "--json",
              str(out)], "argument --max-adaptive-collision-rate: 'nan' is not in [0, 1]"),
            (["validate", str(WALL), "--json", str(WALL)], "output would overwrite the input")):
        r = subprocess.run([sys.executable, "-m", "drake_masonry.cli", *argv],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and message in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bomb.yaml"]


def test_fixed_base_jobs_refuse_a_track_cell_before_any_work(tmp_path, capsys):
    """The tolerance study, validate --tolerance and the online run model one fixed base: on a
    track cell they would silently put every brick at track position 0, so they refuse it."""
    wall = str(PLANNING_DIR / "walls" / "nonstandard_28.yaml")
    cell = str(PLANNING_DIR / "cells" / "irb4600_track_cell.yaml")
    tol = str(PLANNING_DIR / "tolerance" / "default.yaml")
    out = tmp_path / "plan.json"
    for argv, what in (
            (["tolerance", wall, "--cell", cell, "--trials", "2"], "the tolerance study"),
            (["validate", wall, "--cell", cell, "--tolerance", tol, "--json", str(out)],
             "validate --tolerance"),
            (["run", wall, "--cell", cell, "--log", str(tmp_path / "run.csv")],
             "the online run")):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1
        assert err.startswith(f"error: cell 'irb4600_track_cell': {what} models a robot on a "
                              "fixed base")
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_validated_plan_freezes_the_collector_only_while_it_plans(monkeypatch):
    """The plan runs with the objects alive before it frozen (gc.freeze) and unfreezes them
    afterwards, so nothing alive at the call stays out of collection (no leak in a long
    session that validates many walls)."""
    import gc

    from drake_masonry.cli.commands.validate import validated_plan
    from drake_masonry.spec.cell import shipped_ur10e_cell

    frozen = []
    freeze = gc.freeze
    monkeypatch.setattr(gc, "freeze", lambda: (freeze(), frozen.append(gc.get_freeze_count())))
    plan = validated_plan(running_bond(1, 2), shipped_ur10e_cell())
    assert plan.ok and len(plan.tasks) == 2
    assert len(frozen) == 1 and frozen[0] > 10_000  # the modules' objects were frozen
    assert gc.get_freeze_count() == 0


def test_outputs_that_could_not_be_written_are_refused_before_any_work(tmp_path, capsys,
                                                                       monkeypatch):
    """A figure suffix matplotlib cannot write, and ``-`` for an output that cannot go to
    standard output (it would be a file named ``-``, written unchecked after the work)."""
    from drake_masonry.cli.commands import validate as validate_cmd

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(validate_cmd, "validated_plan", lambda *a, **k: 1 / 0)  # no work
    errs = []
    for argv, line in (
            (["--figure", "t.txt"], "error: t.txt: cannot write a figure as '.txt' (one of "),
            (["--figure", "-"], "error: --figure -: this output cannot go to standard output; "
                                "name a file (./- for a file named '-')"),
            (["--json", "-"], "error: --json -: this output cannot go to standard output; "),
            (["--report", "-", "--json", "p.json"], "error: --report -: ")):
        assert main(["validate", str(WALL), "--quiet", *argv]) == 2
        errs.append(capsys.readouterr().err)
        assert errs[-1].startswith(line) and errs[-1].count("\n") == 1, errs[-1]
    assert ".pdf, " in errs[0] and ".png, " in errs[0] and ".svg, " in errs[0]  # matplotlib's
    assert list(tmp_path.iterdir()) == []


def test_a_figure_is_written_in_the_format_of_its_suffix(tmp_path):
    wall = PLANNING_DIR / "walls" / "running_bond_21.yaml"
    assert main(["validate", str(wall), "--quiet", "--figure", str(tmp_path / "b.SVG"),
                 "--json", str(tmp_path / "p.json")]) == 0
    assert (tmp_path / "b.SVG").read_text().lstrip().startswith("<?xml")


def test_tolerance_json_goes_to_standard_output_without_a_path(capsys):
    import json

    wall = PLANNING_DIR / "walls" / "running_bond_21.yaml"
    assert main(["tolerance", str(wall), "--trials", "1", "--seed", "0", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["open-loop"]["trials"] == 1 and doc["adaptive"]["trials"] == 1


def test_run_checks_its_log_and_what_it_writes_beside_it_before_any_work(tmp_path, capsys,
                                                                         monkeypatch):
    """``run --log`` was not an output: ``--log WALL`` overwrote the wall with the event log."""
    from drake_masonry.cli.commands import run as run_cmd

    monkeypatch.setattr(run_cmd, "load_inputs", lambda *a: pytest.fail("the work started"))
    wall = tmp_path / "w.yaml"
    wall.write_bytes((PLANNING_DIR / "walls" / "running_bond_21.yaml").read_bytes())
    before = wall.read_bytes()
    (tmp_path / "x.state.json").mkdir()
    (tmp_path / "y_bricks").write_text("a file where the bricks' folder goes")
    for argv, line in (
            (["--log", str(wall)], f"error: {wall}: output would overwrite the input {wall}"),
            (["--log", str(tmp_path / "x.csv")],
             f"error: {tmp_path / 'x.state.json'}: is a folder, expected a file"),
            (["--log", str(tmp_path / "y.csv")],
             f"error: {tmp_path / 'y_bricks'}: exists and is not a folder"),
            (["--log", "-"], "error: --log -: this output cannot go to standard output"),
            (["--log", str(tmp_path / "r.csv"), "--tolerance", str(tmp_path / "none.yaml")],
             f"error: {tmp_path / 'none.yaml'}: file not found")):
        assert main(["run", str(wall), *argv]) == 2
        err = capsys.readouterr().err
        assert err.startswith(line) and err.count("\n") == 1, err
    assert wall.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.yaml", "x.state.json", "y_bricks"]


def test_sweep_checks_its_output_folder_before_any_work(tmp_path, capsys):
    sweep = tmp_path / "s.yaml"
    sweep.write_text("walls: [w.yaml]\ncells: [c.yaml]\nconfigs: [t.yaml]\n")
    assert main(["sweep", str(sweep), "--out", str(sweep), "--serial"]) == 2
    assert capsys.readouterr().err == f"error: {sweep}: output would overwrite the input {sweep}\n"
    (tmp_path / "s_results").write_text("a file where the default folder goes")
    assert main(["sweep", str(sweep), "--serial"]) == 2
    out = tmp_path / "s_results"
    assert capsys.readouterr().err == f"error: {out}: exists and is not a folder\n"
    assert main(["sweep", str(tmp_path / "none.yaml")]) == 2
    assert capsys.readouterr().err == f"error: {tmp_path / 'none.yaml'}: file not found\n"


def test_numeric_options_name_their_range_exactly(capsys):
    """An integer option's bounds in full (a seed's range was printed as [0, 4.29497e+09])."""
    import argparse

    from drake_masonry.cli.inputs import number

    for parse, text, message in (
            (number(0, 2**32 - 1, integer=True), "-1", "'-1' is not in [0, 4294967295]"),
            (number(0, 2**32 - 1, integer=True), "1.5", "'1.5' is not an integer"),
            (number(0.0, 0.25), "0.3", "'0.3' is not in [0, 0.25]"),
            (number(1.0, 1000.0), "nan", "'nan' is not in [1, 1000]")):
        with pytest.raises(argparse.ArgumentTypeError) as e:
            parse(text)
        assert str(e.value) == message
    assert number(0, 2**32 - 1, integer=True)("4294967295") == 2**32 - 1
    assert main(["tolerance", str(WALL), "--seed", "4294967296"]) == 2
    assert "argument --seed: '4294967296' is not in [0, 4294967295]" in capsys.readouterr().err
