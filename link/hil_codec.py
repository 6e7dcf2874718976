"""A fast MAVLink 2 codec for the HIL hot path: HIL_SENSOR, HIL_GPS, SIM_STATE, HIL_ACTUATOR_CONTROLS.

pymavlink builds a message object, a header object and a CRC object for every
frame and parses byte by byte: about 60 us a frame, several frames a sample.
Here a frame is one ``struct`` over the payload with pymavlink's framing
rules (MAVLink 2 header, trailing zero bytes of the payload cut, CRC-16/MCRF4XX
over header and payload plus the message's CRC_EXTRA, by the same ``fastcrc``
routine pymavlink uses), and a datagram is split frame by frame.  The bytes
are pymavlink's, both ways (tests/link/test_hil_codec.py).

Anything else (another message, a signed or MAVLink 1 frame, bad bytes, a
truncated frame) goes to pymavlink (:func:`link.mavlink.parse_datagram`) from
that frame on, so bad input is counted and dropped exactly as before.

Sequence numbers count up per frame sent, as pymavlink's ``MAVLink.send`` does.
"""
from __future__ import annotations

import struct

from fastcrc.crc16 import mcrf4xx

from link import hil, units
from link.mavlink import mavlink, parse_datagram

_HDR = struct.Struct("<BBBBBBBHB")
_HDR_CRC = struct.Struct("<BBBBBBHB")      # the header after the magic byte: what the CRC covers
_CRC = struct.Struct("<H")
_MAGIC = 0xFD
_MAGIC_BYTE = bytes((_MAGIC,))
_HEADER_LEN = 10

SENSOR = mavlink.MAVLink_hil_sensor_message
GPS = mavlink.MAVLink_hil_gps_message
TRUTH = mavlink.MAVLink_sim_state_message
ACTUATORS = mavlink.MAVLink_hil_actuator_controls_message
_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED

# decoded kinds (the first item of each parsed pair); anything else is a pymavlink message
HIL_SENSOR, HIL_GPS, SIM_STATE, HIL_ACTUATOR_CONTROLS = "HIL_SENSOR", "HIL_GPS", "SIM_STATE", "HIL_ACTUATOR_CONTROLS"


def _sensor(t, _new=tuple.__new__, _cls=hil.SensorSample) -> hil.SensorSample:
    # what the NamedTuple's own __new__ does, without its Python frame (120 a second)
    return _new(_cls, (t[0], (t[1], t[2], t[3]), (t[4], t[5], t[6]), (t[7], t[8], t[9]),
                       t[10], t[11], t[12], t[13], t[14]))


def _gps(t) -> hil.GpsSample:
    # ordered fields: time_usec lat lon alt eph epv vel vn ve vd cog fix_type satellites_visible id yaw
    return hil.GpsSample(t[0], t[11], units.e7_to_deg(t[1]), units.e7_to_deg(t[2]), units.mm_to_m(t[3]),
                         t[4] / 100.0, t[5] / 100.0, (t[7] / 100.0, t[8] / 100.0, t[9] / 100.0), t[12])


class SimState:
    """A SIM_STATE as read: its fields, and the pymavlink message built from them only when it is needed.

    The autopilot forwards the plant's truth to the ground stations as it came,
    at the SIM_STATE stream's rate (a few Hz); the plant sends it at 30 Hz.  So
    the message (``MAVLink_sim_state_message(*fields)``, the object this codec
    returned before) is built on the first ``message()`` or attribute read
    (``m.lat``, ``m.pack(codec)``: the message's), once.
    """

    __slots__ = ("fields", "_msg")

    def __init__(self, fields: tuple):
        self.fields = fields           # in the payload's (ordered) field order, as TRUTH.unpacker gives them
        self._msg = None

    def get_type(self) -> str:
        return SIM_STATE

    def message(self) -> "mavlink.MAVLink_sim_state_message":
        m = self._msg
        if m is None:
            m = self._msg = TRUTH(*self.fields)
        return m

    def __getattr__(self, name: str):
        return getattr(self.message(), name)


def _truth(t) -> SimState:
    return SimState(t)


def _actuators(t, _new=tuple.__new__, _cls=hil.ActuatorCommand) -> hil.ActuatorCommand:
    # ordered fields: time_usec flags controls[16] mode (built as _sensor is)
    k = t[2:18]
    return _new(_cls, (t[0], (k[hil.CH1], k[hil.CH2], k[hil.CH6]), k[hil.CH4_TAIL], k[hil.CH3_THROTTLE],
                       bool(t[18] & _ARMED)))


# msg id -> (kind, CRC_EXTRA as one byte, payload struct, payload -> object)
_DECODERS = {
    SENSOR.id: (HIL_SENSOR, bytes((SENSOR.crc_extra,)), SENSOR.unpacker, _sensor),
    GPS.id: (HIL_GPS, bytes((GPS.crc_extra,)), GPS.unpacker, _gps),
    TRUTH.id: (SIM_STATE, bytes((TRUTH.crc_extra,)), TRUTH.unpacker, _truth),
    ACTUATORS.id: (HIL_ACTUATOR_CONTROLS, bytes((ACTUATORS.crc_extra,)), ACTUATORS.unpacker, _actuators),
}


def frame(msg_id: int, crc_extra: int, payload: bytes, seq: int, system_id: int, component_id: int) -> bytes:
    """An unsigned MAVLink 2 frame around a payload whose trailing zeros are already cut."""
    body = _HDR_CRC.pack(len(payload), 0, 0, seq, system_id, component_id, msg_id & 0xFFFF, msg_id >> 16) + payload
    return _MAGIC_BYTE + body + _CRC.pack(mcrf4xx(_CRC_EXTRA[crc_extra], mcrf4xx(body, 0xFFFF)))


_CRC_EXTRA = [bytes((i,)) for i in range(256)]


def reframe(msg, codec: "mavlink.MAVLink") -> bytes | None:
    """``msg.pack(codec)`` for a message pymavlink has packed before (for another link), without packing it again.

    Only the header (``codec``'s sequence number and ids) and the CRC are new;
    the payload is the one pymavlink cut last time.  None when ``codec`` signs
    (then pymavlink must pack it).  The caller makes sure the message has not
    changed since it was packed.
    """
    if codec.signing.sign_outgoing or msg._payload is None:
        return None
    return frame(msg._header.msgId, msg.crc_extra, msg._payload, codec.seq, codec.srcSystem, codec.srcComponent)


class HilCodec:
    """Encoder/decoder for one end of the HIL link.  ``fallback`` is the pymavlink codec for everything else."""

    def __init__(self, fallback: "mavlink.MAVLink"):
        self.fallback = fallback
        self.seq = 0

    # ------------------------------------------------------------------ encode
    def frame(self, msg_id: int, crc_extra: int, payload: bytes) -> bytes:
        """One MAVLink 2 frame, unsigned: pymavlink's ``MAVLink_message._pack``."""
        fb = self.fallback
        data = frame(msg_id, crc_extra, payload.rstrip(b"\x00") or payload[:1], self.seq, fb.srcSystem,
                     fb.srcComponent)
        self.seq = (self.seq + 1) & 0xFF
        return data

    def pack(self, msg) -> bytes:
        """Any pymavlink message, through pymavlink (with this link's sequence number)."""
        fb = self.fallback
        fb.seq = self.seq
        data = msg.pack(fb)
        self.seq = (self.seq + 1) & 0xFF
        return data

    def sensor(self, s: hil.SensorSample) -> bytes:
        """``link.hil.encode_sensor(s)`` packed."""
        a, g, m = s.accel_b_m_s2, s.gyro_b_rad_s, s.mag_b_gauss
        return self.frame(SENSOR.id, SENSOR.crc_extra, SENSOR.unpacker.pack(
            s.t_us, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2], s.abs_pressure_hpa,
            s.diff_pressure_hpa, s.pressure_alt_m, s.temperature_c, s.fields_updated, 0))

    def gps(self, g: hil.GpsSample) -> bytes:
        """``link.hil.encode_gps(g)`` packed."""
        vn, ve, vd = g.vel_n_m_s
        speed, cog = hil.gps_speed_cog(vn, ve)
        m_to_cm = units.m_to_cm
        return self.frame(GPS.id, GPS.crc_extra, GPS.unpacker.pack(
            g.t_us, units.deg_to_e7(g.lat_deg), units.deg_to_e7(g.lon_deg), units.m_to_mm(g.alt_m),
            min(65535, m_to_cm(g.eph_m)), min(65535, m_to_cm(g.epv_m)), min(65535, m_to_cm(speed)),
            m_to_cm(vn), m_to_cm(ve), m_to_cm(vd), min(65535, cog), g.fix_type, g.satellites, 0, 0))

    def truth(self, s: hil.TruthState) -> bytes:
        """``link.hil.encode_truth(s)`` packed."""
        w, x, y, z = units.quat_to_mavlink_floats(s.quat)
        e, a, g, v = s.euler_rad, s.accel_b_m_s2, s.gyro_b_rad_s, s.vel_n_m_s
        return self.frame(TRUTH.id, TRUTH.crc_extra, TRUTH.unpacker.pack(
            w, x, y, z, e[0], e[1], e[2], a[0], a[1], a[2], g[0], g[1], g[2], s.lat_deg, s.lon_deg, s.alt_m,
            0.0, 0.0, v[0], v[1], v[2], units.deg_to_e7(s.lat_deg), units.deg_to_e7(s.lon_deg)))

    def actuators(self, c: hil.ActuatorCommand) -> bytes:
        """``link.hil.encode_actuators(c)`` packed."""
        sw = c.swash
        return self.frame(ACTUATORS.id, ACTUATORS.crc_extra, ACTUATORS.unpacker.pack(
            c.t_us, 0, sw[0], sw[1], c.throttle, c.tail, 0.0, sw[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, _ARMED if c.armed else 0))

    # ------------------------------------------------------------------ decode
    def parse(self, data: bytes) -> tuple[list, int]:
        """One datagram -> ``([(kind, object), ...], bad_count)``.

        The four HIL messages come back as ``link.hil`` samples (SIM_STATE as a
        :class:`SimState`, or a pymavlink message when pymavlink read it: the
        same fields and bytes), however they were read; any other good message as
        ``(msg.get_type(), msg)``.
        """
        out: list = []
        i, n = 0, len(data)
        fb = self.fallback
        fast = fb.signing.secret_key is None      # a signing link: pymavlink checks every frame
        head, decoders = _HDR.unpack_from, _DECODERS
        while fast and i < n:
            if n - i < _HEADER_LEN + 2 or data[i] != _MAGIC:
                break
            _, plen, flags, _, _, _, _, lo, hi = head(data, i)
            dec = decoders.get(lo | hi << 16)
            end = i + _HEADER_LEN + plen + 2
            if dec is None or flags or end > n:
                break
            kind, extra, st, build = dec
            if mcrf4xx(extra, mcrf4xx(data[i + 1:end - 2], 0xFFFF)) != data[end - 2] | data[end - 1] << 8:
                break
            try:
                if plen >= st.size:          # a longer payload (a newer dialect's extensions) is cut
                    t = st.unpack_from(data, i + _HEADER_LEN)
                else:                        # MAVLink 2 cut the trailing zeros: put them back
                    t = st.unpack(data[i + _HEADER_LEN:end - 2] + bytes(st.size - plen))
                obj = build(t)
            except (ValueError, TypeError, OverflowError, struct.error):
                break
            out.append((kind, obj))
            i = end
        bad = 0
        if i < n:               # the rest, whatever it is, the way pymavlink reads it
            msgs, bad = parse_datagram(fb, data[i:] if i else data)
            for m in msgs:
                kind = m.get_type()
                conv = _FROM_PYMAVLINK.get(kind)
                if conv is not None:
                    try:
                        m = conv(m)
                    except (ValueError, TypeError, OverflowError, IndexError, AttributeError):
                        bad += 1
                        continue
                out.append((kind, m))
        return out, bad


_FROM_PYMAVLINK = {HIL_SENSOR: hil.decode_sensor, HIL_GPS: hil.decode_gps, HIL_ACTUATOR_CONTROLS: hil.decode_actuators}
