"""pymavlink's packing of the hot telemetry messages, with one ``struct`` frame instead of pymavlink's objects.

The streams send ATTITUDE and ATTITUDE_QUATERNION at 12 Hz and half a dozen
messages at 4 Hz, each packed by pymavlink (``MAVLink_message._pack``: a
header object, a bytearray grown three times, a CRC object) before the router
re-frames it for the other links.  :func:`fast` gives a message class whose
``_pack`` builds the same unsigned MAVLink 2 frame with
:func:`link.hil_codec.frame` (pymavlink's framing rules: trailing zero bytes
of the payload cut to at least one, CRC-16/MCRF4XX over header and payload
plus CRC_EXTRA) and leaves the message as pymavlink would (``_payload``,
``_header``, ``_msgbuf``, ``_crc``: the router's re-framing and the tlog read
them).  A signing link or a MAVLink 1 pack goes to pymavlink unchanged.  The
bytes are pymavlink's (tests/services/test_svc_fast_pack.py).
"""
from __future__ import annotations

from link.hil_codec import frame
from link.mavlink import mavlink

_MAVLINK2 = float(mavlink.WIRE_PROTOCOL_VERSION) == 2.0
_pymavlink_pack = mavlink.MAVLink_message._pack
_Header = mavlink.MAVLink_header


def _pack(self, mav, crc_extra: int, payload: bytes, force_mavlink1: bool = False) -> bytes:
    """``MAVLink_message._pack``, unsigned MAVLink 2 by :func:`link.hil_codec.frame`."""
    if force_mavlink1 or not _MAVLINK2 or mav.signing.sign_outgoing:
        return _pymavlink_pack(self, mav, crc_extra, payload, force_mavlink1=force_mavlink1)
    cut = payload.rstrip(b"\x00") or payload[:1]
    seq, sysid, compid, msg_id = mav.seq, mav.srcSystem, mav.srcComponent, self._header.msgId
    data = frame(msg_id, crc_extra, cut, seq, sysid, compid)
    self._payload = cut
    self._header = _Header(msg_id, 0, 0, len(cut), seq, sysid, compid)
    self._msgbuf = bytearray(data)
    self._crc = data[-2] | data[-1] << 8
    return data


_FAST: dict[type, type] = {}


def fast(cls: type) -> type:
    """``cls`` (a pymavlink message class) with the fast ``_pack``: a subclass, so ``isinstance`` still holds."""
    sub = _FAST.get(cls)
    if sub is None:
        sub = _FAST[cls] = type(cls.__name__, (cls,), {"_pack": _pack, "__doc__": cls.__doc__,
                                                       "__module__": cls.__module__})
    return sub
