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
them).  Its ``__init__`` stores the fields only (pymavlink's also makes a
header and an empty buffer for every message).  A signing link or a MAVLink 1
pack goes to pymavlink unchanged.  The bytes are pymavlink's
(tests/services/test_svc_fast_pack.py).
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


def _init(cls: type):
    """An ``__init__`` that stores the fields only: what pymavlink's sets besides them (a header, an empty
    buffer, the field names...) is the same for every new message of ``cls``, so it lives on the class
    until the first pack (which gives the message its own header, payload, buffer and CRC, as pymavlink's
    does).  A text field is kept twice, as pymavlink keeps it: the bytes (packed) and the text (shown)."""
    names = cls.fieldnames
    src = f"def __init__(self, {', '.join(names)}):\n"
    for n, t in zip(names, cls.fieldtypes):
        src += f"    self.{n} = {n}\n" if t != "char" else \
            f"    self._{n}_raw = {n}\n    self.{n} = {n}.split(b'\\x00', 1)[0].decode('ascii', errors='replace')\n"
    scope: dict = {}
    exec(src, scope)                     # noqa: S102 - field names from the dialect, as dataclasses do
    return scope["__init__"]


_FAST: dict[type, type] = {}


def fast(cls: type) -> type:
    """``cls`` (a pymavlink message class) with the fast ``_pack`` and ``__init__``: a subclass, so
    ``isinstance`` still holds."""
    sub = _FAST.get(cls)
    if sub is None:
        ns = {"_pack": _pack, "__init__": _init(cls), "__doc__": cls.__doc__, "__module__": cls.__module__,
              # MAVLink_message.__init__'s instance state of a new message, shared until the first pack
              "_header": _Header(cls.id), "_payload": None, "_msgbuf": b"", "_crc": None,
              "_fieldnames": cls.fieldnames, "_type": cls.msgname, "_signed": False, "_link_id": None,
              "_instances": None, "_instance_field": cls.instance_field, "_instance_offset": cls.instance_offset}
        sub = _FAST[cls] = type(cls.__name__, (cls,), ns)
    return sub
