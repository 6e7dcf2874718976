"""The report's flight test in calm air, with issue 10's figures (docs/campaign200: the `report` sensors in
winds under 1.2 m/s fell into a growing +-25 deg oscillation in 19 of 21 runs with the old tuning).

The same flight as tests/missions/test_report_flight.py (``gcs_tools.demo.fly_report_flight``, the
figures of ``benchmarks/hover.py``), in calm air, plant and autopilot in this process
(link/inprocess.py, script lockstep: the same truth as over UDP) to keep the suite fast.  A fixed list of
consecutive seeds, every seed held to the same figures.  ``python benchmarks/hover.py --wind 0,0,0``
flies seeds 1-8 over real processes.
"""
import pytest

from benchmarks.hover import LIMITS, failures, flight_figures
from gcs_tools import plots
from gcs_tools.demo import ALT_FT, fly_report_flight
from gcs_tools.mission import Home
from link.inprocess import inprocess_sitl
from link.units import FT_M

SEEDS = (1, 2, 3)


def fly_calm(out, seed: int) -> dict:
    """One report flight in calm air; its issue-10 figures (benchmarks.hover.flight_figures)."""
    tlog = out / "report-flight.tlog"
    phases: dict = {}
    with inprocess_sitl(["--seed", str(seed), "--gcs-lockstep", "--sensors", "report", "--wind", "0,0,0"],
                        out / "vehicle", tlog=tlog, start_timeout_s=60.0) as v:
        v.lockstep(0.25)
        fly_report_flight(v, 60.0, log=lambda *_: None, phases=phases, control_telemetry=False)
        v.stop_recording()
    target = Home(phases["target"][0], phases["target"][1], phases["home"][2])
    s = plots.summarize(plots.read_tlog(tlog), target=target, window=tuple(phases["hover_window_s"]),
                        alt_desired_m=ALT_FT * FT_M)
    s.update(result="ok", phases=phases, tlog=tlog.name)
    return flight_figures(out, s)


@pytest.fixture(scope="module")
def flights(tmp_path_factory) -> dict:
    return {seed: fly_calm(tmp_path_factory.mktemp(f"calm-{seed}"), seed) for seed in SEEDS}


def test_calm_air_report_flight_holds_every_figure_on_every_seed(flights):
    # own 95 % <= 1.0 m, own alt +-1.0 m, truth <= GPS + 1.0 m, true alt +-1.5 m, attitude RMS <= 2 deg
    bad = {seed: failures(f) for seed, f in flights.items() if failures(f)}
    assert not bad, (bad, flights)
    assert max(f["att_rms_deg"] for f in flights.values()) <= LIMITS["att_rms_deg"]
