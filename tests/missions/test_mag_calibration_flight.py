"""Magnetometer hard-iron calibration in the hover: the helicopter spins itself (real processes, typical sensors)."""
import math

import numpy as np

from gcs_tools.testing import sitl
from link.mavlink import mavlink
from plant.params import SENSOR_PROFILES

from .conftest import CRUISE_ALT_M, LOCKSTEP_S

HARD_IRON = SENSOR_PROFILES["typical"].mag_hard_iron_gauss


def _hover_offset():
    """What a fit in the hover finds: the hard iron plus the motor current's field at the hover load."""
    from plant.model import Helicopter
    h = Helicopter()
    amps = h.trim["q_eng"] * h.trim["om"] / h.P.BUS_V
    return np.add(HARD_IRON, np.multiply(SENSOR_PROFILES["typical"].mag_motor_gauss_per_a, amps))


LOOK_S = 0.05          # the script looks at the vehicle every 50 ms of simulated time (paced: it runs that far)


def _herr_deg(v):
    a, t = v.attitude, v.truth
    if a is None or t is None:
        return None
    # ATTITUDE and the forwarded SIM_STATE are streamed at different instants: in the spin (30 deg/s)
    # bring the truth to the attitude's time with the yaw rate
    yaw_t = t.yaw_rad + a.yawspeed_rad_s * (a.t_s - t.t_s)
    return abs(math.degrees(math.remainder(a.yaw_rad - yaw_t, math.tau)))


def heading_error_deg(v, until, timeout_sim_s):
    """RMS and 95th percentile of |estimated - true heading| (deg) while turning steadily (20-40 deg/s, from 2 s on:
    the spin, not its start and end, where the time skew between ATTITUDE and SIM_STATE is not corrected by the
    rate) until ``until(v)`` is truthy; returns (rms, p95, until's value).  Not the max: one sample whose skew
    the rate does not correct (the spin rate changes; the script samples late on a loaded machine) sets it."""
    errs = []
    t0 = v.sim_time_s
    t_end = t0 + timeout_sim_s
    while v.sim_time_s < t_end:
        v.wait_sim_s(LOOK_S)
        e = _herr_deg(v)
        if e is not None and v.sim_time_s > t0 + 2.0 and 20.0 < math.degrees(v.attitude.yawspeed_rad_s) < 40.0:
            errs.append(e)
        got = until(v)
        if got:
            return float(np.sqrt(np.mean(np.square(errs)))), float(np.percentile(errs, 95)), got
    raise AssertionError(f"timed out after {timeout_sim_s} s; last texts {[s.text for s in v.statustexts[-5:]]}")


def calibrate_mag(v, timeout_sim_s=30.0):
    """PREFLIGHT_CALIBRATION param2 = 1, sent once (COMMAND_LONG); the ACK is IN_PROGRESS and completion a
    STATUSTEXT.  Returns (heading error RMS, 95th percentile over the calibration, the completion text)."""
    n_texts = len(v.statustexts)
    acks = []

    def answered(v):        # every COMMAND_ACK is kept: the lockstep's own ones come in between
        acks.extend(a for a in v.drain(tap) if a.command == mavlink.MAV_CMD_PREFLIGHT_CALIBRATION)
        return acks[0] if acks else None
    with v.listen("COMMAND_ACK") as tap:
        v.send(mavlink.MAVLink_command_long_message(v.target_system, v.target_component,
                                                    mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 1, 0, 0, 0, 0, 0))
        ack = v.wait_until(answered, timeout_sim_s=2)
    assert ack.result in (mavlink.MAV_RESULT_IN_PROGRESS, mavlink.MAV_RESULT_ACCEPTED), ack

    def finished(v):
        return next((s.text for s in v.statustexts[n_texts:] if s.text.startswith("mag calibration ")
                     and ("done" in s.text or "failed" in s.text)), None)
    return heading_error_deg(v, finished, timeout_sim_s)


def test_mag_calibration_in_the_hover_finds_the_hard_iron():
    with sitl(speedup=0, seed=21, sensors="typical", lockstep_s=LOCKSTEP_S) as v:
        v.wait_armable(timeout_sim_s=60)
        v.param_set("EST_MAG_CHECK", 0)       # fly the tilt/compass, which trusts the compass (no MEKF fallback)
        v.arm()
        v.takeoff(CRUISE_ALT_M)
        v.wait_altitude(CRUISE_ALT_M, tol_m=0.6, timeout_sim_s=60)
        v.wait_mode("AUTO.LOITER", timeout_sim_s=10)
        v.wait_sim_s(2.0)
        heading0 = v.truth.yaw_rad

        # the first spin: uncalibrated heading errors all the way round; the fit finds the hard iron
        rms_before, p95_before, done = calibrate_mag(v)
        assert "done" in done, done
        ofs = [v.param_get(n) for n in ("MAG_OFS_X", "MAG_OFS_Y", "MAG_OFS_Z")]
        err = np.subtract(ofs, _hover_offset())
        assert np.all(np.abs(err) < 0.01), (ofs, _hover_offset())

        # a second spin with the offsets applied: the heading error all the way round has dropped
        rms_after, p95_after, done2 = calibrate_mag(v)
        assert "done" in done2, done2
        v.wait_sim_s(3.0)
        hover_after = _herr_deg(v)
        print(f"\noffset {ofs} error {np.linalg.norm(err):.4f} G; heading error over a spin: before "
              f"{rms_before:.2f} deg RMS ({p95_before:.1f} 95 %), after {rms_after:.2f} RMS ({p95_after:.1f} 95 %); "
              f"hover after {hover_after:.2f} deg; {done}")
        # the fit removes the hard iron (and the motor field at the hover load); the 1-3 % soft iron of the
        # typical profile (plant/params.py) stays, about 1.5 deg RMS over a spin
        assert rms_before > 1.5 and rms_after < 2.0 and rms_after < 0.5 * rms_before, (rms_before, rms_after)
        # the unfitted soft iron (up to 3 % of the field, plant/params.py) times |B| / |B_h| (about 2.2 at
        # the field, inclination ~62 deg) is up to ~3.8 deg of heading at its worst azimuth, before noise
        assert p95_after < 5.0, p95_after
        assert hover_after < 4.0
        assert v.mode == "AUTO.LOITER"
        assert abs(math.remainder(v.truth.yaw_rad - heading0, math.tau)) < math.radians(10)   # back where it was

        # calibrated, the MEKF (full magnetic vector) can be flown: uncalibrated it is ~8 deg off in roll and pitch
        v.param_set("EST_TYPE", 6)
        v.wait_sim_s(4.0)
        d_roll, d_pitch, tilt = [], [], []
        t_end = v.sim_time_s + 6.0
        while v.sim_time_s < t_end:
            v.wait_sim_s(LOOK_S)
            a, t = v.attitude, v.truth
            d_roll.append(math.degrees(a.roll_rad - t.roll_rad))
            d_pitch.append(math.degrees(a.pitch_rad - t.pitch_rad))
            tilt.append(math.degrees(max(abs(t.roll_rad), abs(t.pitch_rad))))
        print(f"MEKF after calibration: mean roll error {np.mean(d_roll):+.2f}, pitch {np.mean(d_pitch):+.2f} deg, "
              f"true tilt max {max(tilt):.1f} deg")
        assert abs(np.mean(d_roll)) < 2.5 and abs(np.mean(d_pitch)) < 2.5
        assert max(tilt) < 20.0
