"""The report's flight test (Sec. VI.F) end to end, with issue 10's figures and Figs. 21-24.

Real processes (``minirotor demo report-flight``), ``--sensors report --wind 3,270,1``, over a
fixed list of consecutive seeds, every seed held to the same figures (benchmarks/hover.py runs
the same flight over seeds 1-8 and prints them).
"""
import pytest

from benchmarks.hover import failures, flight_figures
from gcs_tools.demo import report_flight

FIGURES = ("fig21_altitude.png", "fig22_speed.png", "fig23_orientation.png", "fig24_trajectory.png",
           "fig_attitude_truth.png")
SEEDS = (1, 2, 3, 4)


@pytest.mark.parametrize("seed", SEEDS)
def test_report_flight_test_hovers_within_the_figures(tmp_path, seed):
    # start 8 ft W / 60 ft N of the target at -142 deg, take off, fly there, hover 60 s at 30 ft, land
    s = report_flight(tmp_path, speedup=0, seed=seed, sensors="report", wind="3,270,1", log=lambda *_: None,
                      start_timeout_s=120.0)
    f = flight_figures(tmp_path, s)
    assert failures(f) == [], f          # own 95 % <= 1.0 m, own alt +-1.0 m, truth <= GPS + 1.0 m, +-1.5 m, 2 deg
    assert f["gps_p95_m"] > 0.5          # the 2008 receiver's error is there to be measured
    for name in FIGURES:
        assert (tmp_path / name).stat().st_size > 10_000
