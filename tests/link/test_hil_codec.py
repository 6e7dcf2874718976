"""The fast HIL codec (link/hil_codec.py) against pymavlink: the same bytes out, the same values in."""
import math
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from link import hil
from link.hil_codec import HIL_ACTUATOR_CONTROLS, HIL_GPS, HIL_SENSOR, SIM_STATE, HilCodec
from link.mavlink import mavlink, new_codec, parse_datagram

f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)
small = st.floats(-300, 300, allow_nan=False)      # HIL_GPS velocities are int16 cm/s
vec3 = st.tuples(f32, f32, f32)


def pair(sys_id=7, comp_id=25):
    """A fast codec and a pymavlink codec in the same state."""
    return HilCodec(new_codec(sys_id, comp_id)), new_codec(sys_id, comp_id)


def pym(msg, codec, seq):
    codec.seq = seq
    return msg.pack(codec)


sensors = st.builds(hil.SensorSample, st.integers(0, 2**64 - 1), vec3, vec3, vec3, f32, f32, f32, f32,
                    st.integers(0, 2**32 - 1))
gpss = st.builds(hil.GpsSample, st.integers(0, 2**64 - 1), st.integers(0, 6), st.floats(-90, 90), st.floats(-180, 180),
                 st.floats(-400, 9000), st.floats(0, 1000), st.floats(0, 1000), st.tuples(small, small, small),
                 st.integers(0, 255))
truths = st.builds(hil.TruthState, st.tuples(f32, f32, f32, f32), vec3, vec3, vec3, st.floats(-90, 90),
                   st.floats(-180, 180), st.floats(-400, 9000), vec3)
commands = st.builds(hil.ActuatorCommand, st.integers(0, 2**64 - 1), vec3, f32, f32, st.booleans())


@settings(max_examples=60, deadline=None)
@given(s=sensors, seq=st.integers(0, 255))
def test_sensor_bytes_equal_pymavlink_both_ways(s, seq):
    fast, ref = pair()
    fast.seq = seq
    data = fast.sensor(s)
    assert data == pym(hil.encode_sensor(s), ref, seq)
    assert fast.seq == (seq + 1) % 256
    (kind, got), = HilCodec(new_codec(1, 1)).parse(data)[0]
    want = hil.decode_sensor(parse_datagram(new_codec(1, 1), data)[0][0])
    assert kind == HIL_SENSOR and got == want and type(got) is hil.SensorSample and got.time_usec == want.t_us


@settings(max_examples=60, deadline=None)
@given(g=gpss)
def test_gps_bytes_equal_pymavlink_both_ways(g):
    fast, ref = pair()
    data = fast.gps(g)
    assert data == pym(hil.encode_gps(g), ref, 0)
    (kind, got), = HilCodec(new_codec(1, 1)).parse(data)[0]
    assert kind == HIL_GPS and got == hil.decode_gps(parse_datagram(new_codec(1, 1), data)[0][0])


@settings(max_examples=60, deadline=None)
@given(t=truths)
def test_truth_bytes_equal_pymavlink_both_ways(t):
    fast, ref = pair()
    data = fast.truth(t)
    assert data == pym(hil.encode_truth(t), ref, 0)
    (kind, got), = HilCodec(new_codec(1, 1)).parse(data)[0]
    want = parse_datagram(new_codec(1, 1), data)[0][0]
    assert kind == SIM_STATE and got.get_type() == "SIM_STATE"
    assert got._msg is None                          # no pymavlink message built until one is asked for
    assert got.message() is got.message()
    assert [getattr(got.message(), f) for f in want.fieldnames] == [getattr(want, f) for f in want.fieldnames]
    assert [getattr(got, f) for f in want.fieldnames] == [getattr(want, f) for f in want.fieldnames]
    assert got.pack(new_codec(3, 1)) == want.pack(new_codec(3, 1))     # forwarded to a GCS unchanged


@settings(max_examples=60, deadline=None)
@given(c=commands)
def test_actuator_bytes_equal_pymavlink_both_ways(c):
    fast, ref = pair(2, 1)
    data = fast.actuators(c)
    assert data == pym(hil.encode_actuators(c), ref, 0)
    (kind, got), = HilCodec(new_codec(1, 25)).parse(data)[0]
    assert kind == HIL_ACTUATOR_CONTROLS and got == hil.decode_actuators(parse_datagram(new_codec(1, 25), data)[0][0])
    assert type(got) is hil.ActuatorCommand


def test_all_zero_payload_keeps_one_byte_like_pymavlink():
    fast, ref = pair()
    c = hil.ActuatorCommand(0, (0.0, 0.0, 0.0), 0.0, 0.0, False)
    assert fast.actuators(c) == pym(hil.encode_actuators(c), ref, 0)
    assert len(fast.actuators(c)) == 10 + 1 + 2


def sample(k):
    return hil.SensorSample(hil.sample_time_us(k, 120), (0.1, -0.2, -9.81), (0.01, 0.0, -0.02), (0.2, 0.01, 0.4),
                            990.0, 0.0, 200.0, 20.0, 0x1FFF)


def test_a_datagram_of_several_frames_and_other_messages_reads_like_pymavlink():
    fast, _ = pair()
    hb = mavlink.MAVLink_heartbeat_message(2, 0, 0, 0, 4, 3)
    text = mavlink.MAVLink_statustext_message(2, b"plant: CRASH", 0, 0)
    data = fast.sensor(sample(1)) + fast.pack(hb) + fast.gps(hil.GpsSample(8333, 3, 34.7, -86.7, 210.0, 1.0, 2.0,
                                                                           (0.5, -0.25, 0.1), 9)) + fast.pack(text)
    got, bad = HilCodec(new_codec(1, 1)).parse(data)
    assert bad == 0
    assert [k for k, _ in got] == ["HIL_SENSOR", "HEARTBEAT", "HIL_GPS", "STATUSTEXT"]
    assert got[3][1].text == "plant: CRASH"
    ref = parse_datagram(new_codec(1, 1), data)[0]
    assert [m.get_type() for m in ref] == [k for k, _ in got]
    assert [m.get_seq() for m in ref] == [0, 1, 2, 3]     # sequence numbers count up per frame


def test_extension_truncation_and_padding_like_pymavlink():
    """A longer payload (a newer dialect's extension) is cut; a shorter one is zero-padded, as pymavlink does."""
    fast, _ = pair()
    s = sample(3)
    payload = mavlink.MAVLink_hil_sensor_message.unpacker.pack(
        s.t_us, *s.accel_b_m_s2, *s.gyro_b_rad_s, *s.mag_b_gauss, 990.0, 0.0, 200.0, 20.0, 0x1FFF, 0)
    longer = fast.frame(107, 108, payload + b"\x05\x06")
    (kind, got), = HilCodec(new_codec(1, 1)).parse(longer)[0]
    assert got == hil.decode_sensor(parse_datagram(new_codec(1, 1), longer)[0][0])
    assert got.t_us == s.t_us and got.accel_b_m_s2[2] == pytest.approx(-9.81, rel=1e-6)
    shorter = fast.frame(107, 108, payload[:40])       # a sender that cut more than the trailing zeros
    (kind, got), = HilCodec(new_codec(1, 1)).parse(shorter)[0]
    assert got == hil.decode_sensor(parse_datagram(new_codec(1, 1), shorter)[0][0])
    assert got.temperature_c == 0.0 and got.fields_updated == 0


@pytest.mark.parametrize("damage", ["crc", "truncate", "garbage_before", "garbage_after", "flags", "empty"])
def test_bad_bytes_are_counted_and_dropped_exactly_as_pymavlink_does(damage):
    fast, _ = pair()
    good = fast.sensor(sample(1))
    second = fast.sensor(sample(2))
    data = {"crc": good[:-1] + bytes([good[-1] ^ 0xFF]) + second,
            "truncate": good + second[:-5],
            "garbage_before": bytes(random.Random(1).randrange(256) for _ in range(17)) + good,
            "garbage_after": good + b"\x01\x02\x03",
            "flags": good[:2] + b"\x04" + good[3:] + second,
            "empty": b""}[damage]
    got, bad = HilCodec(new_codec(1, 1)).parse(data)
    ref, ref_bad = parse_datagram(new_codec(1, 1), data)
    assert bad == ref_bad
    assert [o for _, o in got] == [hil.decode_sensor(m) for m in ref]
    assert len(got) == (0 if damage == "empty" else 1)        # the one intact frame gets through
    assert bad == {"crc": 1, "truncate": 0, "garbage_before": 1, "garbage_after": 1, "flags": 1, "empty": 0}[damage]


def test_signed_codec_goes_through_pymavlink():
    codec = new_codec(1, 1)
    codec.signing.secret_key = bytes(range(32))
    fast, _ = pair()
    got, bad = HilCodec(codec).parse(fast.sensor(sample(1)))
    assert got == [] and bad == 1                       # unsigned frame on a signed link: refused, counted


def test_nan_values_travel_like_pymavlink():
    fast, ref = pair()
    s = hil.SensorSample(1, (math.nan, 0.0, -9.8), (0.0, 0.0, 0.0), (0.2, 0.0, 0.4), 990.0, 0.0, 200.0, 20.0, 7)
    data = fast.sensor(s)
    assert data == pym(hil.encode_sensor(s), ref, 0)
    (_, got), = HilCodec(new_codec(1, 1)).parse(data)[0]
    assert math.isnan(got.accel_b_m_s2[0]) and got.accel_b_m_s2[2] == pytest.approx(-9.8, rel=1e-6)


@pytest.mark.parametrize("make", [
    lambda: mavlink.MAVLink_attitude_message(1234, 0.1, -0.2, 3.0, 0.01, 0.02, 0.0),
    lambda: mavlink.MAVLink_statustext_message(6, b"armed", 0, 0),
    lambda: mavlink.MAVLink_battery_status_message(0, 0, 1, 32767, [65535] * 10, -1, -1, -1, 80, 0, 1, [0] * 4, 0, 0),
    lambda: mavlink.MAVLink_heartbeat_message(4, 0, 0, 0, 0, 3),
])
def test_reframe_gives_pymavlink_bytes_for_another_link(make):
    from link.hil_codec import reframe
    a, b = new_codec(3, 1), new_codec(3, 1)
    a.seq, b.seq = 17, 200
    msg = make()
    msg.pack(a)
    assert reframe(msg, b) == make().pack(b)
    b.signing.sign_outgoing = True
    assert reframe(msg, b) is None                  # a signing link: pymavlink packs it
