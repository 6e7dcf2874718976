"""Issue 6's scripted missions: real processes, driven as a ground station would drive them."""
import math

import pytest

from gcs_tools import MissionItem
from gcs_tools.errors import CommandRejected, MissionError
from gcs_tools.testing import sitl
from link.mavlink import mavlink

from .conftest import CRUISE_ALT_M, LOCKSTEP_S, hovering, point, truth_distance


def test_box_mission_with_hold_times_from_the_ground():
    corners = [(15.0, 0.0), (15.0, 15.0), (0.0, 15.0), (0.0, 0.0)]
    hold_s = 3.0
    with sitl(speedup=0, seed=12, lockstep_s=LOCKSTEP_S) as v:
        v.wait_armable(timeout_sim_s=60)
        items = [MissionItem.waypoint(*point(v, n, e), CRUISE_ALT_M, hold_s=hold_s) for n, e in corners]
        v.mission_upload(items)
        assert len(v.mission_download()) == 4
        v.arm()
        v.mission_start()                     # on the ground: takes off first, to the first item's altitude
        reached_at = {}
        for seq, (n, e) in enumerate(corners):
            v.wait_item_reached(seq, timeout_sim_s=90)
            reached_at[seq] = v.sim_time_s
            assert truth_distance(v, n, e) < 3.0, f"item {seq} reached away from its corner"
        for seq in range(1, 4):                # each hold is flown before the next leg starts
            assert reached_at[seq] - reached_at[seq - 1] >= hold_s
        assert v.mission_reached_all >= {0, 1, 2, 3}


def test_waypoint_moved_in_flight_by_reuploading(airborne):
    v = airborne
    far = [MissionItem.waypoint(*point(v, 0.0, 25.0), CRUISE_ALT_M, hold_s=60.0)]
    v.mission_upload(far)
    v.mission_start()
    v.wait_mode("AUTO.MISSION", timeout_sim_s=5)
    v.wait_until(lambda v: truth_distance(v, 0.0, 0.0) > 5.0, timeout_sim_s=30)
    moved = [MissionItem.waypoint(*point(v, 0.0, -20.0), CRUISE_ALT_M, hold_s=60.0)]
    v.mission_upload(moved)                   # "change desired way points in current flight"
    v.wait_until(lambda v: truth_distance(v, 0.0, -20.0) < 2.5, timeout_sim_s=90)
    assert v.mode == "AUTO.MISSION"


def _yaw_rise_time(v, step_deg):
    """Simulated seconds from 10 % to 63 % of a heading step, holding position.

    Timed by the ATTITUDE messages' own time_boot_ms, every one of them kept
    (``listen``), not by when the script saw them: at the SITL's speed a few
    wall milliseconds of a loaded machine are a tenth of a simulated second.
    """
    start = math.degrees(v.attitude.yaw_rad)
    lat, lon = point(v, 0.0, 0.0)

    def fraction(yaw_rad):
        return ((math.degrees(yaw_rad) - start + 180.0) % 360.0 - 180.0) / step_deg
    with v.listen("ATTITUDE") as tap:
        v.reposition(lat, lon, CRUISE_ALT_M, yaw_deg=start + step_deg)
        v.wait_until(lambda v: fraction(v.attitude.yaw_rad) >= 0.63, timeout_sim_s=20)
        msgs = v.drain(tap)
    t10 = next(m.time_boot_ms for m in msgs if fraction(m.yaw) >= 0.10)
    t63 = next(m.time_boot_ms for m in msgs if fraction(m.yaw) >= 0.63)
    return (t63 - t10) / 1000.0


def test_heading_gain_changed_in_flight_changes_the_response(airborne):
    v = airborne
    v.set_message_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 50.0)
    default_kp = v.param_get("HDG_KP")
    stiff = _yaw_rise_time(v, 30.0)
    v.wait_sim_s(8)
    v.param_set("HDG_KP", default_kp / 4.0)    # takes effect at the next 12 Hz run
    soft = _yaw_rise_time(v, -30.0)
    assert soft > 1.5 * stiff, (stiff, soft)


def test_estimator_switched_in_flight_without_a_jolt():
    # sensors without a hard-iron offset: the vector-matching estimators need a calibrated compass
    with hovering(seed=14, sensors="report") as v:
        _switch_estimators(v)


def _switch_estimators(v):
    # the gyro-aided estimators; the raw static solvers (0-3) are too noisy to fly on (report Sec. III)
    v.set_message_interval(mavlink.MAVLINK_MSG_ID_SIM_STATE, 30.0)
    for est_type, name in ((4, "QUEST_PSEUDO"), (6, "MEKF"), (5, "GYRO_TILT_COMPASS")):
        v.param_set("EST_TYPE", est_type)
        v.wait_until(lambda v: any(f"estimator {name}" in s.text for s in v.statustexts), timeout_sim_s=2)
        with v.listen("SIM_STATE") as tap:           # every true attitude of the next 5 s
            v.wait_sim_s(5.0)
            truth = v.drain(tap)
        assert len(truth) > 120                    # 30 Hz
        worst = max(math.degrees(max(abs(t.roll), abs(t.pitch))) for t in truth)
        assert worst < 20.0, f"after switching to {name}: {worst:.1f} deg tilt"
        assert truth_distance(v, 0.0, 0.0) < 4.0


def test_rtl_lands_at_home_and_disarms(airborne):
    v = airborne
    lat, lon = point(v, 20.0, -10.0)
    v.reposition(lat, lon, CRUISE_ALT_M)
    v.wait_until(lambda v: truth_distance(v, 20.0, -10.0) < 3.0, timeout_sim_s=60)
    v.rtl()
    v.wait_mode("AUTO.RTL", timeout_sim_s=5)
    v.wait_disarmed(timeout_sim_s=150)
    assert truth_distance(v, 0.0, 0.0) < 2.5
    v.wait_until(lambda v: v.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND, timeout_sim_s=3)


def test_invalid_missions_are_rejected_with_their_code():
    with sitl(speedup=0, seed=13, lockstep_s=LOCKSTEP_S) as v:
        v.wait_armable(timeout_sim_s=60)
        lat, lon = point(v, 10.0, 0.0)
        servo = MissionItem(mavlink.MAV_CMD_DO_SET_SERVO, mavlink.MAV_FRAME_MISSION, 1.0, 1500.0)
        with pytest.raises(MissionError) as e:
            v.mission_upload([MissionItem.waypoint(lat, lon, CRUISE_ALT_M), servo])
        assert e.value.result == "MAV_MISSION_UNSUPPORTED"
        with pytest.raises(MissionError) as e:
            v.mission_upload([MissionItem.waypoint(95.0, lon, CRUISE_ALT_M)])
        assert e.value.result == "MAV_MISSION_INVALID_PARAM5_X"
        assert v.mission_download() == []       # a rejected upload leaves the stored mission alone
        with pytest.raises(CommandRejected):
            v.mission_start()                   # nothing to fly
