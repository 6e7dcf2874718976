"""The Vehicle API against a fake vehicle on 127.0.0.1 (see gcs_fake_vehicle.py)."""
import math
import re
import socket
import time

import pytest

from gcs_fake_vehicle import HOME, FakeVehicle
from gcs_tools.errors import CommandRejected, MissionError, ModeError, NoVehicle, ParamError, Timeout
from gcs_tools.mission import MissionItem
from gcs_tools.vehicle import Vehicle
from link.mavlink import mavlink, mavutil


def sent(fake, mtype):
    return [m for m in list(fake.received) if m.get_type() == mtype]


def test_connect_udpout_identity_and_telemetry(vehicle, fake):
    assert vehicle.target_system == fake.sysid
    assert vehicle.mode == "POSCTL" and vehicle.armed is False
    vehicle.wait_until(lambda v: v.truth is not None and v.position is not None and "alt_des" in v.named_values
                       and v.attitude.q_xyzw is not None and v.home is not None, timeout_sim_s=5)
    a = vehicle.attitude
    assert a.yaw_rad == pytest.approx(math.radians(-142), abs=1e-6)
    x, y, z, w = a.q_xyzw                                  # scalar-last inside (interfaces.md 5)
    assert w == pytest.approx(math.cos(a.yaw_rad / 2), abs=1e-6) and z == pytest.approx(math.sin(a.yaw_rad / 2), abs=1e-6)
    assert vehicle.truth.lat_deg == pytest.approx(HOME[0], abs=1e-7)
    assert vehicle.home.alt_m == pytest.approx(HOME[2])
    assert vehicle.altitude_rel_m == pytest.approx(0.0)
    assert vehicle.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
    # the ground station heartbeats: a GCS-type HEARTBEAT from system 255
    hb = sent(fake, "HEARTBEAT")[0]
    assert hb.type == mavlink.MAV_TYPE_GCS and hb.get_srcSystem() == 255
    assert hb.get_msgbuf()[0] == 0xFD                       # MAVLink 2 from the first packet


def test_connect_udpin_listens_where_the_vehicle_sends():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    v = Vehicle.open(f"udpin:127.0.0.1:{port}")
    try:
        with FakeVehicle(send_to=("127.0.0.1", port)) as fake:
            v.wait_connected(5.0)
            assert v.param_get("EST_TYPE") == 3.0             # replies reach the fake's address
            assert fake.peer == ("127.0.0.1", port)
    finally:
        v.close()


def test_every_frame_of_one_datagram_is_taken(tmp_path):
    """The reader parses whole datagrams: several frames, bad bytes and an unknown id in one."""
    from link.mavlink import new_codec
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    c = new_codec(7, 1)
    hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0,
                                           mavlink.MAV_STATE_STANDBY, 3).pack(c)
    unknown = bytearray(mavlink.MAVLink_system_time_message(0, 0).pack(c))
    unknown[7:10] = (60000).to_bytes(3, "little")                  # a message id the dialect lacks
    frames = [hb, b"\x01\x02junk", bytes(unknown),
              mavlink.MAVLink_attitude_message(1500, 0.0, 0.0, 0.5, 0, 0, 0).pack(c),
              mavlink.MAVLink_named_value_float_message(1500, b"alt_des", 9.0).pack(c),
              mavlink.MAVLink_statustext_message(4, b"one datagram", 0, 0).pack(c)]
    v = Vehicle.open(f"udpin:127.0.0.1:{port}", tlog=tmp_path / "x.tlog")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
        peer.bind(("127.0.0.1", 0))
        peer.settimeout(3.0)
        try:
            peer.sendto(b"".join(frames), ("127.0.0.1", port))
            v.wait_connected(5.0)
            v.wait_until(lambda v: v.last_statustext == "one datagram", 5)
            assert v.target_system == 7 and v.sim_time_s == 1.5
            assert v.attitude.yaw_rad == pytest.approx(0.5) and v.named_values["alt_des"].value == 9.0
            assert (v.link_stats.received, v.link_stats.lost) == (5, 0)       # the unknown frame counts too
            back = new_codec(1, 1).parse_buffer(peer.recvfrom(65536)[0])      # udpin answers the sender
            assert back and back[0].get_type() == "HEARTBEAT" and back[0].get_srcSystem() == 255
        finally:
            v.close()
    mlog = mavutil.mavlink_connection(str(tmp_path / "x.tlog"))
    got = []
    while (m := mlog.recv_match()) is not None:
        if m.get_srcSystem() == 7:
            got.append(m.get_type())
    mlog.close()
    assert got == ["HEARTBEAT", "ATTITUDE", "NAMED_VALUE_FLOAT", "STATUSTEXT"]


def test_no_vehicle_is_a_clear_error():
    with FakeVehicle(silent=True) as fake:
        t0 = time.monotonic()
        with pytest.raises(NoVehicle, match="no HEARTBEAT .* within 0.3 s"):
            Vehicle.connect(fake.url, timeout_s=0.3)
        assert time.monotonic() - t0 < 2.0
    with pytest.raises(NoVehicle, match="cannot open"):
        Vehicle.connect("tcp:127.0.0.1:1", timeout_s=0.3)


def test_wait_until_counts_simulated_time(vehicle, fake):
    vehicle.wait_until(lambda v: v.sim_time_s is not None, 1.0)
    t0, s0 = time.monotonic(), vehicle.sim_time_s
    with pytest.raises(Timeout, match=r"never after \d+\.\d s simulated") as err:
        vehicle.wait_until(lambda v: False, timeout_sim_s=2.0, what="never")
    wall = time.monotonic() - t0
    # the simulated limit ended it (on a busy machine the wait may wake a little after it)
    assert float(re.search(r"after (\d+\.\d) s simulated", str(err.value)).group(1)) >= 2.0
    assert vehicle.sim_time_s - s0 >= 2.0
    assert wall < 2.0                      # 2 s simulated at 10x is 0.2 s of wall time
    s1 = vehicle.wait_sim_s(3.0)
    assert s1 - s0 >= 5.0


def test_wait_until_has_a_wall_bound():
    with FakeVehicle(speedup=0.01) as fake, Vehicle.connect(fake.url, timeout_s=5) as v:
        t0 = time.monotonic()
        with pytest.raises(Timeout, match="wall"):
            v.wait_until(lambda v: False, timeout_sim_s=100.0, timeout_wall_s=0.3)
        assert time.monotonic() - t0 < 1.0
        assert v.wait_until(lambda v: False, 100.0, 0.05, raise_on_timeout=False) is False


def test_wait_armable_follows_the_prearm_bit_and_arm_denied_names_result():
    with FakeVehicle(speedup=10.0, prearm_after_s=3.0) as fake, Vehicle.connect(fake.url, timeout_s=5) as v:
        assert v.prearm_ok is False or v.prearm_ok is None
        with pytest.raises(CommandRejected) as e:
            v.arm()
        assert e.value.result == "MAV_RESULT_DENIED"
        assert "Preflight Fail" in str(e.value)
        v.wait_armable(timeout_sim_s=10)
        assert v.sim_time_s >= 3.0
        v.arm()
        assert v.armed


def test_params_list_rereads_missing_indexes(vehicle, fake):
    fake.skip_list_indexes = {2, 7}
    params = vehicle.param_list(timeout_s=5.0, quiet_s=0.2)
    assert list(params) == list(fake.params)
    assert params["ATC_YAW_P"] == 1.5
    reads = [m.param_index for m in sent(fake, "PARAM_REQUEST_READ")]
    assert sorted(set(reads)) == [2, 7]


def test_param_set_verifies_echo_and_names_refusal(vehicle, fake):
    assert vehicle.param_set("ATC_RLL_P", 0.3) == pytest.approx(0.3)
    assert fake.params["ATC_RLL_P"][0] == pytest.approx(0.3)
    m = sent(fake, "PARAM_SET")[-1]
    assert m.param_type == mavlink.MAV_PARAM_TYPE_REAL32
    with pytest.raises(ParamError) as e:
        vehicle.param_set("ATC_RLL_P", 99.0)
    assert "kept 0.3" in str(e.value) and "out of range" in e.value.statustext
    assert vehicle.param_get("ATC_RLL_P") == pytest.approx(0.3)


def test_param_set_retries_a_lost_request(vehicle, fake):
    fake.drop_in["PARAM_SET"] = 1
    assert vehicle.param_set("EST_TYPE", 2, timeout_s=0.2) == 2.0
    assert len(sent(fake, "PARAM_SET")) == 2


def test_param_get_unknown_and_bad_names(vehicle, fake):
    t0 = time.monotonic()
    with pytest.raises(ParamError, match="unknown parameter NOPE"):
        vehicle.param_get("NOPE", timeout_s=0.1, retries=2)
    assert time.monotonic() - t0 < 1.0
    n = len(fake.received)
    with pytest.raises(ParamError, match="1 to 16 characters"):
        vehicle.param_set("A_NAME_OF_17_CHRS", 1)
    assert len(fake.received) == n or all(m.get_type() == "HEARTBEAT" for m in fake.received[n:])


def test_mission_round_trip_and_clear(vehicle, fake):
    items = [MissionItem.takeoff(9.144),
             MissionItem.waypoint(34.7105353, -86.7504738, 9.144, hold_s=60, yaw_deg=-142),
             MissionItem.change_speed(2.0), MissionItem.land()]
    vehicle.mission_upload(items)
    assert len(fake.mission) == 4
    back = vehicle.mission_download()
    assert all(a.same_as(b) for a, b in zip(items, back)) and len(back) == 4
    assert math.isnan(back[0].x)
    vehicle.mission_clear()
    assert fake.mission == [] and vehicle.mission_download() == []
    vehicle.mission_upload(items[:1])
    vehicle.mission_upload([])                 # count 0 clears too
    assert fake.mission == []


def test_mission_rejections_name_the_result(vehicle, fake):
    with pytest.raises(MissionError) as e:
        vehicle.mission_upload([MissionItem.takeoff(5), MissionItem(command=mavlink.MAV_CMD_DO_SET_SERVO)])
    assert e.value.result == "MAV_MISSION_UNSUPPORTED" and "not supported" in e.value.statustext
    with pytest.raises(MissionError) as e:
        vehicle.mission_upload([MissionItem.waypoint(95.0, 0.0, 10.0)])
    assert e.value.result == "MAV_MISSION_INVALID_PARAM5_X"
    assert "MAV_MISSION_INVALID_PARAM5_X" in str(e.value)
    with pytest.raises(MissionError, match="MAV_MISSION_UNSUPPORTED_FRAME"):
        vehicle.mission_upload([MissionItem(command=16, frame=mavlink.MAV_FRAME_LOCAL_NED)])
    with pytest.raises(MissionError, match="MAV_MISSION_UNSUPPORTED"):
        vehicle.mission_upload([MissionItem.waypoint(34.7, -86.7, 5)], mission_type=mavlink.MAV_MISSION_TYPE_FENCE)


def test_mission_upload_resends_a_lost_count(vehicle, fake):
    fake.drop_in["MISSION_COUNT"] = 1
    vehicle.mission_upload([MissionItem.takeoff(5)], timeout_s=0.2)
    assert len(fake.mission) == 1 and len(sent(fake, "MISSION_COUNT")) == 2


def test_mission_set_current(vehicle, fake):
    vehicle.mission_upload([MissionItem.takeoff(5), MissionItem.land()])
    vehicle.mission_set_current(1)
    assert fake.mission_seq == 1 and vehicle.mission_current == 1


def test_modes_and_actions_on_the_wire(vehicle, fake):
    vehicle.arm()
    vehicle.set_mode("AUTO.MISSION")
    m = [c for c in sent(fake, "COMMAND_LONG") if c.command == mavlink.MAV_CMD_DO_SET_MODE][-1]
    assert (m.param1, m.param2, m.param3) == (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, 4)
    assert vehicle.mode == "AUTO.MISSION"
    with pytest.raises(CommandRejected, match="MAV_RESULT_TEMPORARILY_REJECTED.*Offboard denied"):
        vehicle.set_mode("OFFBOARD")
    with pytest.raises(ModeError, match="unknown mode"):
        vehicle.set_mode("ACRO")
    vehicle.set_mode("posctl")
    vehicle.takeoff(9.144)
    m = [c for c in sent(fake, "COMMAND_LONG") if c.command == mavlink.MAV_CMD_NAV_TAKEOFF][-1]
    assert m.param7 == pytest.approx(HOME[2] + 9.144, abs=1e-3)       # AMSL from home
    assert math.isnan(m.param4) and math.isnan(m.param5)
    vehicle.wait_altitude(9.144, tol_m=0.2, timeout_sim_s=20)
    vehicle.wait_mode("AUTO.LOITER", timeout_sim_s=5)      # takeoff done: hold
    vehicle.reposition_ned(-18.288, 2.4384, 9.144)
    m = sent(fake, "COMMAND_INT")[-1]
    assert m.command == mavlink.MAV_CMD_DO_REPOSITION and m.frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    assert m.param2 == 1 and math.isnan(m.param4) and m.z == pytest.approx(9.144)
    assert fake.north_m == pytest.approx(-18.288, abs=0.02) and fake.east_m == pytest.approx(2.4384, abs=0.02)
    with pytest.raises(CommandRejected, match="Disarm denied"):
        vehicle.disarm()
    vehicle.rtl()
    assert vehicle.wait_until(lambda v: v.mode == "AUTO.RTL", 5)
    vehicle.land()
    vehicle.wait_landed(timeout_sim_s=30)
    vehicle.wait_disarmed(timeout_sim_s=10)


def test_mission_start_and_unsupported_command(vehicle, fake):
    with pytest.raises(CommandRejected, match="MAV_CMD_MISSION_START rejected: MAV_RESULT_DENIED"):
        vehicle.mission_start()
    vehicle.mission_upload([MissionItem.takeoff(5)])
    vehicle.mission_start()
    with pytest.raises(CommandRejected) as e:
        vehicle.command_long(mavlink.MAV_CMD_DO_SET_SERVO, 1, 1500)
    assert e.value.result == "MAV_RESULT_UNSUPPORTED"


def test_command_without_ack_times_out_after_retries(vehicle, fake):
    fake.drop_in["COMMAND_LONG"] = 10
    t0 = time.monotonic()
    with pytest.raises(Timeout, match="no COMMAND_ACK after 2 attempts"):
        vehicle.command_long(mavlink.MAV_CMD_NAV_LAND, timeout_s=0.1, retries=2)
    assert time.monotonic() - t0 < 1.0
    confirmations = [m.confirmation for m in sent(fake, "COMMAND_LONG")]
    assert confirmations == [0, 1]


def test_request_message_home(vehicle):
    m = vehicle.request_message(mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    assert m.get_type() == "HOME_POSITION"


def test_record_tlog_is_readable_by_pymavlink(tmp_path, vehicle, fake):
    path = tmp_path / "x.tlog"
    vehicle.record(path)
    vehicle.param_get("EST_TYPE")
    vehicle.wait_sim_s(1.0)
    vehicle.stop_recording()
    mlog = mavutil.mavlink_connection(str(path))
    types = set()
    while (m := mlog.recv_match()) is not None:
        types.add((m.get_type(), m.get_srcSystem()))
    mlog.close()
    assert ("ATTITUDE", 1) in types and ("SIM_STATE", 1) in types
    assert ("PARAM_REQUEST_READ", 255) in types            # what we sent is in it too


def test_statustext_and_mission_reached(vehicle, fake):
    with fake.lock:
        fake.statustext("hello from the fake")
        fake.send(mavlink.MAVLink_mission_item_reached_message(3))
    vehicle.wait_until(lambda v: v.last_statustext == "hello from the fake" and v.mission_reached == 3, 5)
    vehicle.wait_item_reached(3, timeout_sim_s=1)


def test_chunked_statustext_is_reassembled(vehicle, fake):
    long = "Preflight Fail: " + "x" * 60 + " end"
    data = long.encode()
    chunks = [data[i:i + 50] for i in range(0, len(data), 50)]
    with fake.lock:
        for seq, c in enumerate(chunks):
            fake.send(mavlink.MAVLink_statustext_message(4, c, 7, seq))
    vehicle.wait_until(lambda v: v.last_statustext == long, 5)


def test_an_old_statustext_is_not_blamed(vehicle, fake):
    with fake.lock:
        fake.statustext("old news")
    vehicle.wait_until(lambda v: v.last_statustext == "old news", 5)
    with pytest.raises(CommandRejected) as e:
        vehicle.command_long(mavlink.MAV_CMD_DO_SET_SERVO, 1, 1500)
    assert e.value.statustext is None and "old news" not in str(e.value)
