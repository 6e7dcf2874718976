"""The report's flight test (Sec. VI.F) end to end, with issue 10's figures and Figs. 21-24.

Real processes (``minirotor demo report-flight``), ``--sensors report --wind 3,270,1``, over a
fixed list of consecutive seeds, every seed held to the same figures (benchmarks/hover.py runs
the same flight over seeds 1-8 and prints them).  Each seed is flown once; the tests read it.
"""
import pytest

from benchmarks.hover import LIMITS, failures, fly
from gcs_tools import tlog
from gcs_tools._common import GCS_SYSTEM_ID
from gcs_tools.linkstats import LinkCounter

FIGURES = ("fig21_altitude.png", "fig22_speed.png", "fig23_orientation.png", "fig24_trajectory.png",
           "fig_attitude_truth.png")
SEEDS = (1, 2, 3, 4)


@pytest.fixture(scope="module")
def flights(tmp_path_factory) -> dict:
    """seed -> (output folder, the issue-10 figures of its flight)."""
    out = {}
    for seed in SEEDS:
        d = tmp_path_factory.mktemp(f"report-flight-{seed}")
        out[seed] = (d, fly(d, seed)[1])
    return out


def test_every_seed_holds_position_and_altitude_and_draws_the_figures(flights):
    # own 95 % <= 1.0 m, own alt +-1.0 m, truth <= GPS + 1.0 m, true alt +-1.5 m, landed
    for seed, (d, f) in flights.items():
        assert [b for b in failures(f) if not b.startswith("attitude")] == [], (seed, f)
        assert f["gps_p95_m"] > 0.5, (seed, f)      # the 2008 receiver's error is there to be measured
        for name in FIGURES:
            assert (d / name).stat().st_size > 10_000


def test_attitude_estimate_rms_within_2_deg_on_every_seed(flights):
    # against the truth of the same samples (SIM_STATE 30 Hz, ATTITUDE 60 Hz; gcs_tools.plots.attitude_error)
    worst = {seed: f["att_rms_deg"] for seed, (_, f) in flights.items()}
    assert max(worst.values()) <= LIMITS["att_rms_deg"], worst


def test_the_paced_script_received_every_frame_the_vehicle_sent(flights):
    # at speedup 0 the script paces the simulator (gcs_tools.demo): unpaced, the 60 Hz ATTITUDE and
    # 30 Hz SIM_STATE overflowed the reader's socket under load and a NAV_LAND's COMMAND_ACK was lost
    for seed, (d, _) in flights.items():
        counter = LinkCounter()
        for m in tlog.messages(d / "report-flight.tlog"):    # pymavlink's messages, read faster (test_gcs_tlog)
            if m.get_srcSystem() != GCS_SYSTEM_ID:
                counter.feed((m.get_srcSystem(), m.get_srcComponent()), m.get_seq())
        assert counter.received > 30_000 and counter.lost == 0, (seed, counter.received, counter.lost)
