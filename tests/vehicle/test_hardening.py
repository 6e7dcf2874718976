"""Defence in depth in the flight core (issue 9 items 2-5): hostile values that got past the services
cannot stop the 120 Hz path, pre-arm tells the truth, the calibrations do what they answer.

In-process: the real Vehicle flying the plant model (tests/vehicle/flight.py).
"""
import math

import pytest

from autopilot.control.controller import FlightController, Setpoint
from autopilot.control.heading import HeadingGains, HeadingState, heading_step
from autopilot.services import telemetry
from autopilot.services.params import ParamStore
from autopilot.vehicle_types import Calibration, FlightMode as Mode, Outcome
from tests.vehicle.flight import RATE, Flight

ACCEPTED, DENIED, FAILED = Outcome.ACCEPTED, Outcome.DENIED, Outcome.FAILED


def test_heading_lock_holds_its_output_on_an_infinite_target():
    g = HeadingGains()
    st, out = heading_step(HeadingState(), 0.3, 0.0, 0.0, g, 1 / 12)
    for bad in (math.inf, -math.inf, math.nan):
        st2, out2 = heading_step(st, bad, 0.0, 0.0, g, 1 / 12)     # math.remainder(inf, 2 pi) used to raise
        assert st2 == st and out2["opt_tail"] == out["opt_tail"] and out2["hdg_hold"] == 1.0


def test_controller_holds_its_last_output_on_a_non_finite_setpoint():
    class E:
        euler_rad, rates_b_rad_s = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    fc = FlightController(airborne=True)
    good = fc.run_12hz(0, E, 9.0, Setpoint.hover(0.0, 0.0, 9.0, 0.0))
    for sp in (Setpoint.hover(0.0, 0.0, 9.0, math.inf), Setpoint.hover(math.nan, 0.0, 9.0, 0.0),
               Setpoint.hover(0.0, 0.0, -math.inf, 0.0), Setpoint.stabilized(math.nan, 0.0, 0.0, 0.1)):
        assert fc.run_4hz(83_333, (0.0, 0.0, -9.0), (0.0, 0.0, 0.0), sp) == fc.state.pos_out
        out = fc.run_12hz(83_333, E, 9.0, sp)
        assert out.swash == good.swash and out.tail == good.tail and out.telemetry["ctl_hold"] == 1.0


@pytest.fixture(scope="module")
def hovering(tmp_path_factory):
    """One take-off for the in-flight tests below (each gets a copy of the vehicle's state by re-flying
    would cost 20 s apiece)."""
    f = Flight(tmp_path_factory.mktemp("hover"))
    f.take_off()
    return f


def test_infinite_values_are_refused_by_the_vehicle_too(hovering):
    v = hovering.v
    lat, lon, alt = v.origin
    mode, heading = v.guidance.mode, v.guidance.heading
    for args in ((lat, lon, alt + 10, math.inf, None, True), (lat, lon, math.inf, None, None, True),
                 (lat, lon, -math.inf, None, None, True), (lat, math.nan, alt, None, None, True),
                 (lat, lon, alt, None, math.inf, True)):
        result, reason = v.reposition(*args)
        assert result == DENIED and "non-finite" in reason
    assert v.takeoff(math.inf)[0] == DENIED
    assert v.change_speed(math.inf, True)[0] == DENIED
    assert v.set_home(math.inf, lon, alt)[0] == DENIED
    assert (v.guidance.mode, v.guidance.heading) == (mode, heading)     # nothing changed


def test_a_fault_in_the_mode_drops_to_a_hover_then_lands_if_it_repeats(tmp_path):
    f = Flight(tmp_path)
    f.take_off()
    v = f.v
    n0 = v.faults
    v.guidance.heading = math.inf             # the DO_REPOSITION yaw=+inf of the issue, past every check
    f.commands.clear()
    f.run(1.0)
    assert v.faults == n0 + 1
    assert v.guidance.mode == Mode.AUTO_LOITER and math.isfinite(v.guidance.heading)
    assert any("fault in AUTO_LOITER: non-finite setpoint; holding position" in t for t in f.texts())
    assert f.outputs_finite()
    assert telemetry.sys_status(f.edge.snapshot()).errors_count3 == v.faults       # SYS_STATUS reports it
    alt0 = v.alt_m
    f.run(3.0)
    assert abs(v.alt_m - alt0) < 1.0 and v.guidance.mode == Mode.AUTO_LOITER   # hovering in place
    v.guidance.hold_alt = math.nan            # again within 10 s: land
    f.run(1.0)
    assert v.guidance.mode == Mode.AUTO_LAND
    assert any("; landing" in t for t in f.texts())
    for _ in range(60):
        f.run(1.0)
        if not v.armed:
            break
    assert not v.armed and f.h.on_ground and f.outputs_finite()


def test_guidance_that_keeps_raising_falls_back_to_a_level_descent(tmp_path, monkeypatch):
    f = Flight(tmp_path)
    f.take_off()
    v = f.v

    def broken(*a, **k):
        raise ZeroDivisionError("a bug in a mode")
    monkeypatch.setattr(v.guidance, "update", broken)
    f.commands.clear()
    texts0 = len(v.texts)
    f.run(4.0)
    assert v.faults >= 4 * 12                 # every 12 Hz run, counted ...
    assert sum("fault in" in t for _, t in v.texts[texts0:]) <= 2 * 4 + 1   # ... a STATUSTEXT at most each second
    assert f.outputs_finite() and v.armed
    assert v.setpoint.climb_rate_m_s == -v.p["LAND_SPEED"] and v.setpoint.roll_rad == 0.0
    assert f.truth.euler_rad[0] ** 2 + f.truth.euler_rad[1] ** 2 < math.radians(15) ** 2


def test_an_exception_in_the_estimator_is_counted_and_the_outputs_stay(tmp_path, monkeypatch):
    f = Flight(tmp_path)
    f.take_off()

    class Broken:
        def update(self, *a):
            raise RuntimeError("estimator bug")
    f.v.att.estimator = Broken()
    f.commands.clear()
    f.run(1.0)
    assert f.v.faults >= RATE and f.outputs_finite()
    assert f.v.guidance.mode == Mode.AUTO_LAND            # the estimator-invalid failsafe
    assert "estimator flagged invalid samples" in f.v.prearm_failure()


def test_a_gps_fix_with_a_non_finite_position_is_dropped(tmp_path):
    f = Flight(tmp_path)
    f.run(6.0)
    g = f.v.gps
    bad = g.__class__(**{**{k: getattr(g, k) for k in g.__dataclass_fields__}, "lat_deg": math.inf,
                         "t_us": g.t_us + 1})
    f.v.on_gps(bad)
    assert f.v.gps is g and all(math.isfinite(c) for c in f.v.gps_ne)


def test_prearm_refuses_after_invalid_estimator_samples(tmp_path):
    f = Flight(tmp_path)
    f.run(6.0)
    assert f.v.prearm_failure() is None
    f.corrupt = True
    f.run(0.1)
    f.corrupt = False
    f.run(0.5)                                 # valid again, but only just
    result, reason = f.v.arm(False)
    assert result == DENIED and "estimator flagged invalid samples" in reason
    f.run(2.0)
    assert f.v.prearm_failure() is None


def test_prearm_refuses_without_a_fresh_gps_fix(tmp_path):
    f = Flight(tmp_path)
    f.run(6.0)
    f.gps = False
    f.run(f.v.p["FS_GPS_TO"] + 0.5)
    result, reason = f.v.arm(False)
    assert result == DENIED and reason == "arming denied: GPS lost"


def test_level_calibration_stores_a_persisted_trim_that_the_controller_flies(tmp_path):
    f = Flight(tmp_path)
    f.run(6.0)
    roll, pitch, _ = f.v.estimate.euler_rad
    result, reason = f.v.calibrate(Calibration.LEVEL)
    assert result == ACCEPTED
    assert f.v.p["AHRS_TRIM_X"] == pytest.approx(roll) and f.v.p["AHRS_TRIM_Y"] == pytest.approx(pitch)
    assert ParamStore.in_work_dir(tmp_path).values()["AHRS_TRIM_X"] == pytest.approx(roll, abs=1e-6)
    f.run(0.5)
    e, flown = f.v.estimate, f.v.flown_attitude()
    assert flown.euler_rad[0] == pytest.approx(e.euler_rad[0] - f.v.p["AHRS_TRIM_X"])
    assert flown.euler_rad[1] == pytest.approx(e.euler_rad[1] - f.v.p["AHRS_TRIM_Y"])
    assert f.edge.snapshot().roll_rad == flown.euler_rad[0]
    # a vehicle standing 15 deg off level is not calibrated level
    f.v.att.estimate = e._replace(euler_rad=(math.radians(15), 0.0, 0.0))
    result, reason = f.v.calibrate(Calibration.LEVEL)
    assert result == FAILED and "not standing level" in reason
    assert f.v.p["AHRS_TRIM_X"] == pytest.approx(roll)


def test_loop_rates_take_only_divisors_and_apply_at_once(tmp_path):
    f = Flight(tmp_path)
    f.run(1.0)
    assert f.v.params.set("CTL_ATT_HZ", 7)[1] is not None           # 7 does not divide 120
    assert f.v.params.set("CTL_POS_HZ", 9)[1] is not None
    runs = f.v.scheduler.stats["control"].runs
    assert f.v.params.set("CTL_ATT_HZ", 24)[1] is None
    f.run(1.0)
    assert f.v.scheduler.stats["control"].runs - runs == 24


def test_an_infinite_offboard_setpoint_in_offboard_drops_to_a_hover(tmp_path):
    from autopilot.vehicle_types import OffboardTarget
    f = Flight(tmp_path)
    f.take_off()
    v = f.v
    n, e = v.nav.position_ne()
    v.offboard(OffboardTarget(v.t_us, False, False, (n, e, -v.alt_m), 0.0))
    assert v.set_mode(Mode.OFFBOARD)[0] == ACCEPTED
    f.run(0.5)
    f.commands.clear()
    for _ in range(12):                       # a stream that went bad, past the services
        v.offboard(OffboardTarget(v.t_us, False, False, (math.inf, e, -math.inf), math.nan))
        f.run(1 / 12)
    assert v.guidance.mode == Mode.AUTO_LOITER          # hovering where it was; the stream is ignored there
    assert v.faults == 1 and f.outputs_finite()
    assert any("fault in OFFBOARD: non-finite setpoint" in t for t in f.texts())
