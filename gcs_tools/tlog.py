"""Reading a tlog's messages fast, with pymavlink's reader as the reference and the fallback.

A tlog is a sequence of records, each an 8-byte big-endian timestamp (microseconds since 1970) and one
whole MAVLink frame: what gcs_tools.vehicle's recorder writes, as MAVProxy and QGroundControl do.
pymavlink's reader (``mavutil.mavlink_connection(path).recv_match``) feeds the frames to its parser a byte
at a time and keeps per-type state for every message: a report flight's tlog (45 000 messages) takes it
seconds, and the figures and the tests read each flight's tlog several times.  :func:`messages` walks the
records by their frames' length bytes, skips the frames of unwanted types by the message id in their
header, and decodes the rest with the dialect's codec (CRC and length checked; a frame that fails is
dropped, as pymavlink's BAD_DATA would be).  A file that is not such a sequence from its first byte to its
last (a cut-off record, a stray byte) is read by pymavlink instead, whose parser resynchronises.
"""
from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from pathlib import Path

from link.mavlink import mavlink, new_codec

_TS = struct.Struct(">Q")
_IDS = {cls.msgname: msg_id for msg_id, cls in mavlink.mavlink_map.items()}


def records(data: bytes) -> list[tuple[int, int, int]] | None:
    """``(timestamp_us, start, end)`` of every record's frame in ``data``; None if ``data`` is not whole records."""
    out = []
    i, n = 0, len(data)
    while i < n:
        a = i + 8
        if a + 2 > n:
            return None
        magic, plen = data[a], data[a + 1]
        if magic == mavlink.PROTOCOL_MARKER_V2:
            if a + 3 > n:
                return None
            end = a + 12 + plen + (mavlink.MAVLINK_SIGNATURE_BLOCK_LEN
                                   if data[a + 2] & mavlink.MAVLINK_IFLAG_SIGNED else 0)
        elif magic == mavlink.PROTOCOL_MARKER_V1:
            end = a + 8 + plen
        else:
            return None
        if end > n:
            return None
        out.append((_TS.unpack_from(data, i)[0], a, end))
        i = end
    return out


def _msg_id(data: bytes, a: int) -> int:
    if data[a] == mavlink.PROTOCOL_MARKER_V2:
        return data[a + 7] | data[a + 8] << 8 | data[a + 9] << 16
    return data[a + 5]


def messages(path: str | Path, types: Iterable[str] | None = None) -> Iterator:
    """The decoded messages of the tlog at ``path`` in order (only ``types``, if given), each with its
    record's time in ``_timestamp`` (s), as pymavlink's reader gives them, without its BAD_DATA.

    The file is read here (OSError now, not at the first message); the messages come as they are used."""
    return _messages(Path(path).read_bytes(), path, types)


def _messages(data: bytes, path, types) -> Iterator:
    recs = records(data)
    if recs is None:
        yield from _pymavlink(path, types)
        return
    wanted = None if types is None else {_IDS[t] for t in types if t in _IDS}
    codec = new_codec(255, 0)
    decode = codec.decode
    for ts, a, end in recs:
        if wanted is not None and _msg_id(data, a) not in wanted:
            continue
        try:
            m = decode(bytearray(data[a:end]))
        except mavlink.MAVError:
            continue
        m._timestamp = ts * 1e-6
        yield m


def _pymavlink(path: str | Path, types: Iterable[str] | None) -> Iterator:
    from link.mavlink import mavutil

    log = mavutil.mavlink_connection(str(path), notimestamps=False)
    kinds = None if types is None else list(types)
    try:
        while (m := log.recv_match(type=kinds)) is not None:
            if m.get_type() != "BAD_DATA":
                yield m
    finally:
        log.close()
