"""What the ground station's parts share: answer timeouts, the operation marker, text decoding."""
from __future__ import annotations

import functools
import struct
import threading
import time

NAN = float("nan")

# Per-attempt answer timeout (wall).  The vehicle answers within 0.5 s (interfaces.md 4).
ANSWER_TIMEOUT_S = 1.0
RETRIES = 3
GCS_SYSTEM_ID = 255


def _text(v) -> str:
    if isinstance(v, bytes):
        v = v.decode("utf-8", "replace")
    return str(v).rstrip("\x00")


_INT_FORMATS = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}   # MAV_PARAM_TYPE_UINT8 .. INT32


def param_value(msg) -> float:
    """PARAM_VALUE as a number: REAL32 as is, integer types bytewise (the vehicle's PARAM_ENCODE_BYTEWISE)."""
    fmt = _INT_FORMATS.get(msg.param_type)
    if fmt is None:
        return float(msg.param_value)
    raw = struct.pack("<f", msg.param_value)
    return float(struct.unpack(fmt, raw[:struct.calcsize(fmt)])[0])


_op = threading.local()


def _operation(fn):
    """Mark a public call as one operation: STATUSTEXTs older than its start are not blamed for its failure."""
    @functools.wraps(fn)
    def wrapper(self, *args, **kwargs):
        outer = getattr(_op, "t0", None)
        if outer is None:
            _op.t0 = time.monotonic()
        try:
            return fn(self, *args, **kwargs)
        finally:
            if outer is None:
                _op.t0 = None
    return wrapper
