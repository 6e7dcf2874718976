"""The MAVLink 2 signing key set by SETUP_SIGNING, kept across restarts (as ArduPilot keeps it).

``signing.json`` in the work directory holds the key (hex), written atomically
(:mod:`autopilot.services.persist`, mode 0600); an all-zero SETUP_SIGNING
("signing remove") deletes it.  A key given with ``--signing-key FILE`` is the
operator's own file and is not copied here.

The signing timestamp is wall time by MAVLink's definition (10 us units since
2015-01-01): the process passes the clock's reading to ``GroundServices``
(``signing_timestamp``), so after a restart a ground station that stayed
connected still sees the timestamps increase.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from . import persist

KEY_FILE = "signing.json"
EPOCH_2015 = 1420070400       # the signing timestamp's origin, Unix seconds


def timestamp_from_unix(unix_s: float) -> int:
    """The MAVLink signing timestamp (10 us since 2015-01-01 UTC) of a Unix time."""
    return int((unix_s - EPOCH_2015) * 1e5)


def load(work_dir: str | os.PathLike) -> tuple[bytes | None, str | None]:
    """``(key or None, warning or None)`` from ``work_dir/signing.json``."""
    path = Path(work_dir) / KEY_FILE
    persist.clean_stale(path)
    try:
        data = persist.read_json(path)
    except (ValueError, OSError) as exc:
        return None, f"{KEY_FILE}: unreadable ({exc}); signing off"
    if data is None:
        return None, None
    try:
        key = bytes.fromhex(data["key"])
    except (KeyError, TypeError, ValueError):
        return None, f"{KEY_FILE}: no valid key; signing off"
    if len(key) != 32 or not any(key):
        return None, f"{KEY_FILE}: key must have 32 bytes, not all zero; signing off"
    return key, None


def save(work_dir: str | os.PathLike, key: bytes | None) -> None:
    """Keep ``key``; None removes the file (signing off survives a restart too)."""
    path = Path(work_dir) / KEY_FILE
    if key is None:
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        return
    data = json.dumps({"format": "minirotor-signing", "version": 1, "key": bytes(key).hex()}).encode() + b"\n"
    persist.atomic_write_bytes(path, data)
    os.chmod(path, 0o600)
