"""The validation layer: every hostile number of issue 9 refused with its code and a STATUSTEXT naming the field."""
from __future__ import annotations

import math

import pytest

from link.mavlink import mavlink as M
from autopilot.params import PARAMS
from autopilot.services import validate
from autopilot.services.params import ParamStore
from autopilot.services.router import GroundServices
from autopilot.services.vehicle_port import VehicleSnapshot

from conftest import FakeVehicle, Net

INF, NAN = math.inf, math.nan
HOME = VehicleSnapshot(home_lat_deg=34.72, home_lon_deg=-86.64, home_alt_amsl_m=190.0,
                       lat_deg=34.7201, lon_deg=-86.6401, alt_amsl_m=200.0)
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
LAT7, LON7 = 347201000, -866401000


@pytest.fixture
def world(tmp_path):
    """GroundServices over the real parameter table (the NAV_* limits), home known."""
    v = FakeVehicle()
    store = ParamStore(PARAMS, tmp_path / "params.json")
    gs = GroundServices(v, system_id=1, work_dir=tmp_path, params=store)
    net = Net(gs)
    c = net.client("gcs")
    net.tick(snapshot=HOME)
    c.inbox.clear()
    return net, c, v, store


def texts(c) -> str:
    return "".join(m.text for m in c.take("STATUSTEXT"))    # chunks of one text run on


def refused_int(c, v, command, p=(NAN, NAN, NAN, NAN), x=LAT7, y=LON7, z=10.0, frame=REL):
    v.calls.clear()
    c.command_int(command, frame, *p, x, y, z)
    ack = c.ack(command)
    return ack.result, texts(c), list(v.calls)


@pytest.mark.parametrize("p, x, y, z, field", [
    ((NAN, NAN, NAN, INF), LAT7, LON7, 10.0, "param4 (yaw)"),           # the one that killed the autopilot
    ((NAN, NAN, NAN, -INF), LAT7, LON7, 10.0, "param4 (yaw)"),
    ((NAN, NAN, NAN, 1e30), LAT7, LON7, 10.0, "param4 (yaw)"),
    ((NAN, NAN, NAN, NAN), LAT7, LON7, INF, "z (altitude)"),
    ((NAN, NAN, NAN, NAN), LAT7, LON7, -INF, "z (altitude)"),
    ((NAN, NAN, NAN, NAN), LAT7, LON7, 500.0, "z (altitude)"),          # above NAV_ALT_MAX (120 m)
    ((INF, NAN, NAN, NAN), LAT7, LON7, 10.0, "param1 (speed)"),
    ((50.0, NAN, NAN, NAN), LAT7, LON7, 10.0, "param1 (speed)"),        # above NAV_SPD_LIM
    ((NAN, NAN, NAN, NAN), 520000000, LON7, 10.0, "km from home"),     # 2000 km north
    ((NAN, NAN, NAN, NAN), 950000000, LON7, 10.0, "x (latitude)"),
])
def test_hostile_reposition_denied_with_field(world, p, x, y, z, field):
    net, c, v, _ = world
    result, text, calls = refused_int(c, v, M.MAV_CMD_DO_REPOSITION, p, x, y, z)
    assert result == M.MAV_RESULT_DENIED and field in text and "DO_REPOSITION" in text
    assert calls == []                                    # the vehicle never saw it


def test_reposition_in_limits_still_accepted(world):
    net, c, v, _ = world
    result, text, calls = refused_int(c, v, M.MAV_CMD_DO_REPOSITION, (2.0, 1.0, NAN, 90.0), z=10.0)
    assert result == M.MAV_RESULT_ACCEPTED and calls and calls[0][0] == "reposition"
    result, _, calls = refused_int(c, v, M.MAV_CMD_DO_REPOSITION, (NAN, NAN, NAN, NAN), 2**31 - 1, 2**31 - 1, NAN)
    assert result == M.MAV_RESULT_ACCEPTED and calls[0][1:3] == (34.7201, -86.6401)   # INT32_MAX: here


def test_takeoff_and_change_speed_infinite(world):
    net, c, v, _ = world
    for p7 in (INF, -INF, 190.0 + 121.0):
        v.calls.clear()
        c.command_long(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, p7)
        assert c.ack(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_DENIED and v.calls == []
        assert "NAV_TAKEOFF: z (altitude)" in texts(c)
    c.command_long(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, 200.0)
    assert c.ack(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_ACCEPTED and v.calls == [("takeoff", 200.0)]
    for speed in (INF, 100.0):
        v.calls.clear()
        c.command_long(M.MAV_CMD_DO_CHANGE_SPEED, 1, speed, -1)
        assert c.ack(M.MAV_CMD_DO_CHANGE_SPEED).result == M.MAV_RESULT_DENIED and v.calls == []
        assert "param2 (speed)" in texts(c)


def test_limits_follow_their_parameters(world):
    net, c, v, store = world
    result, _, _ = refused_int(c, v, M.MAV_CMD_DO_REPOSITION, z=200.0)
    assert result == M.MAV_RESULT_DENIED
    assert store.set("NAV_ALT_MAX", 300.0)[0].value == "ok"
    result, _, calls = refused_int(c, v, M.MAV_CMD_DO_REPOSITION, z=200.0)
    assert result == M.MAV_RESULT_ACCEPTED and calls[0][3] == pytest.approx(390.0)


def test_commands_with_inf_params_denied_not_failed(world):
    """int(inf) / round(inf) used to raise inside the handlers (FAILED); now each is DENIED naming the field."""
    net, c, v, _ = world
    for cmd, params, field in [
        (M.MAV_CMD_COMPONENT_ARM_DISARM, (INF,), "param1 (arm)"),
        (M.MAV_CMD_DO_SET_MODE, (1, INF), "param2 (custom mode)"),
        (M.MAV_CMD_PREFLIGHT_CALIBRATION, (INF,), "param1 (gyro)"),
        (M.MAV_CMD_PREFLIGHT_STORAGE, (INF, 0), "param1 (params)"),
        (M.MAV_CMD_SET_MESSAGE_INTERVAL, (30, INF), "param2 (interval us)"),
        (M.MAV_CMD_MISSION_START, (-INF,), "param1 (first item)"),
        (M.MAV_CMD_REQUEST_MESSAGE, (NAN,), "param1 (message id)"),
        (M.MAV_CMD_DO_SET_HOME, (0, 0, 0, 0, INF, -86.64, 190.0), "x (latitude)"),
    ]:
        v.calls.clear()
        c.command_long(cmd, *params)
        assert c.ack(cmd).result == M.MAV_RESULT_DENIED, cmd
        assert field in texts(c) and v.calls == []


def mission_item(seq, cmd, p, lat=34.7201, lon=-86.6401, alt=10.0, frame=REL):
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, *p, int(round(lat * 1e7)),
                                              int(round(lon * 1e7)), alt, 0)


@pytest.mark.parametrize("cmd, p, alt, lat, code", [
    (M.MAV_CMD_NAV_WAYPOINT, (0.0, 1.0, INF, NAN), 10.0, 34.7201, M.MAV_MISSION_INVALID_PARAM3),   # pass radius
    (M.MAV_CMD_NAV_WAYPOINT, (0.0, 1.0, -INF, NAN), 10.0, 34.7201, M.MAV_MISSION_INVALID_PARAM3),
    (M.MAV_CMD_NAV_LOITER_UNLIM, (NAN, NAN, INF, NAN), 10.0, 34.7201, M.MAV_MISSION_INVALID_PARAM3),
    (M.MAV_CMD_NAV_LOITER_TIME, (5.0, 0.0, INF, NAN), 10.0, 34.7201, M.MAV_MISSION_INVALID_PARAM3),
    (M.MAV_CMD_NAV_WAYPOINT, (INF, 1.0, 0.0, NAN), 10.0, 34.7201, M.MAV_MISSION_INVALID_PARAM1),
    (M.MAV_CMD_NAV_WAYPOINT, (0.0, 1.0, 0.0, NAN), INF, 34.7201, M.MAV_MISSION_INVALID_PARAM7),
    (M.MAV_CMD_NAV_WAYPOINT, (0.0, 1.0, 0.0, NAN), 500.0, 34.7201, M.MAV_MISSION_INVALID_PARAM7),
    (M.MAV_CMD_NAV_WAYPOINT, (0.0, 1.0, 0.0, NAN), 10.0, 52.0, M.MAV_MISSION_INVALID_PARAM5_X),    # 2000 km
    (M.MAV_CMD_DO_CHANGE_SPEED, (1.0, INF, -1.0, 0.0), NAN, 0.0, M.MAV_MISSION_INVALID_PARAM2),
])
def test_hostile_mission_items_refused_with_their_code(world, cmd, p, alt, lat, code):
    net, c, v, _ = world
    good = mission_item(0, M.MAV_CMD_NAV_WAYPOINT, (0.0, 1.0, 0.0, NAN))
    frame = M.MAV_FRAME_MISSION if cmd == M.MAV_CMD_DO_CHANGE_SPEED else REL
    before = net.gs.mission.items
    c.send(M.MAVLink_mission_count_message(1, 1, 2, 0))
    assert c.take("MISSION_REQUEST_INT")[0].seq == 0
    c.send(good)
    assert c.take("MISSION_REQUEST_INT")[0].seq == 1
    c.send(mission_item(1, cmd, p, lat=lat, alt=alt, frame=frame))
    ack = c.take("MISSION_ACK")
    assert [a.type for a in ack] == [code]
    assert "item 1" in texts(c) and net.gs.mission.items == before


def test_setpoints_and_sticks_dropped_with_a_text(world):
    net, c, v, _ = world
    mask_pos = 0b0000_1111_1111_1000           # position only
    c.send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask_pos,
                                                           INF, 0.0, -5.0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert v.inputs == [] and "position x/y" in texts(c)
    c.send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask_pos,
                                                           INF, 0.0, -5.0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert v.inputs == [] and texts(c) == ""     # one text per second, not per message
    mask_vel = 0b0000_1111_1100_0111
    c.send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask_vel,
                                                           INF, NAN, NAN, 1.0, 0.0, 0.0, 0, 0, 0, 0, 0))
    assert len(v.inputs) == 1 and v.inputs[0].velocity_m_s == (1.0, 0.0, 0.0)   # masked inf is never read
    c.send(M.MAVLink_set_position_target_global_int_message(0, 1, 1, REL, mask_pos, 520000000, LON7, 10.0,
                                                            0, 0, 0, 0, 0, 0, 0, 0))
    assert len(v.inputs) == 1
    c.send(M.MAVLink_manual_control_message(1, 1500, 0, 500, 0, 0))
    assert len(v.inputs) == 1
    c.send(M.MAVLink_manual_control_message(1, 0x7FFF, 0, 500, 0, 0))    # INT16_MAX: axis not sent
    assert len(v.inputs) == 2 and math.isnan(v.inputs[1].pitch)


def test_param_set_infinite_echoes_the_old_value(world):
    net, c, v, store = world
    old = store["NAV_ALT_MAX"]
    c.send(M.MAVLink_param_set_message(1, 1, b"NAV_ALT_MAX", INF, M.MAV_PARAM_TYPE_REAL32))
    pv = c.take("PARAM_VALUE")
    assert [p.param_value for p in pv] == [old] and store["NAV_ALT_MAX"] == old
    assert "NAV_ALT_MAX" in texts(c)


def test_every_handled_command_has_a_spec():
    """The layer is declarative: a new handler without a field table fails here."""
    from autopilot.services.commands import CommandService
    assert CommandService(port=None, system_id=1).supported <= set(validate.COMMANDS)
    from autopilot.services.mission_items import SUPPORTED_COMMANDS
    assert SUPPORTED_COMMANDS <= set(validate.MISSION_ITEMS)
    assert set(validate.limit_params()) <= {p.name for p in PARAMS}


def test_land_with_zero_position_accepted(world):
    """MAVProxy's `land` sends COMMAND_LONG NAV_LAND with param5-7 = 0: the vehicle lands where it is, so 0, 0 is
    not a target 9700 km away (a live run found this)."""
    net, c, v, _ = world
    v.calls.clear()
    c.command_long(M.MAV_CMD_NAV_LAND)
    assert c.ack(M.MAV_CMD_NAV_LAND).result == M.MAV_RESULT_ACCEPTED and v.calls == [("land",)]
    c.command_long(M.MAV_CMD_NAV_LAND, 0, 0, 0, INF)
    assert c.ack(M.MAV_CMD_NAV_LAND).result == M.MAV_RESULT_DENIED and "param4 (yaw)" in texts(c)


def test_attitude_targets_refused_with_a_text_not_dropped_silently(world):
    net, c, v, _ = world
    for q in ((1.0, 0.0, 0.0, 0.0), (NAN, INF, 0.0, 0.0)):
        c.send(M.MAVLink_set_attitude_target_message(0, 1, 1, 0, q, 0.0, 0.0, 0.0, 0.5))
    assert v.inputs == [] and v.calls == []
    assert "SET_ATTITUDE_TARGET: not supported" in texts(c)
    assert net.gs.misc.refused == 2
