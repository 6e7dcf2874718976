"""gcs_tools.tlog reads the messages pymavlink's tlog reader gives, in the same order, with their times."""
import struct

import pytest

from gcs_tools import tlog
from link.mavlink import mavlink, mavutil, new_codec


def pymavlink_messages(path, types=None):
    log = mavutil.mavlink_connection(str(path), notimestamps=False)
    out = []
    while (m := log.recv_match(type=types)) is not None:
        if m.get_type() != "BAD_DATA":
            out.append(m)
    log.close()
    return out


def key(m):
    return (m.get_type(), m.get_srcSystem(), m.get_srcComponent(), m.get_seq(), bytes(m.get_msgbuf()),
            round(m._timestamp, 6))


def record(t_s, frame: bytes) -> bytes:
    return struct.pack(">Q", int(1.7e15 + t_s * 1e6)) + frame


def frames():
    """MAVLink 2 frames of several types and senders, a signed one, a MAVLink 1 one, an unknown id, a bad CRC."""
    v, g = new_codec(1, 1), new_codec(255, 190)
    out = [mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(g)]
    for k in range(40):
        out.append(mavlink.MAVLink_attitude_message(k * 10, 0.1 * k, -0.02, 1.5, 0, 0, 0).pack(v))
        out.append(mavlink.MAVLink_named_value_float_message(k * 10, b"alt_ref", 9.1 + k).pack(v))
    out.append(mavlink.MAVLink_statustext_message(6, b"hello").pack(v))
    signed = new_codec(1, 1)
    signed.signing.secret_key = bytes(range(32))
    signed.signing.sign_outgoing = True
    out.append(mavlink.MAVLink_heartbeat_message(4, 0, 0, 0, 4, 3).pack(signed))
    v1 = new_codec(1, 1)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    out.append(mavlink.MAVLink_heartbeat_message(4, 0, 0, 0, 4, 3).pack(v1, force_mavlink1=True))
    unknown = bytearray(mavlink.MAVLink_heartbeat_message(4, 0, 0, 0, 4, 3).pack(v))
    unknown[7:10] = (60000).to_bytes(3, "little")
    out.append(bytes(unknown))
    bad = bytearray(mavlink.MAVLink_attitude_message(7, 0.0, 0.0, 0.0, 0, 0, 0).pack(v))
    bad[-1] ^= 0xFF
    out.append(bytes(bad))
    out.append(mavlink.MAVLink_attitude_message(8, 0.5, 0.0, 0.0, 0, 0, 0).pack(v))
    return out


@pytest.fixture
def whole(tmp_path):
    path = tmp_path / "whole.tlog"
    path.write_bytes(b"".join(record(0.01 * i, f) for i, f in enumerate(frames())))
    return path


def test_whole_records_are_read_without_pymavlink_and_give_its_messages(whole, monkeypatch):
    data = whole.read_bytes()
    assert tlog.records(data) is not None and len(tlog.records(data)) == len(frames())
    expected = [key(m) for m in pymavlink_messages(whole)]
    monkeypatch.setattr(tlog, "_pymavlink", None)           # the fast path only
    got = [key(m) for m in tlog.messages(whole)]
    assert got == expected
    assert len(got) == len(frames()) - 1                    # only the bad CRC is left out
    kinds = ["ATTITUDE", "STATUSTEXT"]
    assert [key(m) for m in tlog.messages(whole, kinds)] == [key(m) for m in pymavlink_messages(whole, kinds)]


@pytest.mark.parametrize("damage", ["cut", "stray"])
def test_a_tlog_that_is_not_whole_records_is_read_by_pymavlink(tmp_path, damage):
    recs = [record(0.01 * i, f) for i, f in enumerate(frames()[:30])]
    data = b"".join(recs)
    data = data[:-5] if damage == "cut" else data[:len(recs[0])] + b"\x00" + data[len(recs[0]):]
    path = tmp_path / "damaged.tlog"
    path.write_bytes(data)
    assert tlog.records(data) is None
    assert [key(m) for m in tlog.messages(path)] == [key(m) for m in pymavlink_messages(path)]


def test_a_missing_tlog_raises_at_the_call():
    with pytest.raises(OSError):
        tlog.messages("/nonexistent/x.tlog")
