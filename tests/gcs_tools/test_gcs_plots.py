"""Figures 21-24 and the hover summary from a synthetic tlog written with pymavlink."""
import json

import numpy as np
import pytest

from gcs_tools import plots
from gcs_tools.errors import FormatError
from link.units import FT_M

PNG = b"\x89PNG\r\n\x1a\n"


def test_read_tlog(synthetic_tlog):
    path, home, target = synthetic_tlog
    log = plots.read_tlog(path)
    assert log.home == home
    assert len(log.attitude) == 1200 and len(log.truth) == 1200 and len(log.position) == 400
    assert log.attitude.t_s[-1] == pytest.approx(99.917, abs=1e-3)
    assert log.desired("alt") is not None and log.desired("roll") is not None and log.desired("pitch") is None


def test_summary_numbers(synthetic_tlog):
    path, home, target = synthetic_tlog
    log = plots.read_tlog(path)
    s = plots.summarize(log, target=target, window=(10.0, 90.0))
    assert s["position_source"] == "truth"
    assert s["horizontal_error_p95_m"] == pytest.approx(2.0, abs=0.01)      # the truth circles at 2 m
    assert s["altitude_min_ft"] == pytest.approx(30 - 0.3 / FT_M, abs=0.05)
    assert s["altitude_max_ft"] == pytest.approx(30 + 0.3 / FT_M, abs=0.05)
    rms = s["attitude_rms_error_deg"]
    assert rms["roll"] == pytest.approx(0.5, abs=1e-3) and rms["pitch"] < 1e-4 and rms["yaw"] < 1e-4
    far = plots.summarize(log, target=home)                                   # home is ~60 ft away
    assert far["horizontal_error_p95_ft"] > 55


def test_figures_written(synthetic_tlog, tmp_path):
    path, home, target = synthetic_tlog
    log = plots.read_tlog(path)
    out = tmp_path / "figs"
    paths = plots.plot_flight(log, out, target=target, window=(10, 90))
    names = sorted(p.name for p in paths)
    assert names == ["fig21_altitude.png", "fig22_speed.png", "fig23_orientation.png", "fig24_trajectory.png",
                     "fig_attitude_truth.png"]
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 10_000
    j, t = plots.write_summary(plots.summarize(log, target=target), out)
    assert json.loads(j.read_text())["samples"] == 1200
    assert "95 % horizontal error" in t.read_text()


def test_bad_tlogs(tmp_path):
    with pytest.raises(FormatError, match="no such tlog"):
        plots.read_tlog(tmp_path / "nope.tlog")
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    with pytest.raises(FormatError, match="no vehicle HEARTBEAT"):
        plots.read_tlog(empty)


def test_without_truth_the_estimate_is_used(tmp_path, tlog_writer):
    write_synthetic_tlog = tlog_writer
    path = tmp_path / "est.tlog"
    home, target = write_synthetic_tlog(path, duration_s=20.0, truth=False)
    log = plots.read_tlog(path)
    assert len(log.truth) == 0
    s = plots.summarize(log, target=target)
    assert s["position_source"] == "estimate" and "attitude_rms_error_deg" not in s
    assert s["horizontal_error_p95_m"] == pytest.approx(2.0, abs=0.02)
    assert len(plots.plot_flight(log, tmp_path / "f", target=target)) == 5


def test_attitude_error_is_taken_at_shared_instants():
    # truth at 120 Hz dated like SIM_STATE (ms), the helicopter rocking at 2 Hz, a perfect estimate. Interpolated
    # between samples 1/4 s apart (the default SIM_STATE stream) the truth would read as degrees of estimator error.
    t = np.round(np.arange(0, 12000) / 120.0, 3)
    rock = np.radians(3.0) * np.sin(2 * np.pi * 2.0 * t)
    truth = np.column_stack([rock, -rock, 0.1 * rock + 1.0, np.full((len(t), 6), 0.0)])
    home = plots.Home(34.7, -86.6, 200.0)
    for est_every, truth_every in ((2, 4), (10, 30)):      # the demo's 60 / 30 Hz, the default streams' 12 / 4 Hz
        log = plots.FlightLog(plots.Series(t[::est_every], truth[::est_every, :3]),
                              plots.Series(t[:0], np.zeros((0, 8))),
                              plots.Series(t[::truth_every], truth[::truth_every]),
                              plots.Series(t[:0], np.zeros((0, 3))), home=home)
        s = plots.summarize(log, window=(10.0, 90.0))
        assert s["attitude_rms_error_max_deg"] < 1e-9, (est_every, truth_every, s["attitude_rms_error_deg"])
    log.attitude = plots.Series(log.attitude.t_s, log.attitude.v + [0.01, 0.02, -0.005])   # a biased estimate
    s = plots.summarize(log, window=(10.0, 90.0))
    assert s["attitude_rms_error_max_deg"] == pytest.approx(np.degrees(0.02)) == max(s["attitude_rms_error_deg"].values())
