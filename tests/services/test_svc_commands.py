"""Commands: every one acknowledged to its sender, right result, right call on the vehicle; modes."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, strategies as st

from link.mavlink import mavlink as M
from autopilot.services import modes
from autopilot.services.commands import CAPABILITIES
from autopilot.services.modes import Mode
from autopilot.services.vehicle_port import Calibration, VehicleSnapshot

NAN = math.nan
A, D, U, F = M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_DENIED, M.MAV_RESULT_UNSUPPORTED, M.MAV_RESULT_FAILED
HOME = VehicleSnapshot(home_lat_deg=34.72, home_lon_deg=-86.64, home_alt_amsl_m=190.0,
                       lat_deg=34.7201, lon_deg=-86.6401, alt_amsl_m=200.0)


def run(gcs, vehicle, command, *params, expect=A):
    vehicle.calls.clear()
    gcs.command_long(command, *params)
    ack = gcs.ack(command)
    assert ack.result == expect, (command, ack.result)
    assert ack.target_system == 255 and ack.target_component == 190
    return vehicle.calls


def test_arm_disarm_force_and_reason(gcs, vehicle):
    assert run(gcs, vehicle, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [("arm", False)]
    assert run(gcs, vehicle, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196) == [("arm", True)]
    assert run(gcs, vehicle, M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == [("disarm", False)]
    vehicle.results["arm"] = (D, "arming denied: GPS no fix")
    run(gcs, vehicle, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, expect=D)
    assert gcs.take("STATUSTEXT")[0].text == "arming denied: GPS no fix"


def test_modes_by_do_set_mode_standard_mode_and_set_mode(gcs, vehicle):
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, base, 4, 4) == [("set_mode", int(Mode.AUTO_MISSION))]
    # PX4 senders (MAVSDK, QGC) leave params 4-7 NaN; pymavlink's set_mode_apm (MAVProxy) sends 0.0
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, base, 3, 0, NAN, NAN, NAN, NAN) == [("set_mode", int(Mode.POSCTL))]
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, base, 3, 0) == [("set_mode", int(Mode.AUTO_MISSION))]  # MAVProxy AUTO
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, base, 6, NAN) == [("set_mode", int(Mode.OFFBOARD))]
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, base, 6, 0) == [("set_mode", int(Mode.AUTO_RTL))]   # MAVProxy RTL
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, base, 9, 0) == [("set_mode", int(Mode.AUTO_LAND))]  # ArduCopter LAND
    run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, base, 9, 0, NAN, NAN, NAN, NAN, expect=D)   # PX4 main 9: none
    run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, base, 1, 0, expect=D)                  # ArduCopter ACRO: not mapped
    assert "ACRO" in gcs.take("STATUSTEXT")[-1].text
    run(gcs, vehicle, M.MAV_CMD_DO_SET_MODE, 0, 4, 4, expect=D)                     # no custom-mode flag
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_STANDARD_MODE, M.MAV_STANDARD_MODE_SAFE_RECOVERY) == \
        [("set_mode", int(Mode.AUTO_RTL))]
    run(gcs, vehicle, M.MAV_CMD_DO_SET_STANDARD_MODE, M.MAV_STANDARD_MODE_ORBIT, expect=D)
    gcs.send(M.MAVLink_set_mode_message(1, base, int(Mode.ALTCTL)))
    assert gcs.ack(M.MAVLINK_MSG_ID_SET_MODE).result == A and vehicle.mode == int(Mode.ALTCTL)


def test_takeoff_land_rtl_and_nan(net, gs, gcs, vehicle):
    run(gcs, vehicle, M.MAV_CMD_NAV_TAKEOFF, *[NAN] * 6, 215.0, expect=D)    # no home: AMSL or relative?
    assert run(gcs, vehicle, M.MAV_CMD_NAV_TAKEOFF, *[NAN] * 7) == [("takeoff", None)]
    assert run(gcs, vehicle, M.MAV_CMD_NAV_LAND, *[NAN] * 7) == [("land",)]
    assert run(gcs, vehicle, M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == [("rtl",)]
    gcs.command_int(M.MAV_CMD_NAV_TAKEOFF, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAN, NAN, NAN, NAN, 0, 0, 9.0)
    assert gcs.ack(M.MAV_CMD_NAV_TAKEOFF).result == D                                 # no home yet
    net.tick(snapshot=HOME)
    vehicle.calls.clear()
    gcs.command_int(M.MAV_CMD_NAV_TAKEOFF, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAN, NAN, NAN, NAN, 0, 0, 9.0)
    assert gcs.ack(M.MAV_CMD_NAV_TAKEOFF).result == A and vehicle.calls == [("takeoff", 199.0)]
    assert run(gcs, vehicle, M.MAV_CMD_NAV_TAKEOFF, *[NAN] * 6, 215.0) == [("takeoff", 215.0)]
    # COMMAND_LONG param7 below home (ArduPilot, MAVSDK's generic path: above home) is relative to home
    assert run(gcs, vehicle, M.MAV_CMD_NAV_TAKEOFF, *[NAN] * 6, 3.0) == [("takeoff", 193.0)]
    assert run(gcs, vehicle, M.MAV_CMD_NAV_TAKEOFF, *[NAN] * 6, 200.0) == [("takeoff", 200.0)]    # AMSL (PX4)
    run(gcs, vehicle, M.MAV_CMD_NAV_TAKEOFF, *[NAN] * 6, -4.0, expect=D)      # into the ground either way
    run(gcs, vehicle, M.MAV_CMD_NAV_TAKEOFF, *[NAN] * 6, 190.2, expect=D)     # 0.2 m above home: not a takeoff
    assert vehicle.calls == []
    # COMMAND_INT takes its frame as written: GLOBAL below home is refused, not reinterpreted
    gcs.command_int(M.MAV_CMD_NAV_TAKEOFF, M.MAV_FRAME_GLOBAL_INT, NAN, NAN, NAN, NAN, 0, 0, 10.0)
    assert gcs.ack(M.MAV_CMD_NAV_TAKEOFF).result == D and vehicle.calls == []


def test_mission_start_bounds(net, gs, gcs, vehicle):
    run(gcs, vehicle, M.MAV_CMD_MISSION_START, 0, 0, expect=D)                         # no mission
    from autopilot.services.mission_items import MissionItem
    gs.mission.replace(tuple(MissionItem(i, 16, 3, lat_deg=1, lon_deg=1, alt_m=5) for i in range(3)))
    assert run(gcs, vehicle, M.MAV_CMD_MISSION_START, 0, 0) == [("mission_start", 0, None)]
    assert run(gcs, vehicle, M.MAV_CMD_MISSION_START, NAN, NAN) == [("mission_start", 0, None)]
    assert run(gcs, vehicle, M.MAV_CMD_MISSION_START, 1, 2) == [("mission_start", 1, 2)]
    run(gcs, vehicle, M.MAV_CMD_MISSION_START, 5, 0, expect=D)
    calls = run(gcs, vehicle, M.MAV_CMD_DO_SET_MISSION_CURRENT, 2)
    assert gs.mission.current == 2 and gcs.take("MISSION_CURRENT")[0].seq == 2 and calls == []


def test_reposition_home_speed(net, gs, gcs, vehicle):
    net.tick(snapshot=HOME)
    gcs.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, -1.0, 1.0, 0.0, 90.0,
                    347251000, -866453000, 10.0)
    assert gcs.ack(M.MAV_CMD_DO_REPOSITION).result == A
    name, lat, lon, alt, yaw, speed, hold = vehicle.calls[-1]
    assert (name, alt, speed, hold) == ("reposition", 200.0, None, True)
    assert lat == pytest.approx(34.7251) and lon == pytest.approx(-86.6453) and yaw == pytest.approx(math.pi / 2)
    calls = run(gcs, vehicle, M.MAV_CMD_DO_REPOSITION, 3.0, 0, 0, NAN, NAN, NAN, NAN)
    assert calls == [("reposition", 34.7201, -86.6401, None, None, 3.0, False)]      # NaN: here, keep alt/yaw
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_HOME, 1) == [("set_home", None, None, None)]
    assert run(gcs, vehicle, M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 34.71875, -86.640625, 180.0) == \
        [("set_home", 34.71875, -86.640625, 180.0)]
    run(gcs, vehicle, M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 95.0, -86.0, 180.0, expect=D)
    run(gcs, vehicle, M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 34.0, -86.0, 180.0, expect=D)    # 96 km > NAV_DIST_MAX
    assert run(gcs, vehicle, M.MAV_CMD_DO_CHANGE_SPEED, 1, 4.5, -1) == [("change_speed", 4.5, True)]
    assert run(gcs, vehicle, M.MAV_CMD_DO_CHANGE_SPEED, 0, -2, -1) == [("change_speed", None, False)]   # default
    assert run(gcs, vehicle, M.MAV_CMD_DO_CHANGE_SPEED, 1, -1, -1) == []                  # -1: no change
    run(gcs, vehicle, M.MAV_CMD_DO_CHANGE_SPEED, 2, 1.0, expect=U)


def test_calibration_storage_reboot(gcs, vehicle):
    assert run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_CALIBRATION, 1) == [("calibrate", Calibration.GYRO)]
    assert run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 1) == [("calibrate", Calibration.MAG)]
    assert run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 1) == [("calibrate", Calibration.BARO)]
    assert run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 0, 2) == [("calibrate", Calibration.LEVEL)]
    run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 0, 0, 1, expect=U)            # radio
    vehicle.results["calibrate"] = (M.MAV_RESULT_IN_PROGRESS, "gyro calibration started")
    run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_CALIBRATION, 1, expect=M.MAV_RESULT_IN_PROGRESS)
    assert run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_STORAGE, 1, 1) == []
    assert run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == [("reboot", False)]
    assert run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 2) == [("reboot", True)]
    run(gcs, vehicle, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 3, expect=U)


def test_request_message_and_capabilities(net, gs, gcs, vehicle):
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    av = gcs.take("AUTOPILOT_VERSION")
    assert len(av) == 1 and av[0].capabilities == CAPABILITIES
    for bit in ("MAVLINK2", "MISSION_INT", "COMMAND_INT", "PARAM_ENCODE_BYTEWISE",
                "SET_POSITION_TARGET_GLOBAL_INT", "SET_POSITION_TARGET_LOCAL_NED"):
        assert av[0].capabilities & getattr(M, "MAV_PROTOCOL_CAPABILITY_" + bit)
    assert not av[0].capabilities & (M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | M.MAV_PROTOCOL_CAPABILITY_FTP)
    run(gcs, vehicle, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert len(gcs.take("AUTOPILOT_VERSION")) == 1
    # QGroundControl's connect sequence: each answered at once
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_PROTOCOL_VERSION)   # the project dialect's
    pv = gcs.take("PROTOCOL_VERSION")
    assert [(m.version, m.min_version, m.max_version) for m in pv] == [(200, 100, 200)]
    run(gcs, vehicle, M.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1)
    assert [(m.version, m.min_version, m.max_version) for m in gcs.take("PROTOCOL_VERSION")] == [(200, 100, 200)]
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    mi = gcs.take("MESSAGE_INTERVAL")
    assert len(mi) == 1 and mi[0].message_id == M.MAVLINK_MSG_ID_ATTITUDE and mi[0].interval_us > 0
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_MESSAGE_INTERVAL, NAN, expect=D)
    for msg_id in (397, 395, 280):            # COMPONENT_METADATA, _INFORMATION, GIMBAL_...
        run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, msg_id, expect=U)
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AVAILABLE_MODES, 0)
    am = gcs.take("AVAILABLE_MODES")
    assert [m.mode_index for m in am] == list(range(1, 10)) and am[5].mode_name == "Mission"
    assert am[5].custom_mode == 4 << 16 | 4 << 24 and am[0].number_modes == 9
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AVAILABLE_MODES, 3)
    assert [m.mode_name for m in gcs.take("AVAILABLE_MODES")] == ["Position"]
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AVAILABLE_MODES, 30, expect=F)
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION, expect=F)    # no home yet
    run(gcs, vehicle, M.MAV_CMD_GET_HOME_POSITION, expect=F)
    net.tick(snapshot=HOME)
    gcs.inbox.clear()
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
    hp = gcs.take("HOME_POSITION")
    assert len(hp) == 1 and hp[0].latitude == 347200000 and hp[0].altitude == 190000
    run(gcs, vehicle, M.MAV_CMD_GET_HOME_POSITION)
    assert len(gcs.take("HOME_POSITION")) == 1
    run(gcs, vehicle, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_CURRENT_MODE)
    assert len(gcs.take("CURRENT_MODE")) == 1


def test_message_interval_commands(gs, gcs, vehicle):
    run(gcs, vehicle, M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 20_000)
    assert gs.streams.interval_us("gcs", 30) == 20_000
    run(gcs, vehicle, M.MAV_CMD_GET_MESSAGE_INTERVAL, 30)
    assert gcs.take("MESSAGE_INTERVAL")[0].interval_us == 20_000
    run(gcs, vehicle, M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -1)
    run(gcs, vehicle, M.MAV_CMD_GET_MESSAGE_INTERVAL, 30)
    assert gcs.take("MESSAGE_INTERVAL")[0].interval_us == -1
    run(gcs, vehicle, M.MAV_CMD_SET_MESSAGE_INTERVAL, 12345, 1000, expect=U)


def test_every_command_is_acked_once_even_unknown_or_failing(gs, gcs, vehicle):
    vehicle.results["land"] = None          # a broken port: the ack says FAILED, nothing is dropped
    for cmd in sorted(gs.commands.supported) + [M.MAV_CMD_DO_SET_SERVO, M.MAV_CMD_NAV_SPLINE_WAYPOINT, 31000, 65000]:
        gcs.command_long(cmd, *[NAN] * 7)
        assert len([a for a in gcs.take("COMMAND_ACK") if a.command == cmd]) == 1, cmd
        gcs.command_int(cmd, M.MAV_FRAME_GLOBAL_INT, NAN, NAN, NAN, NAN, 2**31 - 1, 2**31 - 1, NAN)
        assert len([a for a in gcs.take("COMMAND_ACK") if a.command == cmd]) == 1, cmd
    gcs.command_long(M.MAV_CMD_DO_SET_SERVO, 1, 1500)
    assert gcs.ack(M.MAV_CMD_DO_SET_SERVO).result == U


def test_commands_for_other_systems_are_ignored(net, gcs, vehicle):
    gcs.send(M.MAVLink_command_long_message(7, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    gcs.send(M.MAVLink_command_long_message(1, 42, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    assert not gcs.take("COMMAND_ACK") and vehicle.calls == []
    assert net.gs.stats("gcs").not_for_us == 2


def test_replies_go_to_the_requesting_link_and_address(net, gs, vehicle):
    a = net.client("udp")
    net.client("tcp", system_id=200)          # a second link, which must hear nothing
    msg = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
    msg.pack(a.codec)                       # sets the sender's ids in the header
    out = gs.handle(msg, "udp", 0, addr=("127.0.0.1", 5555))
    assert [(o.link_id, o.addr, o.msg.get_type(), o.msg.target_system) for o in out] == \
        [("udp", ("127.0.0.1", 5555), "COMMAND_ACK", 255)]


@given(st.sampled_from(list(Mode)))
def test_mode_encode_decode_round_trip(m):
    main, sub = modes.split(int(m))
    assert modes.encode(main, sub) == int(m) and modes.decode(int(m)) is m
    assert modes.from_do_set_mode(M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub) == (m, False)
    assert modes.from_do_set_mode(M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, (NAN,) * 4)[0] is m
    assert modes.decode_any(int(m)) is m


@given(st.integers(0, 2**32 - 1))
def test_decode_never_raises(cm):
    m = modes.decode(cm)
    assert m is None or isinstance(m, Mode)


def test_arducopter_numbers():
    """SET_MODE custom_mode below 65536 is an ArduCopter number (issue 14's table)."""
    want = {0: Mode.STABILIZED, 2: Mode.ALTCTL, 3: Mode.AUTO_MISSION, 4: Mode.AUTO_LOITER, 5: Mode.POSCTL,
            6: Mode.AUTO_RTL, 9: Mode.AUTO_LAND, 16: Mode.POSCTL}
    assert {n: modes.decode_any(n) for n in want} == want
    assert modes.decode_any(1) is None and "ACRO" in modes.arducopter_name(1)
    assert all(modes.decode_any(n) is None for n in range(65536) if n not in want)


def test_set_mode_arducopter_and_unmapped_refused(gcs, vehicle):
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    gcs.send(M.MAVLink_set_mode_message(1, base, 2))
    assert gcs.ack(M.MAVLINK_MSG_ID_SET_MODE).result == A and vehicle.mode == int(Mode.ALTCTL)
    gcs.send(M.MAVLink_set_mode_message(1, base, 7))
    assert gcs.ack(M.MAVLINK_MSG_ID_SET_MODE).result == D and vehicle.mode == int(Mode.ALTCTL)
    assert "CIRCLE" in gcs.take("STATUSTEXT")[-1].text


def test_mode_table_values():
    assert int(Mode.STABILIZED) == 7 << 16 and int(Mode.ALTCTL) == 2 << 16 and int(Mode.POSCTL) == 3 << 16
    assert int(Mode.AUTO_TAKEOFF) == 4 << 16 | 2 << 24 and int(Mode.AUTO_LAND) == 4 << 16 | 6 << 24
    assert int(Mode.OFFBOARD) == 6 << 16 and modes.decode(4 << 16) is Mode.AUTO_LOITER
    cm = modes.current_mode_msg(int(Mode.AUTO_MISSION))
    assert cm.standard_mode == M.MAV_STANDARD_MODE_MISSION and cm.intended_custom_mode == int(Mode.AUTO_MISSION)
