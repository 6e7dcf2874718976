"""pymavlink set up the one way minirotor uses it: MAVLink 2, the project's ``minirotor`` dialect.

``minirotor`` (link/dialects/minirotor.xml) is pymavlink's ``development``
dialect (``common`` plus the messages QGroundControl takes mode names from:
AVAILABLE_MODES, CURRENT_MODE, AVAILABLE_MODES_MONITOR) plus what pymavlink
2.4.x lacks: PROTOCOL_VERSION (300), which QGroundControl 5 asks for before it
keeps a link on MAVLink 2.  The module is generated with pymavlink's mavgen
(``python -m link.dialects.generate``) and checked in.  Import the dialect from
here so that every process agrees on it; ``MAVLINK20`` must be set before
pymavlink is first imported.  ``mavutil`` connections (gcs_tools, tests) use
it too: :data:`mavutil.mavlink` is pointed at it.

``mavutil`` is imported on first use (``from link.mavlink import mavutil``):
the plant and the autopilot only encode and decode with the dialect module,
which needs nothing from pymavlink, and ``pymavlink.mavutil`` costs each of
their starts two more dialects (``v10.all``, ``v20.development``), ``ssl``
and pymavlink's expression helpers.
"""
from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"
os.environ.setdefault("MAVLINK_DIALECT", "development")

from link.dialects import minirotor as mavlink  # noqa: E402

DIALECT = "minirotor"


def _mavutil():
    """``pymavlink.mavutil`` with :data:`mavutil.mavlink` pointed at the minirotor dialect."""
    from pymavlink import mavutil

    if mavutil.mavlink is not mavlink:
        mavutil.set_dialect("development")     # the base it extends; then the extended module replaces it
        mavutil.mavlink = mavlink
        mavutil.current_dialect = "minirotor"
    globals()["mavutil"] = mavutil             # later look-ups find it without this function
    return mavutil


def __getattr__(name: str):
    if name == "mavutil":
        return _mavutil()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def new_codec(system_id: int, component_id: int) -> "mavlink.MAVLink":
    """A MAVLink 2 encoder/decoder with no file attached (sans-I/O).

    Encode with ``msg.pack(codec)``; decode datagrams with ``codec.parse_buffer``.
    ``robust_parsing`` makes bad bytes a ``MAVLink_bad_data`` message instead of
    an exception, so a malformed datagram never stops a loop.
    """
    codec = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    codec.robust_parsing = True
    return codec


def _reset(codec: "mavlink.MAVLink") -> None:
    codec.buf = bytearray()
    codec.buf_index = 0
    codec.expected_length = mavlink.HEADER_LEN_V1 + 2


def parse_datagram(codec: "mavlink.MAVLink", data: bytes, stream: bool = False) -> tuple[list, int]:
    """Decode one datagram into messages; return ``(good_messages, bad_count)``.

    Bad data (CRC errors, truncation, unknown ids, random bytes) is counted and
    dropped, never raised.  A UDP datagram holds whole frames, so the parser
    starts afresh at each one (a truncated frame cannot swallow the next
    datagram); pass ``stream=True`` for TCP, where frames span reads.
    """
    good, bad = [], 0
    if not stream:
        _reset(codec)
    try:
        msgs = codec.parse_buffer(data) or []
    except Exception:  # pymavlink raises on some malformed frames even when robust
        _reset(codec)
        return [], 1
    for m in msgs:
        if m.get_type() == "BAD_DATA" or m.get_type().startswith("UNKNOWN"):
            bad += 1
        else:
            good.append(m)
    return good, bad
