"""Tests of drake_masonry.tolerance.sensitivity and its report: SALib wrappers on functions
with known indices, the factor table, the study as a model (common random numbers, worker
count), the CLI's table, figure, CSV and its rejected options.

Units: scale factors [-]; outputs as the module states (probability [-], MAE [m]).
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.cli.main import main
from drake_masonry.reports.sensitivity import format_table, plot_sensitivity, write_csv
from drake_masonry.spec.cell import shipped_ur10e_cell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.tolerance import load_config
from drake_masonry.spec.wall import shipped_walls
from drake_masonry.tolerance import sensitivity as sa
from drake_masonry.tolerance.study import Simulator
from drake_masonry.tolerance.world import TrialSeeds, sample_world

CELL = shipped_ur10e_cell()
WALL = shipped_walls()["running_bond_21"]
WALL_FILE = str(PLANNING_DIR / "walls" / "running_bond_21.yaml")


def _ishigami(X: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    return np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2 + b * X[:, 2] ** 4 * np.sin(X[:, 0])


def _ishigami_indices(a: float = 7.0, b: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Analytic (S1, ST) of the Ishigami function on [-π, π]³."""
    p4, p8 = math.pi ** 4, math.pi ** 8
    v1, v2, v13 = 0.5 * (1 + b * p4 / 5) ** 2, a * a / 8, 8 * b * b * p8 / 225
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_morris_of_a_linear_model_gives_each_slope_times_the_range():
    # y = 3 x0 + x1 + 0 x2 on [0, 2]: every elementary effect of x_i is a_i · (2 − 0).
    res = sa.run_analysis(lambda X: X @ np.array([3.0, 1.0, 0.0]), ["a", "b", "c"], ["y"],
                          ["-"], "morris", samples=10, seed=0)
    idx = res.indices["y"]
    np.testing.assert_allclose(idx["mu_star"], [6.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(idx["sigma"], 0.0, atol=1e-12)
    assert res.ranking("y") == [0, 1, 2]
    assert len(res.X) == 10 * (3 + 1) == res.settings["evaluations"]


def test_sobol_of_the_ishigami_function_matches_the_analytic_indices():
    s1, st = _ishigami_indices()
    res = sa.run_analysis(_ishigami, ["x1", "x2", "x3"], ["y"], ["-"], "sobol", samples=1024,
                          seed=0, scale_range=(-math.pi, math.pi))
    idx = res.indices["y"]
    assert len(res.X) == 1024 * (3 + 2)
    np.testing.assert_allclose(idx["S1"], s1, atol=0.03)   # 0.314, 0.442, 0
    np.testing.assert_allclose(idx["ST"], st, atol=0.03)   # 0.558, 0.442, 0.244
    assert np.all(np.abs(idx["ST"] - st) <= idx["ST_conf"])
    assert res.ranking("y") == [0, 1, 2]


def test_bad_method_and_sizes_are_rejected_with_one_line():
    with pytest.raises(InputError, match="--method: unknown method 'fast'"):
        sa.check_options("fast", 10, 3)
    with pytest.raises(InputError, match="sobol needs a power of 2.*got 24"):
        sa.check_options("sobol", 24, 3)
    with pytest.raises(InputError, match="morris needs at least 2, got 1"):
        sa.check_options("morris", 1, 3)
    with pytest.raises(InputError, match="at least 2 factors, got 1"):
        sa.check_options("morris", 4, 1)


# ----------------------------------------------------------------------- the factor table
def test_scaled_config_multiplies_every_sigma_of_a_factor():
    cfg = load_config()
    out = sa.scaled_config(cfg, {"grasp_slip": 2.0, "laser": 0.5}, CELL)
    assert out.grasp_slip.sigma_xy == pytest.approx(2 * cfg.grasp_slip.sigma_xy, abs=1e-15)
    assert out.grasp_slip.sigma_z == pytest.approx(2 * cfg.grasp_slip.sigma_z, abs=1e-15)
    assert out.grasp_slip.sigma_yaw_deg == pytest.approx(0.1)
    # null laser noise = the config laser's repeatability (8 µm), scaled
    assert out.laser_noise_sigma == pytest.approx(0.5 * cfg.laser.repeatability)
    assert out.measurement.top_sigma == pytest.approx(0.5 * cfg.measurement.top_sigma)
    assert out.pickup_scatter == cfg.pickup_scatter and cfg.grasp_slip.sigma_yaw_deg == 0.05


def test_every_factor_path_exists_and_unknown_factors_are_named(monkeypatch):
    sa.StudyModel(WALL, CELL, load_config(), list(sa.FACTORS), 1)  # checks every path
    with pytest.raises(InputError, match="unknown factor 'warp'; choose from brick_size"):
        sa.scaled_config(load_config(), {"warp": 1.0}, CELL)
    monkeypatch.setitem(sa.FACTORS, "bad", sa.Factor("bad", ("adhesive.spread",)))
    with pytest.raises(InputError, match="factor 'bad': no config field 'adhesive.spread'"):
        sa.StudyModel(WALL, CELL, load_config(), ["bad", "bed"], 1)
    monkeypatch.setitem(sa.FACTORS, "file", sa.Factor("file", ("brick_dimensions.source",)))
    with pytest.raises(InputError, match="'brick_dimensions.source' is 'astm_c216', not a number"):
        sa.scaled_config(load_config(), {"file": 2.0}, CELL)
    monkeypatch.setitem(sa.FACTORS, "grip", sa.Factor("grip", ("contact.friction",)))
    with pytest.raises(InputError, match=r"'grip' at scale 0: contact.friction = 0 is outside "
                                         r"the field's range \(Input should be greater than 0"):
        sa.scaled_config(load_config(), {"grip": 0.0}, CELL)


def test_brick_size_factor_scales_the_deviation_from_nominal():
    cfg = load_config()
    nominal = np.array([b.size for b in WALL.in_build_order()])

    def world(s):
        w = sample_world(WALL, cfg, np.random.default_rng(TrialSeeds.of(0, 0).world))
        return sa.scale_world(w, WALL, {"brick_size": s}).size

    one = world(1.0)
    assert np.abs(one - nominal).max() > 1e-4           # ASTM C216 FBS: σ 0.8–2.1 mm
    np.testing.assert_allclose(world(0.0), nominal, atol=1e-15)
    np.testing.assert_allclose(world(2.0) - nominal, 2 * (one - nominal), atol=1e-15)


# ---------------------------------------------------------------------- the study as a model
def test_the_unit_point_is_the_study_itself():
    # All scales 1 → the same trials as `drake-masonry tolerance` with --trials 4.
    cfg = load_config()
    model = sa.StudyModel(WALL, CELL, cfg, list(sa.FACTORS), trials=4)
    y = model(np.ones(len(sa.FACTORS)))
    runs = Simulator(WALL, CELL, cfg).run(trials=4, workers=1)
    for j, m in enumerate(model.modes):
        trials = runs[m]
        assert y[2 * j] == sum(t.status == "collision" for t in trials) / 4
        mae = [np.mean(list(t.scan_course_mae.values())) for t in trials if t.scan_course_mae]
        assert y[2 * j + 1] == pytest.approx(np.mean(mae), abs=1e-12)
    assert model.outputs == ["open-loop collision", "open-loop scan_mae",
                             "adaptive collision", "adaptive scan_mae"]


def test_tiny_study_is_deterministic_for_any_worker_count_and_idle_factors_get_zero():
    kw = dict(names=["pickup", "laser", "grasp_slip"], samples=2, trials_per_eval=3)
    one = sa.study_sensitivity(WALL, CELL, load_config(), workers=1, **kw)
    two = sa.study_sensitivity(WALL, CELL, load_config(), workers=2, **kw)
    assert len(one.X) == 2 * 4
    np.testing.assert_array_equal(one.Y, two.Y)
    assert format_table(one) == format_table(two)
    # open loop never measures: the laser's effect on its collisions is exactly nil; the
    # adaptive grasp at the measured pose cancels the pickup scatter (to the estimate's noise)
    laser, pickup = 1, 0
    assert one.indices["open-loop collision"]["mu_star"][laser] == 0.0
    mae = one.indices["adaptive scan_mae"]["mu_star"]
    assert mae[pickup] < 1e-6 < mae[2]                 # grasp slip moves the adaptive tops
    # the pickup scatter is what makes open-loop beds miss: it matters there
    assert one.indices["open-loop scan_mae"]["mu_star"][pickup] > 1e-5


# ---------------------------------------------------------------------------------- CLI
def test_cli_writes_the_ranked_table_figure_and_csv(tmp_path, capsys):
    fig, table = tmp_path / "s.png", tmp_path / "s.csv"
    rc = main(["tolerance", WALL_FILE, "--sensitivity", "--factors", "pickup,bed",
               "--samples", "2", "--trials-per-eval", "2", "--modes", "open-loop",
               "--workers", "1", "--figure", str(fig), "--csv", str(table)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "open-loop collision probability [%]" in out and "rank factor" in out
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(table.open()))
    assert [r["output"] for r in rows] == ["open-loop collision"] * 2 + ["open-loop scan_mae"] * 2
    assert {r["factor"] for r in rows} == {"pickup", "bed"}
    assert [r["rank"] for r in rows] == ["1", "2", "1", "2"]
    assert rows[2]["unit"] == "m" and float(rows[2]["mu_star"]) >= float(rows[3]["mu_star"])


@pytest.mark.parametrize("extra, message", [
    (["--method", "fast"], "invalid choice: 'fast'"),
    (["--method", "sobol", "--samples", "24"], "sobol needs a power of 2"),
    (["--factors", "pickup,warp"], "unknown factor 'warp'"),
    (["--factors", "pickup,pickup"], "a factor given twice"),
    (["--factors", "pickup"], "at least 2 factors, got 1"),
    (["--scale-range", "2,1"], "--scale-range: need 0 <= low < high, got 2,1"),
    (["--scale-range", "two"], "argument --scale-range: 'two' is not LO,HI"),
    (["--scale-range", "0,inf"], "LO and HI must be finite"),
    (["--trials", "5"], "--trials does not apply with --sensitivity"),
    (["--json", "x.json"], "--json does not apply with --sensitivity"),
    (["--figure", "s.txt"], "s.txt: cannot write a figure as '.txt' (one of .avif, .eps"),
    (["--samples", "0"], "'0' is not in"),
])
def test_cli_rejects_bad_sensitivity_options(extra, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = main(["tolerance", WALL_FILE,
               "--sensitivity", "--trials-per-eval", "1", "--samples", "2", *extra])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


def test_cli_rejects_sensitivity_options_without_the_flag(capsys):
    assert main(["tolerance", WALL_FILE, "--method", "morris"]) == 2
    assert "--method does not apply without --sensitivity" in capsys.readouterr().err


def test_report_of_a_toy_analysis_ranks_and_plots(tmp_path):
    res = sa.run_analysis(lambda X: X @ np.array([0.0, 1.0, 3.0]), ["a", "b", "c"], ["y"],
                          ["m"], "morris", samples=4, seed=1)
    lines = format_table(res).splitlines()
    rows = [ln.split() for ln in lines[lines.index("y [mm]") + 2:]]
    assert [r[1] for r in rows] == ["c", "b", "a"]
    assert [float(r[2]) for r in rows] == [6000.0, 2000.0, 0.0]   # mm per scale range
    write_csv(res, tmp_path / "t.csv")
    head, first = (tmp_path / "t.csv").read_text().splitlines()[:2]
    assert head == "output,unit,rank,factor,mu_star,mu_star_conf,sigma"
    assert first.startswith("y,m,1,c,6,") and float(first.split(",")[-1]) < 1e-12
    fig = plot_sensitivity(res, tmp_path / "t.png")
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["a", "b", "c"]


def test_an_output_that_is_nan_somewhere_is_left_out_and_said_so():
    def model(X):
        y = X[:, 0] + 2 * X[:, 1]
        return np.column_stack([y, np.where(X[:, 0] > 1.0, np.nan, y)])

    res = sa.run_analysis(model, ["a", "b"], ["whole", "partial"], ["-", "-"], "morris", 6, 0)
    assert list(res.indices) == ["whole"]
    np.testing.assert_allclose(res.indices["whole"]["mu_star"], [2.0, 4.0], atol=1e-12)
    assert "partial [%]\n  (not analysed: not finite at some evaluation point" in format_table(res)
