"""The study command end to end on a short run, and --input on a log of the interfaces.md section 8 format."""
import json

import numpy as np
import pytest

from autopilot.study.cli import main
from autopilot.study.data import generate

NAMES = {"tilt_compass", "triad", "q_method", "quest", "quest_pseudo", "gyro_tilt_compass", "mekf"}


def test_study_writes_figures_table_json_and_estimates(tmp_path):
    out = tmp_path / "study"
    assert main(["estimators", "--out", str(out), "--duration", "8", "--rate", "50", "--seed", "2",
                 "--no-progress"]) == 0
    figs = sorted(p.name for p in out.glob("fig*.png"))
    assert len(figs) >= 10 and figs[0].startswith("fig01") and any(f.startswith("fig10") for f in figs)
    res = json.loads((out / "results.json").read_text())
    assert set(res["estimators"]) == NAMES and set(res["thrust_only"]) == NAMES
    for r in res["estimators"].values():
        assert {"roll_rms_deg", "pitch_rms_deg", "yaw_rms_deg", "roll_max_deg", "us_per_update"} <= set(r)
        assert r["valid_fraction"] == 1.0
    assert "| mekf |" in (out / "results.md").read_text()
    z = np.load(out / "estimates.npz")
    assert z["quat_mekf"].shape == (400, 4)


def test_study_input_log(tmp_path):
    log = generate(seed=7, duration_s=4.0, rate_hz=100.0, variant="thrust")
    keep = ("t_s", "gyro_b_rad_s", "accel_b_m_s2", "mag_b", "mag_i", "quat_true", "gps_t_s", "gps_vel_n_m_s")
    path = tmp_path / "log.npz"
    np.savez(path, **{k: log[k] for k in keep})
    out = tmp_path / "o"
    assert main(["estimators", "--input", str(path), "--out", str(out), "--no-progress", "--no-figures"]) == 0
    z = np.load(out / "estimates.npz")
    assert {f"quat_{n}" for n in NAMES} <= set(z.files)
    assert np.all(np.isfinite(z["quat_mekf"]))
    res = json.loads((out / "results.json").read_text())
    assert res["estimators"]["mekf"]["tilt_rms_deg"] < 5.0


def test_study_rejects_bad_options(tmp_path):
    with pytest.raises(SystemExit):
        main(["estimators", "--duration", "-1", "--out", str(tmp_path)])
    bad = tmp_path / "bad.npz"
    np.savez(bad, t_s=np.arange(3.0))
    with pytest.raises(SystemExit):
        main(["estimators", "--input", str(bad), "--out", str(tmp_path / "x")])


def test_study_input_with_only_the_required_arrays(tmp_path):
    """Issue 9 item 9: every optional array of interfaces.md section 8 is optional (no truth, no rates,
    no GPS): estimates, results and the figures that need no truth are written."""
    log = generate(seed=3, duration_s=3.0, rate_hz=50.0)
    path = tmp_path / "bare.npz"
    np.savez(path, **{k: log[k] for k in ("t_s", "gyro_b_rad_s", "accel_b_m_s2", "mag_b", "mag_i")})
    out = tmp_path / "o"
    assert main(["estimators", "--input", str(path), "--out", str(out), "--no-progress"]) == 0
    z = np.load(out / "estimates.npz")
    assert {f"quat_{n}" for n in NAMES} <= set(z.files) and np.all(np.isfinite(z["quat_triad"]))
    res = json.loads((out / "results.json").read_text())
    assert set(res["estimators"]) == NAMES and "roll_rms_deg" not in res["estimators"]["quest"]
    figs = {p.name for p in out.glob("fig*.png")}
    assert "fig02_measurements.png" in figs and "fig03_triad_estimates.png" in figs
    assert "fig01_truth.png" not in figs and "fig05_triad_errors.png" not in figs


def test_study_input_truth_without_rates(tmp_path):
    """quat_true given, rates_true not (the log that crashed figures.py): Fig. 1 without its rates panel."""
    log = generate(seed=4, duration_s=3.0, rate_hz=50.0)
    path = tmp_path / "truth.npz"
    np.savez(path, **{k: log[k] for k in ("t_s", "gyro_b_rad_s", "accel_b_m_s2", "mag_b", "mag_i", "quat_true")})
    out = tmp_path / "o"
    assert main(["estimators", "--input", str(path), "--out", str(out), "--no-progress"]) == 0
    figs = {p.name for p in out.glob("fig*.png")}
    assert {"fig01_truth.png", "fig05_triad_errors.png"} <= figs
    assert json.loads((out / "results.json").read_text())["estimators"]["quest"]["roll_rms_deg"] < 20.0


@pytest.mark.parametrize("change", [
    {"mag_i": np.zeros(3)}, {"t_s": np.zeros(150)}, {"gps_t_s": np.arange(3.0)},
    {"accel_b_m_s2": np.full((150, 3), np.inf)}, {"quat_true": np.zeros((10, 4))},
])
def test_study_input_bad_logs_refused_clearly(tmp_path, change):
    log = generate(seed=5, duration_s=3.0, rate_hz=50.0)
    arrays = {k: log[k] for k in ("t_s", "gyro_b_rad_s", "accel_b_m_s2", "mag_b", "mag_i")}
    arrays.update(change)
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(SystemExit) as e:
        main(["estimators", "--input", str(path), "--out", str(tmp_path / "o"), "--no-progress"])
    assert "bad.npz" in str(e.value)
