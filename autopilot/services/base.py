"""What every ground-station service shares: who a message is for, STATUSTEXT, float32 rounding.

A service never sends anything itself.  Each entry point returns a list of
``(dest, msg)`` pairs where ``dest`` is the :class:`Peer` that asked (a reply)
or :data:`ALL` (every link: events such as a changed parameter or a reached
mission item).  :class:`autopilot.services.router.GroundServices` turns them
into :class:`Outgoing` records for the I/O adapter.
"""
from __future__ import annotations

import itertools
import math
import struct
from dataclasses import dataclass
from typing import Any, Hashable, NamedTuple

from link.mavlink import mavlink


@dataclass(frozen=True, slots=True)
class Peer:
    """Where a request came from: the link, the transport address on it (or None), and the sender's ids."""

    link_id: Hashable
    system_id: int = 255
    component_id: int = 190
    addr: Any = None


class _All:
    __slots__ = ()

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return "ALL"


ALL = _All()
"""Destination marker: send on every link (with the link's default address)."""


class Outgoing(NamedTuple):
    """One message for the I/O adapter: pack ``msg`` with the link's codec and send it.

    ``addr`` is the transport address the request came from (a UDP source
    address, for example) or None for the link's default destination.
    (A NamedTuple: several are made per telemetry tick, at half the cost of a frozen dataclass.)
    """

    link_id: Hashable
    msg: Any
    addr: Any = None


# MAV_SEVERITY
EMERGENCY, ALERT, CRITICAL, ERROR, WARNING, NOTICE, INFO, DEBUG = range(8)


def statustext(text: str, severity: int = INFO) -> "mavlink.MAVLink_statustext_message":
    """A STATUSTEXT (50 characters; longer text is cut, as PX4 does for a single chunk)."""
    data = text.encode("utf-8", "replace")[:50]
    return mavlink.MAVLink_statustext_message(severity, data, 0, 0)


_text_ids = itertools.count(1)


def statustexts(text: str, severity: int = INFO) -> list:
    """STATUSTEXT for any length: one message up to 50 bytes, else MAVLink 2 chunks.

    Chunks share a non-zero ``id`` (1..65535, in order of use in this
    process) and count ``chunk_seq`` from 0; the last chunk is shorter than
    50 bytes (an empty one is added when the text fills the last chunk), which is
    how QGroundControl and MAVSDK know the text is complete.
    """
    data = text.encode("utf-8", "replace")
    if len(data) <= 50:
        return [mavlink.MAVLink_statustext_message(severity, data, 0, 0)]
    tid = next(_text_ids) % 65535 + 1
    parts = [data[i:i + 50] for i in range(0, len(data), 50)][:255]
    if len(parts[-1]) == 50 and len(parts) < 256:
        parts.append(b"")
    return [mavlink.MAVLink_statustext_message(severity, p, tid, k) for k, p in enumerate(parts)]


_F32 = struct.Struct("<f")


def f32(x: float) -> float:
    """``x`` rounded to the nearest IEEE single (what goes on the wire as REAL32/float)."""
    try:
        return _F32.unpack(_F32.pack(x))[0]
    except OverflowError:
        return math.copysign(math.inf, x)


def nan_or(value: float, default: float) -> float:
    """MAVLink's "NaN = not set": ``default`` when ``value`` is NaN."""
    return default if value is None or math.isnan(value) else value


def targets_us(msg, system_id: int, component_id: int | None = None) -> bool:
    """True when ``msg`` is broadcast or addressed to this vehicle (0 = broadcast)."""
    ts = getattr(msg, "target_system", 0)
    if ts not in (0, system_id):
        return False
    if component_id is not None:
        tc = getattr(msg, "target_component", 0)
        if tc not in (0, component_id):
            return False
    return True
