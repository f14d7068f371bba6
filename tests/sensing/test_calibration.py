import math

import numpy as np
import pytest
import yaml

import drake_masonry.sensing.calibration as mut
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import load_yaml_model, model_to_yaml
from drake_masonry.spec.poses import PoseSpec


def test_zero_noise_recovery_exact():
    for spec in [mut.SyntheticSpec(),
                 mut.SyntheticSpec(X_TP=PoseSpec(xyz=[-0.02, 0.1, 0.05], rpy_deg=[20, 10, -35]),
                                   fov_x_deg=55.0, fov_y_deg=33.0,
                                   distances=[0.25, 0.4, 0.6], surface_z=0.45)]:
        X_WT, p_W = mut.synthetic_arrays(spec)
        dut = mut.calibrate(X_WT, p_W, n_bootstrap=10)
        assert dut.X_TP.IsNearlyEqualTo(spec.X_TP.to_rigid_transform(), 1e-9)
        err = mut.calibration_error(dut, spec)
        assert max(err) < 1e-9
        assert max(dut.line_rms) < 1e-9 and max(dut.centre_to_line) < 1e-9
        assert 1.0 <= dut.condition_number < 100.0
        assert dut.warnings == []


def test_noisy_recovery_reported_and_uncertainty_consistent():
    spec = mut.SyntheticSpec(probe_noise=0.0002, seed=3)
    assert spec.distances[-1] - spec.distances[0] >= 0.2
    errs = []
    for seed in range(20):
        s = spec.model_copy(update={"seed": seed})
        errs.append(mut.calibration_error(mut.calibrate(*mut.synthetic_arrays(s), n_bootstrap=0),
                                          s))
    e = np.sqrt(np.mean(np.square(errs), axis=0))
    print(f"\n0.2 mm probe noise, 4 poses over 220 mm: RMS centre error {e[0] * 1e3:.3f} mm, "
          f"axis {math.degrees(e[1]):.4f} deg, fov {math.degrees(e[3]):.4f} / "
          f"{math.degrees(e[4]):.4f} deg")
    # sub-mm and sub-0.2-degree at 0.2 mm noise (noise-driven, so nonzero)
    assert 1e-5 < e[0] < 2e-3 and 1e-5 < e[1] < math.radians(0.2)
    dut = mut.calibrate(*mut.synthetic_arrays(spec), n_bootstrap=300, seed=1)
    assert 0.15e-3 < dut.sigma_probe < 0.26e-3  # estimated from residuals
    centre_std = math.sqrt(np.trace(dut.cov_centre))
    assert 0.4 * e[0] < centre_std < 2.5 * e[0]
    assert 0.3 * e[1] < dut.axis_std < 3.0 * e[1]
    # bootstrap repeats exactly with the same seed
    again = mut.calibrate(*mut.synthetic_arrays(spec), n_bootstrap=300, seed=1)
    np.testing.assert_array_equal(again.cov_centre, dut.cov_centre)


def test_error_grows_with_noise():
    def rms(noise):
        out = []
        for seed in range(10):
            s = mut.SyntheticSpec(probe_noise=noise, seed=seed)
            out.append(mut.calibration_error(mut.calibrate(*mut.synthetic_arrays(s),
                                                           n_bootstrap=0), s).centre)
        return math.sqrt(np.mean(np.square(out)))
    e1, e10 = rms(0.0001), rms(0.001)
    assert 5.0 < e10 / e1 < 20.0  # linear in the noise


def test_yaml_round_trip(tmp_path):
    data = mut.synthetic_data(mut.SyntheticSpec())
    path = tmp_path / "cal.yaml"
    path.write_text(model_to_yaml(data))
    loaded = load_yaml_model(path, mut.CalibrationData)
    dut = mut.calibrate_data(loaded, n_bootstrap=0)
    assert dut.X_TP.IsNearlyEqualTo(mut.SyntheticSpec().X_TP.to_rigid_transform(), 1e-9)
    snip = dut.snippet()["tool"]["projector"]
    assert snip["fov_x_deg"] == pytest.approx(42.0, abs=1e-6)
    assert snip["X_TP"]["rpy_deg"] == pytest.approx([3.0, -2.0, 90.0], abs=1e-6)


def _data_dict():
    return mut.synthetic_data(mut.SyntheticSpec()).model_dump(mode="json")


def test_bad_yaml_named(tmp_path):
    path = tmp_path / "bad.yaml"
    d = _data_dict()
    d["poses"] = d["poses"][:2]
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(InputError, match="field 'poses'.*at least 3 projection poses, got 2"):
        load_yaml_model(path, mut.CalibrationData)
    d = _data_dict()
    del d["poses"][1]["corners_W"][3]
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(InputError, match="poses.1.corners_W.*expected 4 corners"):
        load_yaml_model(path, mut.CalibrationData)
    d = _data_dict()
    d["poses"][2]["corners_W"][1][0] = float("nan")
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(InputError, match="poses.2.corners_W.1.0.*finite"):
        load_yaml_model(path, mut.CalibrationData)


def test_bad_arrays_named():
    X_WT, p_W = mut.synthetic_arrays(mut.SyntheticSpec())
    with pytest.raises(InputError, match="at least 3 projection poses, got 2"):
        mut.calibrate(X_WT[:2], p_W[:2])
    with pytest.raises(InputError, match="4 corners per pose"):
        mut.calibrate(X_WT, p_W[:, :3])
    bad = p_W.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(InputError, match=r"poses.1.corners_W.2 \(bottom-right\): must be finite"):
        mut.calibrate(X_WT, bad)
    bad = p_W.copy()
    bad[3, 0, 2] += 0.012  # 3 mm off the best-fit plane
    with pytest.raises(InputError, match="poses.3.corners_W: corners not on one plane"):
        mut.calibrate(X_WT, bad)
    bad = p_W.copy()
    bad[0, 1] = bad[0, 0]
    bad[0, 2] = bad[0, 0] + 2 * (bad[0, 3] - bad[0, 0])
    with pytest.raises(InputError, match="poses.0.corners_W: corners are collinear"):
        mut.calibrate(X_WT, bad)
    with pytest.raises(InputError, match="not clockwise"):
        mut.calibrate(X_WT, p_W[:, ::-1])


def test_one_distance_error_and_alike_warnings():
    spec = mut.SyntheticSpec(distances=[0.4, 0.4, 0.4], tilts_deg=[[0, 0]] * 3,
                             offsets_xy=[[0, 0], [0.05, 0], [0, 0.05]])
    with pytest.raises(InputError, match="all poses project from one distance"):
        mut.calibrate(*mut.synthetic_arrays(spec))
    spec = mut.SyntheticSpec(distances=[0.40, 0.43, 0.46], tilts_deg=[[0, 0], [1, 0], [0, 1]])
    dut = mut.calibrate(*mut.synthetic_arrays(spec), n_bootstrap=0)
    assert len(dut.warnings) == 2
    assert "distances span only 60 mm" in dut.warnings[0]
    assert "axis changes by only 1.4 deg" in dut.warnings[1]
    assert dut.X_TP.IsNearlyEqualTo(spec.X_TP.to_rigid_transform(), 1e-9)  # still exact


def test_cli_on_shipped_example(tmp_path, capsys):
    from drake_masonry import PLANNING_DIR
    from drake_masonry.cli.main import main
    example = PLANNING_DIR / "calibration" / "example_calibration.yaml"
    out = tmp_path / "result.yaml"
    assert main(["calibrate", str(example), "--bootstrap", "50", "-o", str(out)]) == 0
    snippet = yaml.safe_load(out.read_text())["tool"]["projector"]
    X_TP = PoseSpec(**snippet["X_TP"]).to_rigid_transform()
    dp = np.linalg.norm(X_TP.translation() - mut.SyntheticSpec().X_TP.xyz)
    assert 1e-5 < dp < 2e-3  # the example has 0.2 mm probe noise
    assert "paste into the workcell YAML" in capsys.readouterr().out
    regenerated = tmp_path / "regen.yaml"
    assert main(["calibrate", "--make-synthetic", str(regenerated)]) == 0
    assert regenerated.read_text() == example.read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text("poses: []\n")
    assert main(["calibrate", str(bad), "-o", str(tmp_path / "r2.yaml")]) == 2
    assert not (tmp_path / "r2.yaml").exists()
