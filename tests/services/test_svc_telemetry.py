"""Streams (default rates, per link, SET_MESSAGE_INTERVAL / REQUEST_DATA_STREAM kept once set) and builders."""
from __future__ import annotations

import dataclasses
import math
from collections import Counter

import pytest
from scipy.spatial.transform import Rotation

from link.mavlink import mavlink as M, new_codec, parse_datagram
from link import units
from autopilot.services import telemetry as T
from autopilot.services.modes import Mode
from autopilot.services.vehicle_port import VehicleSnapshot

q = Rotation.from_euler("ZYX", [0.3, 0.1, -0.2]).as_quat()           # scalar-last, yaw-pitch-roll
SNAP = VehicleSnapshot(
    t_us=5_000_000, armed=True, custom_mode=int(Mode.AUTO_MISSION), landed_state=M.MAV_LANDED_STATE_IN_AIR,
    roll_rad=-0.2, pitch_rad=0.1, yaw_rad=-2.478, q_xyzw=tuple(q), rates_b_rad_s=(0.01, 0.02, 0.03),
    lat_deg=34.7251, lon_deg=-86.6453, alt_amsl_m=200.5, pos_ned_m=(1.0, 2.0, -9.0), vel_ned_m_s=(3.0, 4.0, -0.5),
    home_lat_deg=34.725, home_lon_deg=-86.645, home_alt_amsl_m=191.0, gps_fix_type=3, gps_satellites=12,
    gps_lat_deg=34.7251, gps_lon_deg=-86.6453, gps_alt_amsl_m=200.0, gps_eph_m=0.8, gps_epv_m=1.2,
    gps_vel_ned_m_s=(3.0, 4.0, -0.5), accel_b_m_s2=(0.1, -0.2, -9.80665), gyro_b_rad_s=(0.01, 0.0, -0.01),
    mag_b_gauss=(0.22, 0.01, 0.42), abs_pressure_hpa=990.0, temperature_c=21.5, battery_voltage_v=12.3,
    battery_current_a=8.0, battery_remaining_pct=80, prearm_ok=True, servo_us=(1500, 1400, 1100, 1520, 0, 1600, 0, 0),
    control_vars=(("phi_true", 0.01), ("opt_tail", 0.05), ("int_x", -0.3)), mission_state=3,
    sim_state=M.MAVLink_sim_state_message(*[0.0] * 21, 347251000, -866453000))


def count_over(gs, link_ids, seconds=10.0, dt_us=10_000, snap=SNAP):
    counts = {lid: Counter() for lid in link_ids}
    t = 0
    while t < seconds * 1e6:
        for o in gs.tick(t, snap):
            if o.link_id in counts:
                counts[o.link_id][o.msg.get_type()] += 1
        t += dt_us
    return counts


def test_default_rates(gs):
    gs.add_link("gcs")
    c = count_over(gs, ["gcs"], seconds=10.0)["gcs"]
    expect = {"HEARTBEAT": 10, "SYS_STATUS": 10, "ATTITUDE": 120, "ATTITUDE_QUATERNION": 120,
              "GLOBAL_POSITION_INT": 40, "LOCAL_POSITION_NED": 40, "GPS_RAW_INT": 20, "VFR_HUD": 40,
              "BATTERY_STATUS": 10, "EXTENDED_SYS_STATE": 10, "HOME_POSITION": 5, "MISSION_CURRENT": 10,
              "SERVO_OUTPUT_RAW": 40, "SCALED_IMU": 40, "SCALED_PRESSURE": 20, "NAMED_VALUE_FLOAT": 120,
              "SIM_STATE": 40, "CURRENT_MODE": 10, "AVAILABLE_MODES_MONITOR": 2}
    for name, n in expect.items():
        assert abs(c[name] - n) <= max(1, n // 50), (name, c[name], n)


def test_rates_per_link_and_kept(gs):
    gs.add_link("a")
    gs.add_link("b")
    gs.streams.set_interval("a", M.MAVLINK_MSG_ID_ATTITUDE, 20_000)          # 50 Hz on a only
    gs.streams.request_data_stream("a", M.MAV_DATA_STREAM_ALL, 2, True)      # MAVProxy's streamrate
    gs.streams.request_data_stream("b", M.MAV_DATA_STREAM_POSITION, 0, False)
    c = count_over(gs, ["a", "b"], seconds=4.0, dt_us=5_000)
    assert abs(c["a"]["ATTITUDE"] - 200) <= 2                                # explicit rate kept
    assert c["a"]["ATTITUDE_QUATERNION"] == 8 and c["a"]["GLOBAL_POSITION_INT"] == 8
    assert c["a"]["HEARTBEAT"] == 4                                           # never part of a data stream
    assert c["b"]["ATTITUDE"] == 48 and c["b"]["GLOBAL_POSITION_INT"] == 0 and c["b"]["LOCAL_POSITION_NED"] == 0
    gs.streams.set_interval("a", M.MAVLINK_MSG_ID_ATTITUDE, 0)                # 0 = back to the default
    assert gs.streams.interval_us("a", M.MAVLINK_MSG_ID_ATTITUDE) == 83333


def test_late_ticks_do_not_burst(gs):
    gs.add_link("x")
    c = count_over(gs, ["x"], seconds=10.0, dt_us=250_000)["x"]              # a 4 Hz caller
    assert c["ATTITUDE"] == 40 and c["HEARTBEAT"] == 10


def test_named_values_chosen(tmp_path, vehicle, defs):
    from autopilot.services.router import GroundServices
    gs = GroundServices(vehicle, named_values={"phi_true", "opt_tail"})
    gs.add_link("l")
    names = [o.msg.name for o in gs.tick(0, SNAP) if o.msg.get_type() == "NAMED_VALUE_FLOAT"]
    assert names == ["phi_true", "opt_tail"]


def test_builders_pack_and_carry_the_right_values():
    codec, rx = new_codec(1, 1), new_codec(255, 190)
    got = {}
    for msg_id, b in T.BUILDERS.items():
        m = b(SNAP)
        msgs, bad = parse_datagram(rx, m.pack(codec))
        assert bad == 0 and len(msgs) == 1
        got[msgs[0].get_type()] = msgs[0]
    hb = got["HEARTBEAT"]
    assert hb.type == M.MAV_TYPE_HELICOPTER and hb.autopilot == M.MAV_AUTOPILOT_GENERIC
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == 4 << 16 | 4 << 24
    ss = got["SYS_STATUS"]
    for bit in (M.MAV_SYS_STATUS_SENSOR_3D_GYRO, M.MAV_SYS_STATUS_SENSOR_3D_ACCEL, M.MAV_SYS_STATUS_SENSOR_3D_MAG,
                M.MAV_SYS_STATUS_SENSOR_GPS, M.MAV_SYS_STATUS_GEOFENCE, M.MAV_SYS_STATUS_PREARM_CHECK):
        assert ss.onboard_control_sensors_present & bit and ss.onboard_control_sensors_health & bit
    assert ss.voltage_battery == 12300
    assert (ss.errors_count1, ss.errors_count2) == (0, 0)
    ss2 = T.sys_status(dataclasses.replace(SNAP, sched_slips=3, sched_overruns=70000))
    assert (ss2.errors_count1, ss2.errors_count2) == (3, 65535)           # scheduler slips / overruns, saturating
    aq = got["ATTITUDE_QUATERNION"]
    assert [aq.q1, aq.q2, aq.q3, aq.q4] == pytest.approx(list(units.quat_to_mavlink(q)), abs=1e-6)
    # MAVLink's quaternion gives back ATTITUDE's Euler angles (scalar-first -> scalar-last conversion)
    r = Rotation.from_quat(units.quat_from_mavlink([aq.q1, aq.q2, aq.q3, aq.q4])).as_euler("ZYX")
    assert r == pytest.approx([0.3, 0.1, -0.2], abs=1e-6)
    gp = got["GLOBAL_POSITION_INT"]
    assert gp.lat == 347251000 and gp.relative_alt == 9500 and gp.vx == 300 and gp.vz == -50
    assert gp.hdg == pytest.approx(math.degrees(2 * math.pi - 2.478) * 100, abs=1)
    assert got["GPS_RAW_INT"].eph == 80 and got["GPS_RAW_INT"].vel == 500 and got["GPS_RAW_INT"].satellites_visible == 12
    assert got["VFR_HUD"].groundspeed == pytest.approx(5.0) and got["VFR_HUD"].climb == pytest.approx(0.5)
    assert got["EXTENDED_SYS_STATE"].landed_state == M.MAV_LANDED_STATE_IN_AIR
    assert got["HOME_POSITION"].altitude == 191000
    assert got["SERVO_OUTPUT_RAW"].servo6_raw == 1600
    si = got["SCALED_IMU"]
    assert (si.xacc, si.zacc, si.xgyro, si.xmag, si.temperature) == (10, -1000, 10, 220, 2150)
    assert got["SCALED_PRESSURE"].press_abs == pytest.approx(990.0)
    assert got["CURRENT_MODE"].standard_mode == M.MAV_STANDARD_MODE_MISSION
    assert got["SIM_STATE"].lat_int == 347251000
    assert T.home_position(VehicleSnapshot()) is None and T.sim_state(VehicleSnapshot()) is None


def test_sim_state_as_the_fast_codec_read_it_streams_as_the_message():
    from link.hil_codec import SimState
    fields = tuple(0.5 * i for i in range(21)) + (347251000, -866453000)
    lazy = SimState(fields)
    m = T.sim_state(dataclasses.replace(SNAP, sim_state=lazy))
    assert isinstance(m, M.MAVLink_sim_state_message) and m.to_dict() == lazy.message().to_dict()
    want = M.MAVLink_sim_state_message(*fields)
    assert m.pack(new_codec(1, 1)) == want.pack(new_codec(1, 1))


def test_defaults_snapshot_streams_without_errors(gs):
    gs.add_link("z")
    outs = gs.tick(0, VehicleSnapshot())
    types = {o.msg.get_type() for o in outs}
    assert "HOME_POSITION" not in types and "SIM_STATE" not in types and "HEARTBEAT" in types
    for o in outs:
        gs.encode(o)


def test_nvf_rate_follows_its_parameter(vehicle):
    from autopilot.params import ParamDef
    from autopilot.services.params import ParamStore
    from autopilot.services.router import GroundServices
    store = ParamStore((ParamDef("TLM_NVF_HZ", 4, 0, 12, "Hz", "rate", integer=True),))
    gs = GroundServices(vehicle, params=store)
    gs.add_link("l")
    assert gs.streams.interval_us("l", 251) == 250_000
    store.set("TLM_NVF_HZ", 2)
    assert gs.streams.interval_us("l", 251) == 500_000
    store.set("TLM_NVF_HZ", 0)
    assert gs.streams.interval_us("l", 251) == 0


def test_no_position_before_the_first_fix(gs):
    """Issue 9 item 7: a snapshot without a fix (the Vehicle's before its first GPS fix) sends no
    GLOBAL_POSITION_INT, LOCAL_POSITION_NED or HOME_POSITION, so no ground station draws the vehicle at 0, 0."""
    from autopilot.services.vehicle_edge import VehicleEdge
    v = VehicleEdge.in_work_dir(None)
    before = v.snapshot()
    assert before.home_lat_deg is None and math.isnan(before.lat_deg)
    gs.add_link("gcs")
    c = count_over(gs, ["gcs"], seconds=3.0, snap=before)["gcs"]
    assert c["GLOBAL_POSITION_INT"] == c["LOCAL_POSITION_NED"] == c["HOME_POSITION"] == 0
    assert c["ATTITUDE"] > 0 and c["GPS_RAW_INT"] > 0          # the rest streams; GPS_RAW_INT says "no fix"
    gps = [o.msg for o in gs.tick(10_000_000, before) if o.msg.get_type() == "GPS_RAW_INT"]
    assert all(m.fix_type < 2 for m in gps)
    after = Counter(o.msg.get_type() for t in range(10_010_000, 13_000_000, 10_000) for o in gs.tick(t, SNAP))
    assert after["GLOBAL_POSITION_INT"] > 0 and after["LOCAL_POSITION_NED"] > 0 and after["HOME_POSITION"] > 0


def test_the_next_deadline_beyond_the_attitude_streams(gs):
    gs.add_link("gcs")
    s = gs.streams
    assert s.next_due_us() == s.next_due_us(beyond_attitude=True) == -math.inf       # nothing sent yet
    gs.tick(0, SNAP)
    assert (s.next_due_us(), s.next_due_us(beyond_attitude=True)) == (83_333, 250_000)   # 12 Hz, then 4 Hz
    for t in (83_333, 166_666):                                                    # ATTITUDE* only
        assert {o.msg.get_type() for o in gs.tick(t, SNAP)} == {"ATTITUDE", "ATTITUDE_QUATERNION"}
        assert s.next_due_us(beyond_attitude=True) == 250_000
    s.set_interval("gcs", M.MAVLINK_MSG_ID_VFR_HUD, 50_000)                        # a faster stream moves it
    assert s.next_due_us(beyond_attitude=True) == -math.inf
    gs.tick(200_000, SNAP)
    assert s.next_due_us(beyond_attitude=True) == 250_000 and s.next_due_us() == 249_999


def test_an_attitude_only_tick_streams_the_same_bytes_and_keeps_the_full_snapshot(tmp_path, defs):
    # two services on the same ticks: one always given the whole snapshot, one only the attitude when
    # nothing else is due (VehicleEdge.tick_snapshot's rule); every frame the same, and the kept snapshot
    # is the last whole one
    from autopilot.services.params import ParamStore
    from autopilot.services.router import GroundServices
    from conftest import FakeVehicle
    full, light = (GroundServices(FakeVehicle(), system_id=1, work_dir=tmp_path / n,
                                  params=ParamStore.in_work_dir(tmp_path / n, defs)) for n in ("full", "light"))
    for g in (full, light):
        g.add_link("gcs")
    n_light, kept = 0, light.snapshot
    for k in range(180):                                                  # 3 s of 60 Hz ticks
        t = k * 16_667
        snap = dataclasses.replace(SNAP, t_us=t, roll_rad=0.001 * k,
                                   q_xyzw=(0.0, 0.0, math.sin(k / 99), math.cos(k / 99)))
        if t < light.streams.next_due_us():
            part, att = None, False
        elif t < light.streams.next_due_us(beyond_attitude=True):
            part, att, n_light = VehicleSnapshot(t_us=t, roll_rad=snap.roll_rad, pitch_rad=snap.pitch_rad,
                                                 yaw_rad=snap.yaw_rad, q_xyzw=snap.q_xyzw,
                                                 rates_b_rad_s=snap.rates_b_rad_s), True, n_light + 1
        else:
            part, att, kept = snap, False, snap
        a = [full.encode(o) for o in full.tick(t, snap if part is not None else None)]
        b = [light.encode(o) for o in light.tick(t, part, attitude_only=att)]
        assert a == b
        assert light.snapshot is kept                                     # never the attitude-only one
    assert n_light == 24                                                  # 8 of the 12 attitude ticks a second
