"""The autopilot's fast paths against a recorded flight of the autopilot as it was (tests/vehicle/reference_run.py).

The plant and the autopilot are deterministic given the seed and the
commands, so every byte the autopilot sends (servo commands, telemetry on
three links, events) must be the recorded one, second by second, and the
helicopter must end in the recorded state bit for bit.
"""
import json

from tests.vehicle.reference_run import DATA, run

REF = json.loads(DATA.read_text())


def test_same_flight_and_bytes_as_recorded():
    got = run()
    assert got["armed_s"] == REF["armed_s"]
    diverged = next((s for s, (a, b) in enumerate(zip(got["digests"], REF["digests"])) if a != b), None)
    assert diverged is None, f"the autopilot's output differs from the recording from second {diverged} on"
    assert len(got["digests"]) == len(REF["digests"])
    assert got["truth"] == REF["truth"]
    assert (got["mode"], got["pos_ne_m"], got["alt_m"]) == (REF["mode"], REF["pos_ne_m"], REF["alt_m"])
    assert REF["mode"] == "AUTO_LOITER" and REF["alt_m"] > 5.0       # the recording flew: took off, went on


def test_the_recording_is_not_trivially_met():
    """A different world (another seed) gives other bytes: the digests depend on what was flown."""
    import tests.vehicle.reference_run as rr
    seed = rr.SEED
    try:
        rr.SEED = seed + 1
        got = run(sim_s=12)
    finally:
        rr.SEED = seed
    assert got["digests"][-1] != REF["digests"][11]
