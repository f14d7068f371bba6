"""Tests of drake_masonry.tolerance.sweep and ``drake-masonry sweep``: Parquet rows, resuming,
a 2-worker LocalCluster equal to the serial run, named input errors.

Frames: W world, O brick. Units: metres; rates are fractions of trials.
"""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest

from drake_masonry.cli.main import main
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.tolerance import SweepSpec
from drake_masonry.spec.wall import running_bond
from drake_masonry.tolerance.sweep import run_sweep, sweep_cases


def _sweep_file(tmp_path, trials=3):
    for c, b in ((2, 2), (2, 3)):
        running_bond(c, b).save(tmp_path / f"rb_{c}x{b}.yaml")
    p = tmp_path / "sweep.yaml"
    p.write_text(f"walls: [rb_2x2.yaml, rb_2x3.yaml]\nseeds: [1, 2]\ntrials: {trials}\n")
    return p


def test_sweep_cases_rows_and_resume(tmp_path):
    cases = sweep_cases(SweepSpec.load(_sweep_file(tmp_path)))
    assert [c.key.split("__")[0] for c in cases] == ["rb_2x2"] * 2 + ["rb_2x3"] * 2
    assert [c.cfg.seed for c in cases] == [1, 2, 1, 2] and cases[0].cfg.trials == 3
    rep = run_sweep(cases, tmp_path / "out")
    assert (rep.computed, rep.skipped) == (4, 0)
    rows = pq.read_table(rep.table).to_pylist()
    assert [(r["wall"], r["seed"], r["mode"]) for r in rows] == [
        (w, s, m) for w in ("running_bond_4", "running_bond_6") for s in (1, 2)
        for m in ("open-loop", "adaptive")]
    assert all(r["trials"] == 3 and 0.0 <= r["collision_rate"] <= 1.0 for r in rows)
    assert all(len(r["course_height_mae_mean_m"]) == 2 for r in rows)
    assert rep.figure.stat().st_size > 1000
    again = run_sweep(cases, tmp_path / "out")
    assert (again.computed, again.skipped) == (0, 4)
    assert pq.read_table(again.table).to_pylist() == rows
    more = sweep_cases(SweepSpec.load(_sweep_file(tmp_path, trials=4)))
    assert run_sweep(more, tmp_path / "out").computed == 4  # changed inputs: new cases


def test_sweep_on_a_2_worker_local_cluster_equals_serial(tmp_path, capsys):
    path = _sweep_file(tmp_path)
    assert main(["sweep", str(path), "--serial", "--out", str(tmp_path / "serial"),
                 "--no-progress"]) == 0
    assert main(["sweep", str(path), "--workers", "2", "--out", str(tmp_path / "dask"),
                 "--no-progress"]) == 0
    assert "4 cases: 4 computed, 0 already finished" in capsys.readouterr().out
    serial = pq.read_table(tmp_path / "serial" / "results.parquet")
    dask = pq.read_table(tmp_path / "dask" / "results.parquet")
    assert serial.num_rows == 8 and dask.equals(serial)


def test_sweep_input_errors_are_named(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text("walls: [missing.yaml]\n")
    with pytest.raises(InputError, match=r"bad.yaml: field 'walls\[0\]': no such file"):
        SweepSpec.load(p)
    assert main(["sweep", str(p), "--serial"]) == 2
    assert "no such file" in capsys.readouterr().err
    p.write_text("walls: []\n")
    with pytest.raises(InputError, match="walls"):
        SweepSpec.load(p)
    assert main(["sweep", str(_sweep_file(tmp_path)), "--workers", "0"]) == 2


def test_shipped_example_sweep_loads():
    from drake_masonry import PLANNING_DIR

    cases = sweep_cases(SweepSpec.load(PLANNING_DIR / "tolerance" / "sweep_example.yaml"))
    assert [(c.wall.name, c.cfg.seed, c.cfg.trials) for c in cases] == [
        ("running_bond_21", 0, 50), ("running_bond_21", 1, 50),
        ("nonstandard_28", 0, 50), ("nonstandard_28", 1, 50)]
