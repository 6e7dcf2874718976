"""Bad bytes counted and ignored; TIMESYNC/PING/FTP; operator inputs; GCS heartbeat; .tlog; signing."""
from __future__ import annotations

import math
import random

import pytest

from link.mavlink import mavlink as M, mavutil, new_codec
from autopilot.services.router import GroundServices
from autopilot.services.tlog import TlogWriter
from autopilot.services.vehicle_port import ManualControl, PositionTarget, RcOverride

from conftest import FakeVehicle, Net


def good_frame(codec):
    return M.MAVLink_command_long_message(1, 1, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0).pack(codec)


def test_random_truncated_and_miscrcd_datagrams_are_counted_and_ignored(net, gs, gcs, vehicle):
    rng = random.Random(42)
    frames = [good_frame(gcs.codec) for _ in range(10)]
    n_bad_sent = 0
    for i in range(3000):
        kind = i % 4
        f = bytearray(rng.choice(frames))
        if kind == 0:
            data = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300)))
        elif kind == 1:
            data = bytes(f[: rng.randint(1, len(f) - 1)])                       # truncated
        elif kind == 2:
            f[rng.randint(10, len(f) - 3)] ^= 1 + rng.getrandbits(7)          # payload bit flips: bad CRC
            data = bytes(f)
        else:
            f[0] = 0xFD
            f[-1] ^= 0xFF                                                       # bad CRC byte
            data = bytes(f)
        outs = gs.receive("gcs", data, i)                                       # never raises
        n_bad_sent += 1
        assert all(o.msg.get_type() in ("COMMAND_ACK", "STATUSTEXT") for o in outs)
    st = gs.stats("gcs")
    assert st.bad >= 2000 and st.datagrams == 3000
    # the count reaches the ground stations as SYS_STATUS.errors_comm
    gcs.take("SYS_STATUS")
    gcs.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_SYS_STATUS,
                                            0, 0, 0, 0, 0, 0))
    assert gcs.last("SYS_STATUS").errors_comm == min(0xFFFF, gs.bad_total()) == st.bad
    vehicle.calls.clear()
    gcs.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0))
    assert gcs.ack(M.MAV_CMD_NAV_LAND).result == M.MAV_RESULT_ACCEPTED and vehicle.calls == [("land",)]


def test_tcp_stream_frames_split_across_reads(net, gs, vehicle):
    c = net.client("tcp")
    data = b"".join(good_frame(c.codec) for _ in range(5)) + b"\x00garbage" + good_frame(c.codec)
    outs = []
    for k in range(0, len(data), 7):
        outs += gs.receive("tcp", data[k:k + 7], 0, stream=True)
    assert [o.msg.get_type() for o in outs].count("COMMAND_ACK") == 6


def test_timesync_ping_ftp(net, gs, gcs):
    gcs.send(M.MAVLink_timesync_message(0, 123456789))
    ts = gcs.take("TIMESYNC")
    assert len(ts) == 1 and ts[0].ts1 == 123456789 and ts[0].tc1 == net.t_us * 1000
    gcs.send(M.MAVLink_timesync_message(5, 6))                          # someone's reply: no answer
    assert not gcs.take("TIMESYNC")
    gcs.send(M.MAVLink_ping_message(99, 7, 0, 0))
    p = gcs.take("PING")
    assert len(p) == 1 and (p[0].time_usec, p[0].seq, p[0].target_system, p[0].target_component) == (99, 7, 255, 190)
    payload = [0] * 251
    payload[0:2] = [5, 0]
    payload[3] = 4                                                       # OpenFileRO "@PARAM/param.pck"
    gcs.send(M.MAVLink_file_transfer_protocol_message(0, 1, 1, payload))
    nak = gcs.take("FILE_TRANSFER_PROTOCOL")[0].payload
    assert nak[3] == 129 and nak[5] == 4 and nak[12] == 10 and nak[0] == 6 and nak[4] == 1


def test_operator_inputs_decoded(net, gs, gcs, vehicle):
    gcs.send(M.MAVLink_manual_control_message(1, 500, -250, 1000, 0x7FFF, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.send(M.MAVLink_manual_control_message(9, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))   # not us
    chans = [1500, 0, 65535, 1200] + [0] * 4 + [1000] + [65534] * 9
    gcs.send(M.MAVLink_rc_channels_override_message(1, 1, *chans))
    gcs.send(M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b100111111000, 1.0, 2.0, -3.0, 0, 0, 0, 0, 0, 0, 0.5, 0))
    gcs.send(M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b010111000111, 0, 0, 0, 1.0, 0.0, -0.5, 0, 0, 0, 0, 0.1))
    mc, rc, rc_sticks, lt, gt = vehicle.inputs
    assert rc_sticks.roll == 0.0 and rc_sticks.pitch == 0.0 and rc_sticks.throttle == 0.5   # ch2, ch3 released
    assert rc_sticks.yaw == -0.6
    assert isinstance(mc, ManualControl) and (mc.pitch, mc.roll, mc.throttle) == (0.5, -0.25, 1.0)
    assert math.isnan(mc.yaw) and mc.buttons == 3 and mc.source_system == 255
    assert isinstance(rc, RcOverride) and rc.channels_us[:4] == (1500, None, None, 1200) and rc.channels_us[8] == 1000
    assert rc.channels_us[9] is None
    assert isinstance(lt, PositionTarget) and lt.position == (1.0, 2.0, -3.0) and lt.velocity_m_s is None
    assert lt.yaw_rad == 0.5 and lt.yaw_rate_rad_s is None and not lt.is_global
    assert gt.is_global and gt.position is None and gt.velocity_m_s == (1.0, 0.0, -0.5) and gt.yaw_rate_rad_s == pytest.approx(0.1)


def test_gcs_heartbeat_tracking(net, gs, gcs):
    assert gs.gcs_last_heartbeat_us() is None and not gs.gcs_lost(10**9, 1)
    net.t_us = 1_000_000
    gcs.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    other = net.client("api", system_id=245)
    net.t_us = 2_000_000
    other.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
    assert gs.gcs_last_heartbeat_us() == 1_000_000                     # only ground stations count
    assert not gs.gcs_lost(3_000_000, 5_000_000) and gs.gcs_lost(7_000_001, 5_000_000)


def test_tlog_readable_by_pymavlink(tmp_path, net, gs, gcs):
    path = tmp_path / "link.tlog"
    with TlogWriter(path) as log:
        for i, o in enumerate(gs.tick(0)):
            log.write(1_700_000_000_000_000 + i, gs.encode(o))
        n = log.frames
    mlog = mavutil.mavlink_connection(str(path))
    got = []
    while (m := mlog.recv_match()) is not None:
        got.append(m)
    assert len(got) == n and got[0].get_type() == "HEARTBEAT"
    assert got[0]._timestamp == pytest.approx(1_700_000_000.0)


def test_tlog_write_all_writes_what_write_does_frame_by_frame(tmp_path, gs, gcs):
    frames = [gs.encode(o) for o in gs.tick(0)]
    assert len(frames) > 1
    with TlogWriter(tmp_path / "one.tlog") as one, TlogWriter(tmp_path / "all.tlog") as every:
        for f in frames:
            one.write(1_700_000_000_000_000, f)
        every.write_all(1_700_000_000_000_000, [bytearray(f) for f in frames])      # get_msgbuf() is a bytearray
        assert every.frames == one.frames == len(frames)
    assert (tmp_path / "all.tlog").read_bytes() == (tmp_path / "one.tlog").read_bytes()


def test_signing_rejects_unsigned_unless_allowed(tmp_path):
    key = bytes(range(32))
    for allow in (False, True):
        v = FakeVehicle()
        gs = GroundServices(v)
        gs.enable_signing(key, allow_unsigned=allow, initial_timestamp=1000)
        net = Net(gs)
        unsigned = net.client("u")
        unsigned.command_long(M.MAV_CMD_NAV_LAND)
        assert bool(unsigned.take("COMMAND_ACK")) == allow
        signed = net.client("s", system_id=250)
        signed.codec.signing.secret_key = key
        signed.codec.signing.sign_outgoing = True
        signed.codec.signing.timestamp = 2000
        signed.command_long(M.MAV_CMD_NAV_LAND)
        acks = signed.take("COMMAND_ACK")
        assert len(acks) == 1 and acks[0]._signed


def test_setup_signing_only_on_allowed_links():
    gs = GroundServices(FakeVehicle())
    gs.add_link("tcp", allow_setup_signing=True)
    net = Net(gs)
    udp, tcp = net.client("udp"), net.client("tcp")
    key = [7] * 32
    udp.send(M.MAVLink_setup_signing_message(1, 1, key, 100))
    assert gs._signing is None and "refused" in udp.take("STATUSTEXT")[0].text
    tcp.send(M.MAVLink_setup_signing_message(1, 1, key, 100))
    assert gs._signing is not None and gs._signing[0] == bytes(key)


def test_unknown_messages_and_own_echo_ignored(net, gs, gcs):
    gcs.send(M.MAVLink_vibration_message(0, 0, 0, 0, 0, 0, 0))
    assert gcs.inbox == []
    echo = new_codec(1, 1)
    outs = gs.receive("gcs", M.MAVLink_command_long_message(1, 1, 21, 0, 0, 0, 0, 0, 0, 0, 0).pack(echo), 0)
    assert outs == []


def test_long_statustext_is_chunked(net, gs, gcs, vehicle):
    from autopilot.services.base import statustexts
    assert len(statustexts("x" * 50)) == 1 and statustexts("x" * 50)[0].id == 0
    long = "arming denied: " + "the estimator has not converged yet, wait " * 3
    vehicle.results["arm"] = (M.MAV_RESULT_DENIED, long)
    gcs.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    parts = gcs.take("STATUSTEXT")
    assert len(parts) == 3 and len({p.id for p in parts}) == 1 and parts[0].id != 0
    assert [p.chunk_seq for p in parts] == [0, 1, 2] and "".join(p.text for p in parts) == long
    exact = statustexts("y" * 100)
    assert [len(m.text) for m in exact] == [50, 50, 0]


def test_corrupt_store_is_reported_on_the_first_tick(tmp_path, vehicle):
    (tmp_path / "params.json").write_text("{not json")
    (tmp_path / "mission.json").write_text('{"items": [{"seq": 5}]}')
    gs = GroundServices(vehicle, work_dir=tmp_path)
    gs.add_link("l")
    texts = [o.msg.text for o in gs.tick(0) if o.msg.get_type() == "STATUSTEXT"]
    assert any("params.json" in t for t in texts) and any("mission.json" in t for t in texts)
    assert gs.mission.items == ()
