"""FlightController: the Setpoint axes, spool-up, anti-windup, parameters, telemetry (pure, no plant)."""
import math
from dataclasses import dataclass

import pytest

from autopilot import params as P
from autopilot.control import (REPORT_SELECTED, ControlOutput, FlightController, Horizontal, Setpoint, Vertical,
                               Yaw, telemetry_selection)
from link import swashplate

DT_US = 83_333


@dataclass(frozen=True)
class Est:          # stand-in for autopilot.estimation.AttitudeEstimate (same field names)
    t_us: int = 0
    quat: tuple = (0.0, 0.0, 0.0, 1.0)
    euler_rad: tuple = (0.0, 0.0, 0.0)
    rates_b_rad_s: tuple = (0.0, 0.0, 0.0)
    gyro_bias_b_rad_s: tuple = (0.0, 0.0, 0.0)
    valid: bool = True


def level(psi=0.0, roll=None):
    return Est(euler_rad=(P.BY_NAME["ROLL_TRIM"].default if roll is None else roll, 0.0, psi))


def run(fc, n, sp, est=None, alt=10.0, t0=0, params=None):
    out = None
    for k in range(n):
        out = fc.run_12hz(t0 + (k + 1) * DT_US, est or level(), alt, sp, params)
    return out


def test_output_shape_and_telemetry_names():
    fc = FlightController(airborne=True)
    out = fc.run_12hz(DT_US, level(), 10.0, Setpoint.hover(0, 0, 10.0, 0.0))
    assert isinstance(out, ControlOutput) and len(out.swash) == 3 and out.spooled
    assert all(len(k) <= 10 for k in out.telemetry), [k for k in out.telemetry if len(k) > 10]
    assert all(isinstance(v, float) and math.isfinite(v) for v in out.telemetry.values())
    for k in REPORT_SELECTED:
        assert k in out.telemetry
    assert set(telemetry_selection(out.telemetry, 1)) == set(REPORT_SELECTED)
    assert telemetry_selection(out.telemetry, 0) == {}
    assert telemetry_selection(out.telemetry, 2) == out.telemetry


def test_hover_at_trim_gives_trim_outputs():
    d = P.defaults()
    fc = FlightController(airborne=True)
    out = fc.run_12hz(DT_US, level(), 10.0, Setpoint.hover(0, 0, 10.0, 0.0))
    u_col, u_lon, u_lat = swashplate.unmix(*out.swash)
    assert u_col == pytest.approx(d["COL_HOVER"], abs=1e-9)
    assert u_lat == pytest.approx(d["ATT_LAT_BIAS"], abs=1e-9)
    assert u_lon == pytest.approx(d["ATT_LON_BIAS"], abs=1e-9)
    assert out.tail == pytest.approx(d["TAIL_TRIM"])
    assert out.throttle == pytest.approx(d["THR_GOV"]) and not out.saturated


def test_position_target_ahead_pitches_nose_down():
    fc = FlightController(airborne=True)
    fc.run_4hz(0, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0), Setpoint.hover(5.0, 0.0, 10.0, 0.0))
    out = run(fc, 1, Setpoint.hover(5.0, 0.0, 10.0, 0.0))
    assert out.telemetry["theta_true"] < 0.0
    assert swashplate.unmix(*out.swash)[1] > P.defaults()["ATT_LON_BIAS"]      # forward cyclic
    # target to the east while facing east: also straight ahead
    fc = FlightController(airborne=True)
    sp = Setpoint.hover(0.0, 5.0, 10.0, math.pi / 2)
    fc.run_4hz(0, (0.0, 0.0, -10.0), None, sp)
    out = run(fc, 1, sp, est=level(math.pi / 2))
    assert out.telemetry["theta_true"] < 0.0 and abs(out.telemetry["r_y"]) < 1e-9


def test_below_target_more_collective_and_climb_rate_target_moves():
    fc = FlightController(airborne=True)
    out = run(fc, 1, Setpoint.hover(0, 0, 12.0, 0.0), alt=10.0)
    assert swashplate.unmix(*out.swash)[0] > P.defaults()["COL_HOVER"]
    fc = FlightController(airborne=True)
    sp = Setpoint.hover(0, 0, 30.0, 0.0, climb_rate_m_s=1.0)
    out = run(fc, 12, sp, alt=10.0)                     # one second
    assert out.telemetry["alt_ref"] == pytest.approx(11.0, abs=1e-4)
    fc = FlightController(airborne=True)
    out = run(fc, 24, Setpoint.altitude_hold(0.1, 0.0, 0.0, climb_rate_m_s=-0.5), alt=10.0)
    assert out.telemetry["alt_ref"] == pytest.approx(9.0, abs=1e-4)


def test_heading_rate_mode_turns_the_target():
    fc = FlightController(airborne=True)
    out = run(fc, 12, Setpoint.altitude_hold(0.1, 0.0, 0.2), est=level(1.0))
    assert out.telemetry["psi_ref"] == pytest.approx(1.0 + 0.2, abs=1e-4)
    assert out.tail > P.defaults()["TAIL_TRIM"]           # nose right


def test_heading_lock_across_180():
    fc = FlightController(airborne=True)
    out = run(fc, 1, Setpoint.hover(0, 0, 10.0, math.radians(179.0)), est=level(math.radians(-179.0)))
    assert out.telemetry["psi_err"] == pytest.approx(math.radians(-2.0))


def test_stabilized_collective_passes_through():
    fc = FlightController(airborne=True)
    out = run(fc, 1, Setpoint.stabilized(0.0, 0.0, 0.0, 0.33))
    assert swashplate.unmix(*out.swash)[0] == pytest.approx(0.33)


def test_spool_up_before_lift_off():
    d = P.defaults()
    fc = FlightController()
    sp = Setpoint.hover(0, 0, 9.144, 0.0, climb_rate_m_s=1.0)
    n = int(d["THR_SPOOL_S"] * 12)
    thr = []
    for k in range(n + 2):
        out = fc.run_12hz((k + 1) * DT_US, level(), 0.0, sp)
        thr.append(out.throttle)
        if k < n - 1:
            assert not out.spooled
            assert swashplate.unmix(*out.swash)[0] == pytest.approx(d["COL_GROUND"])
    assert all(b >= a for a, b in zip(thr, thr[1:]))
    assert thr[-1] == pytest.approx(d["THR_GOV"]) and out.spooled
    # disarmed: throttle 0 and the ramp restarts
    out = fc.run_12hz((n + 3) * DT_US, level(), 0.0, Setpoint(armed=False))
    assert out.throttle == 0.0 and not out.spooled


def test_saturation_stops_the_integrators():
    fc = FlightController({"ATT_TILT_MAX": 0.05}, airborne=True)
    sp = Setpoint.hover(30.0, 0.0, 10.0, 0.0)
    fc.run_4hz(0, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0), sp)
    out = run(fc, 1, sp)
    assert out.saturated
    i0 = fc.state.pos.int_lat
    for k in range(5):
        fc.run_4hz((k + 1) * 250_000, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0), sp)
        run(fc, 1, sp, t0=(k + 1) * 250_000)
    assert fc.state.pos.int_lat == i0


def test_parameter_change_takes_effect_next_run():
    fc = FlightController(airborne=True)
    sp = Setpoint.hover(0, 0, 10.0, 0.3)
    a = fc.run_12hz(DT_US, level(), 10.0, sp, {"HDG_KP": 0.1})
    b = fc.run_12hz(2 * DT_US, level(), 10.0, sp, {"HDG_KP": 0.2})
    assert b.telemetry["hdg_p"] == pytest.approx(2 * a.telemetry["hdg_p"])


def test_servo_calibration():
    fc = FlightController({"SERVO4_REV": 1, "SERVO4_TRIM": 0.05, "SERVO1_MAX": 0.1}, airborne=True)
    out = run(fc, 1, Setpoint.hover(0, 0, 10.0, 0.0))
    assert out.tail == pytest.approx(-P.defaults()["TAIL_TRIM"] + 0.05)
    assert out.swash[0] <= 0.1


def test_non_finite_estimate_holds_last_output():
    fc = FlightController(airborne=True)
    good = run(fc, 1, Setpoint.hover(0, 0, 10.0, 0.0))
    bad = fc.run_12hz(2 * DT_US, Est(euler_rad=(math.nan, 0.0, 0.0)), 10.0, Setpoint.hover(0, 0, 10.0, 0.0))
    assert bad.swash == good.swash and bad.telemetry["ctl_hold"] == 1.0


def test_setpoint_constructors():
    sp = Setpoint.hover(1, 2, 3, 0.5)
    assert (sp.horizontal, sp.vertical, sp.yaw) == (Horizontal.POSITION, Vertical.ALTITUDE, Yaw.HEADING)
    sp = Setpoint.altitude_hold(0.1, 0.2, 0.3, 0.4)
    assert (sp.horizontal, sp.vertical, sp.yaw) == (Horizontal.ATTITUDE, Vertical.CLIMB_RATE, Yaw.RATE)
    sp = Setpoint.stabilized(0.1, 0.2, 0.3, 0.4)
    assert sp.vertical == Vertical.COLLECTIVE and sp.collective == 0.4


def test_speed_limited_approach_tightens_mag():
    d = P.defaults()
    fc = FlightController(airborne=True)
    sp = Setpoint.hover(100.0, 0.0, 10.0, 0.0, speed_max_m_s=1.0)
    out = fc.run_4hz(0, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0), sp)
    assert math.hypot(out.d_lat, out.d_lon) == pytest.approx(1.0 * d["POS_KD"] / d["POS_KP"])
    out = FlightController(airborne=True).run_4hz(0, (0.0, 0.0, -10.0), None, Setpoint.hover(100.0, 0.0, 10.0, 0.0))
    assert math.hypot(out.d_lat, out.d_lon) == pytest.approx(d["NAV_SPEED_MAX"] * d["POS_KD"] / d["POS_KP"])
    sp = Setpoint.hover(100.0, 0.0, 10.0, 0.0, speed_max_m_s=math.inf)
    out = FlightController(airborne=True).run_4hz(0, (0.0, 0.0, -10.0), None, sp)
    assert math.hypot(out.d_lat, out.d_lon) == pytest.approx(d["POS_MAG_MAX"])


def test_attitude_mode_sticks_are_relative_to_the_roll_trim():
    fc = FlightController(airborne=True)
    out = run(fc, 1, Setpoint.altitude_hold(0.0, 0.0, 0.0))
    assert out.telemetry["phi_true"] == pytest.approx(P.defaults()["ROLL_TRIM"])
    out = run(fc, 1, Setpoint.stabilized(0.05, -0.02, 0.0, 0.2), t0=DT_US)
    assert out.telemetry["phi_true"] == pytest.approx(P.defaults()["ROLL_TRIM"] + 0.05)
    assert out.telemetry["theta_true"] == pytest.approx(-0.02)


def test_each_run_changes_only_its_own_state_fields():
    """run_4hz owns the position filter's fields, the flying run_12hz the attitude, altitude, heading and
    throttle ones: each keeps every field of the other's (the state is rebuilt field by field)."""
    from dataclasses import fields
    fc = FlightController(airborne=True)
    run(fc, 3, Setpoint.hover(5.0, -3.0, 12.0, 0.5))
    fc.run_4hz(4 * DT_US, (1.0, 2.0, -10.0), (0.5, -0.2, -0.1), Setpoint.hover(5.0, -3.0, 12.0, 0.5))
    owned_4hz = {"pos", "pos_out", "t4_us", "climb_meas_m_s"}
    names = {f.name for f in fields(fc.state)}
    for step, owned in ((lambda: fc.run_4hz(8 * DT_US, (1.5, 2.5, -10.5), (0.4, -0.3, -0.2),
                                            Setpoint.hover(6.0, -2.0, 13.0, 0.4)), owned_4hz),
                        (lambda: run(fc, 1, Setpoint.hover(6.0, -2.0, 13.0, 0.4), t0=9 * DT_US),
                         names - owned_4hz)):
        before = fc.state
        step()
        after = fc.state
        changed = {n for n in names if getattr(after, n) != getattr(before, n)}
        assert changed and changed <= owned, changed - owned
