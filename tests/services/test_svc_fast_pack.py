"""The hot telemetry messages' fast packing (autopilot/services/fast_pack.py) against pymavlink: the same bytes,
the same message state after the pack, and pymavlink itself on a signing link."""
from __future__ import annotations

import math
import random

import pytest

from autopilot.services import fast_pack, telemetry as T
from autopilot.services.router import GroundServices
from link.mavlink import new_codec, parse_datagram

from conftest import FakeVehicle
from test_svc_telemetry import SNAP

HOT = sorted(fast_pack._FAST.items(), key=lambda kv: kv[0].__name__)   # (pymavlink class, fast class)
INT_RANGES = {"int8_t": (-2**7, 2**7 - 1), "uint8_t": (0, 2**8 - 1), "int16_t": (-2**15, 2**15 - 1),
              "uint16_t": (0, 2**16 - 1), "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1),
              "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}


def value(rng: random.Random, ftype: str, n: int, zero: bool):
    """A random value of a MAVLink field (``n`` = array length, 0 = scalar); ``zero``: zeros, so payloads get cut."""
    if ftype == "char":
        return b"" if zero else bytes(rng.choice(b"abcxyz_0") for _ in range(rng.randint(0, n or 1)))
    if ftype in ("float", "double"):
        one = lambda: 0.0 if zero else rng.choice([rng.uniform(-1e4, 1e4), math.nan, math.inf, -0.0, 1e-30])  # noqa
    else:
        lo, hi = INT_RANGES[ftype]
        one = lambda: 0 if zero or rng.random() < 0.2 else rng.randint(lo, hi)  # noqa
    return [one() for _ in range(n)] if n else one()


def types(cls) -> list[tuple[str, int]]:
    """(type, array length) of each constructor argument (fieldtypes go by fieldnames, array_lengths by
    ordered_fieldnames)."""
    n = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    return [(t, n[f]) for f, t in zip(cls.fieldnames, cls.fieldtypes)]


def fields(cls, rng: random.Random, zero_tail: bool) -> list:
    k = len(cls.fieldnames)
    cut = rng.randint(0, k) if zero_tail else k         # the fields from here on zero
    return [value(rng, t, n, i >= cut) for i, (t, n) in enumerate(types(cls))]


def state(msg) -> tuple:
    h = msg.get_header()
    return (bytes(msg.get_msgbuf()), msg.get_payload(), msg.get_crc(), h.msgId, h.mlen, h.seq, h.srcSystem,
            h.srcComponent, h.incompat_flags, h.compat_flags)


def test_every_stream_sent_more_than_once_a_second_is_fast():
    assert {c.msgname for c, _ in HOT} >= {"ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT",
                                           "LOCAL_POSITION_NED", "VFR_HUD", "SERVO_OUTPUT_RAW", "SCALED_IMU",
                                           "NAMED_VALUE_FLOAT"}
    for build in (T.attitude, T.attitude_quaternion, T.global_position_int, T.local_position_ned, T.vfr_hud,
                  T.servo_output_raw, T.scaled_imu, T.gps_raw_int, T.scaled_pressure, T.heartbeat, T.sys_status,
                  T.battery_status, T.extended_sys_state, T.home_position):
        m = build(SNAP)
        assert type(m)._pack is fast_pack._pack and isinstance(m, type(m).__mro__[1])


@pytest.mark.parametrize("cls,fast", HOT, ids=[c.msgname for c, _ in HOT])
def test_bytes_and_message_state_equal_pymavlink(cls, fast):
    rng = random.Random(cls.id)
    for i in range(300):
        args = fields(cls, rng, zero_tail=i % 2 == 1)
        sys_id, comp_id, seq = rng.randint(0, 255), rng.randint(0, 255), rng.randint(0, 255)
        a, b = new_codec(sys_id, comp_id), new_codec(sys_id, comp_id)
        a.seq = b.seq = seq
        ref, got = cls(*args), fast(*args)
        want = ref.pack(a)
        assert got.pack(b) == want
        assert state(got) == state(ref)
        assert b.seq == a.seq == seq                 # packing numbers nothing: the caller counts (router.encode)
        m, = parse_datagram(new_codec(9, 9), want)[0]
        assert m.get_type() == cls.msgname


def fresh(msg) -> tuple:
    """What a message shows before it is packed."""
    h = msg.get_header()
    return (msg.get_type(), msg.get_msgId(), (h.msgId, h.mlen, h.seq, h.srcSystem, h.srcComponent,
            h.incompat_flags, h.compat_flags), msg.get_payload(), msg.get_crc(), bytes(msg.get_msgbuf()),
            msg.get_fieldnames(), msg.to_dict(), [getattr(msg, f"_{f}_raw", None) for f in msg.get_fieldnames()],
            msg._signed, msg._link_id, msg._instances, msg._instance_field, msg._instance_offset)


@pytest.mark.parametrize("cls,fast", HOT, ids=[c.msgname for c, _ in HOT])
def test_a_new_message_looks_like_pymavlink_s_and_keeps_its_own_state_once_packed(cls, fast):
    rng = random.Random(cls.id + 1)
    args = fields(cls, rng, zero_tail=False)
    first, second = fast(*args), fast(*args)
    assert fresh(first) == fresh(cls(*args))
    ref = cls(*args)
    ref.pack(new_codec(7, 1))
    first.pack(new_codec(7, 1))
    assert state(first) == state(ref)
    assert fresh(second) == fresh(cls(*args))        # packing one message changed nothing another one shows


@pytest.mark.parametrize("cls,fast", HOT[:3], ids=[c.msgname for c, _ in HOT[:3]])
def test_all_zero_payload_keeps_one_byte_like_pymavlink(cls, fast):
    args = [value(random.Random(0), t, n, True) for t, n in types(cls)]
    a, b = new_codec(1, 1), new_codec(1, 1)
    assert fast(*args).pack(b) == cls(*args).pack(a)
    assert len(fast(*args).pack(b)) == 10 + 1 + 2


@pytest.mark.parametrize("force_mavlink1", [False, True])
def test_signing_and_mavlink1_go_through_pymavlink(force_mavlink1):
    cls, fast = HOT[0]
    args = fields(cls, random.Random(5), zero_tail=False)
    a, b = new_codec(3, 1), new_codec(3, 1)
    for c in (a, b):
        c.signing.secret_key, c.signing.sign_outgoing, c.signing.timestamp = bytes(range(32)), True, 1234
    want = cls(*args).pack(a, force_mavlink1=force_mavlink1)
    assert fast(*args).pack(b, force_mavlink1=force_mavlink1) == want
    assert b.signing.timestamp == a.signing.timestamp


def test_a_tick_on_three_links_gives_pymavlink_bytes():
    """End to end: the streams of one tick, packed for three links (re-framed for two), as pymavlink packs them."""
    svc = GroundServices(FakeVehicle())
    for link in ("a", "b", "c"):
        svc.add_link(link)
    out = svc.tick(1_000_000, SNAP)
    assert len({o.msg.get_type() for o in out}) > 10
    codecs = {link: new_codec(1, 1) for link in ("a", "b", "c")}
    for o in out:
        data = svc.encode(o)
        ref = codecs[o.link_id]
        base = type(o.msg).__mro__[1] if type(o.msg)._pack is fast_pack._pack else type(o.msg)
        want = base(*[getattr(o.msg, f"_{f}_raw", getattr(o.msg, f)) for f in base.fieldnames]).pack(ref)
        ref.seq = (ref.seq + 1) & 0xFF
        assert data == want, o.msg.get_type()
