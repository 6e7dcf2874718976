"""``.tlog`` writing: each record is an 8-byte big-endian microsecond timestamp followed by one raw MAVLink frame.

This is the format QGroundControl and MAVProxy record and pymavlink's
``mavutil.mavlink_connection("x.tlog")`` / ``mavlogdump.py`` read.  The
timestamp is whatever the caller passes (pymavlink shows it as the message
time: pass wall-clock microseconds since the epoch for tools that expect
dates, or the simulated time for deterministic logs).
"""
from __future__ import annotations

import os
import struct
from typing import BinaryIO

_TS = struct.Struct(">Q")


def _stamp(t_us: int) -> bytes:
    return _TS.pack(int(t_us) & 0xFFFFFFFFFFFFFFFF)


def tlog_record(t_us: int, frame: bytes) -> bytes:
    return _stamp(t_us) + bytes(frame)


class TlogWriter:
    """Append frames to a ``.tlog`` file (buffered; :meth:`flush` / :meth:`close` when done)."""

    def __init__(self, path: str | os.PathLike, mode: str = "ab"):
        self.path = os.fspath(path)
        self._f: BinaryIO = open(self.path, mode)
        self.frames = 0

    def write(self, t_us: int, frame: bytes) -> None:
        self._f.write(tlog_record(t_us, frame))
        self.frames += 1

    def write_all(self, t_us: int, frames: list) -> None:
        """Several frames with one record time (``write`` for each, in one buffered write)."""
        ts = _stamp(t_us)
        self._f.write(b"".join([ts + f for f in frames]))
        self.frames += len(frames)

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
