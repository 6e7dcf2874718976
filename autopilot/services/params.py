"""Parameter microservice: the store the vehicle reads, and the MAVLink parameter protocol over it.

Store
    :class:`ParamStore` holds one float per :data:`autopilot.params.PARAMS`
    entry.  The 0-based index of a parameter is its position in the table and
    never changes while the vehicle runs.  Vehicle code reads ``store["ALT_KP"]``
    and may subscribe to changes (``store.subscribe(cb)``, ``cb(name, value)``,
    called after each accepted change, from whichever call made it).  Values
    are persisted as JSON in the work directory, atomically
    (:mod:`autopilot.services.persist`); defaults can be overlaid from a
    MAVProxy / Mission Planner ``.parm`` file.

Protocol (https://mavlink.io/en/services/parameter.html)
    Every value goes on the wire as ``MAV_PARAM_TYPE_REAL32`` (integer-valued
    for ``integer`` parameters, interfaces.md 4).  PARAM_REQUEST_LIST answers
    with every PARAM_VALUE at once, to the requester.  PARAM_REQUEST_READ by
    name (index -1) or by index.  PARAM_SET is validated with
    :meth:`ParamDef.check`; an accepted set is echoed to every link (so other
    ground stations see it), a rejected one is answered with the unchanged
    value and a STATUSTEXT giving the reason; an unknown name gets a
    STATUSTEXT only (there is no value to echo).
"""
from __future__ import annotations

import logging
import math
import os
import struct
from collections.abc import Callable, Iterable, Sequence
from enum import Enum
from pathlib import Path

from link.mavlink import mavlink

from autopilot.params import PARAMS, ParamDef

from . import persist
from .base import ALL, WARNING, Peer, f32, statustext, statustexts

log = logging.getLogger(__name__)

PARAM_FILE = "params.json"
NAME_MAX = 16

_INT_TYPES = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B", mavlink.MAV_PARAM_TYPE_INT8: "<b",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H", mavlink.MAV_PARAM_TYPE_INT16: "<h",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i",
}


class SetResult(Enum):
    """Why a set did or did not happen (MAVSDK-style explicit results)."""

    OK = "ok"
    UNKNOWN_NAME = "unknown name"
    NAME_TOO_LONG = "name too long"
    INVALID_VALUE = "invalid value"


class ParamStore:
    """Current values of a parameter table, by name and by fixed index.

    Parameters
    ----------
    defs : the table (default :data:`autopilot.params.PARAMS`); its order is the index.
    path : the JSON file to persist to (``work_dir / "params.json"``), or None for memory only.
    autosave : write the file after every accepted change (PX4 does; the
        writes are small and atomic).  Otherwise only :meth:`save` writes.
    """

    def __init__(self, defs: Sequence[ParamDef] = PARAMS, path: str | os.PathLike | None = None,
                 autosave: bool = True):
        self.defs: tuple[ParamDef, ...] = tuple(defs)
        self.by_name: dict[str, ParamDef] = {d.name: d for d in self.defs}
        self.index_of: dict[str, int] = {d.name: i for i, d in enumerate(self.defs)}
        self.defaults: dict[str, float] = {d.name: float(d.default) for d in self.defs}
        self._values: dict[str, float] = dict(self.defaults)
        self._subs: list[Callable[[str, float], None]] = []
        self.path = Path(path) if path is not None else None
        self.autosave = autosave
        self.load_warnings: list[str] = []

    @classmethod
    def in_work_dir(cls, work_dir: str | os.PathLike, defs: Sequence[ParamDef] = PARAMS,
                    parm_file: str | os.PathLike | None = None) -> "ParamStore":
        """The autopilot's store: defaults, overlaid by ``parm_file``, overlaid by the saved file."""
        store = cls(defs, Path(work_dir) / PARAM_FILE)
        if parm_file is not None:
            store.load_defaults_parm(parm_file)
        store.load()
        return store

    # -- reading -------------------------------------------------------------
    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __contains__(self, name: str) -> bool:
        return name in self._values

    def __len__(self) -> int:
        return len(self.defs)

    def get(self, name: str, default: float | None = None) -> float | None:
        return self._values.get(name, default)

    def values(self) -> dict[str, float]:
        """A copy of all current values."""
        return dict(self._values)

    # -- change notification ---------------------------------------------------
    def subscribe(self, callback: Callable[[str, float], None]) -> Callable[[], None]:
        """Call ``callback(name, value)`` after every accepted change; returns an unsubscribe function."""
        self._subs.append(callback)
        return lambda: self._subs.remove(callback) if callback in self._subs else None

    def _notify(self, name: str, value: float) -> None:
        for cb in list(self._subs):
            try:
                cb(name, value)
            except Exception:  # a subscriber's bug must not break the protocol
                log.exception("parameter subscriber failed for %s", name)

    # -- writing ---------------------------------------------------------------
    def validate(self, name: str, value: float) -> tuple[SetResult, str | None, float]:
        """``(result, reason, value_to_store)`` without changing anything.

        A value that equals a range bound once both are rounded to float32
        (what a ground station sends back for a bound like 0.1) is taken as
        that bound.
        """
        if len(name) > NAME_MAX:
            return SetResult.NAME_TOO_LONG, f"{name[:20]}: name longer than {NAME_MAX}", math.nan
        d = self.by_name.get(name)
        if d is None:
            return SetResult.UNKNOWN_NAME, f"{name}: no such parameter", math.nan
        value = float(value)
        reason = d.check(value)
        if reason is not None and math.isfinite(value):
            for bound in (d.min, d.max):
                if f32(bound) == f32(value):
                    value, reason = float(bound), d.check(float(bound))
                    break
            else:
                if d.integer and abs(value - round(value)) < 1e-6 * max(1.0, abs(value)):
                    value = float(round(value))
                    reason = d.check(value)
        if reason is not None:
            return SetResult.INVALID_VALUE, reason, math.nan
        return SetResult.OK, None, value

    def set(self, name: str, value: float, *, save: bool | None = None) -> tuple[SetResult, str | None]:
        """Validate and set; notify subscribers and persist on change."""
        result, reason, v = self.validate(name, value)
        if result is not SetResult.OK:
            return result, reason
        if self._values[name] != v:
            self._values[name] = v
            if save if save is not None else self.autosave:
                self.save()
            self._notify(name, v)
        return SetResult.OK, None

    def reset_to_defaults(self) -> None:
        """All values back to the table defaults (PREFLIGHT_STORAGE param1 = 2)."""
        changed = [n for n, v in self.defaults.items() if self._values[n] != v]
        self._values = dict(self.defaults)
        if self.autosave:
            self.save()
        for n in changed:
            self._notify(n, self._values[n])

    # -- files -------------------------------------------------------------------
    def save(self) -> None:
        if self.path is None:
            return
        persist.atomic_write_json(self.path, {"format": "minirotor-params", "version": 1,
                                              "params": self._values})

    def load(self) -> list[str]:
        """Overlay the saved file (if any).  Returns warnings (unknown names, invalid values, corrupt file)."""
        warnings: list[str] = []
        if self.path is None:
            return warnings
        persist.clean_stale(self.path)
        try:
            data = persist.read_json(self.path)
        except (ValueError, OSError) as exc:  # cannot happen with atomic writes; survive it anyway
            warnings.append(f"{self.path.name}: unreadable ({exc}); using defaults")
            data = None
        if data is not None:
            saved = data.get("params") if isinstance(data, dict) else None
            if not isinstance(saved, dict):
                warnings.append(f"{self.path.name}: no parameter table; using defaults")
                saved = {}
            pairs = []
            for k, v in saved.items():
                try:
                    pairs.append((str(k), persist.as_float(v)))
                except (TypeError, ValueError):
                    warnings.append(f"{self.path.name}: {str(k)[:16]}: {str(v)[:12]!r} is not a number; default kept")
            warnings += self._apply(pairs, self.path.name)
        self.load_warnings += warnings
        return warnings

    def _apply(self, pairs: Iterable[tuple[str, float]], source: str) -> list[str]:
        warnings = []
        for name, value in pairs:
            result, reason = self.set(name, value, save=False)
            if result is not SetResult.OK:
                d = self.by_name.get(name)
                kept = f"; {self._values[name]:g} kept" if d is not None else ""
                warnings.append(f"{source}: {reason}{kept}")
        return warnings

    def load_defaults_parm(self, parm_path: str | os.PathLike) -> list[str]:
        """Overlay defaults from a MAVProxy (``NAME value``) or Mission Planner (``NAME,value``) file.

        Comments (``#``) and blank lines are skipped; unknown names and invalid
        values are reported and skipped.  The loaded values become the new
        defaults too (PREFLIGHT_STORAGE reset goes back to them).
        """
        pairs, warnings = parse_parm(Path(parm_path).read_text())
        warnings += self._apply(pairs, Path(parm_path).name)
        for name, _ in pairs:
            if name in self._values:
                self.defaults[name] = self._values[name]
        self.load_warnings += warnings
        return warnings

    def to_parm(self) -> str:
        """The current values as a MAVProxy ``.parm`` file."""
        return "".join(f"{d.name:<16} {self._values[d.name]:.9g}\n" for d in self.defs)


def parse_parm(text: str) -> tuple[list[tuple[str, float]], list[str]]:
    """``(pairs, warnings)`` from ``.parm`` text: ``NAME value`` or ``NAME,value`` per line."""
    pairs, warnings = [], []
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").replace("\t", " ").split()
        if len(parts) < 2:
            warnings.append(f"line {lineno}: cannot parse {line!r}")
            continue
        try:
            pairs.append((parts[0], float(parts[1])))
        except ValueError:
            warnings.append(f"line {lineno}: {parts[1]!r} is not a number")
    return pairs, warnings


def decode_wire_value(value: float, param_type: int) -> float:
    """The number a PARAM_SET means: REAL32 as is; integer types bytewise (PARAM_ENCODE_BYTEWISE)."""
    fmt = _INT_TYPES.get(param_type)
    if fmt is None:
        return float(value)
    raw = struct.pack("<f", value)
    size = struct.calcsize(fmt)
    return float(struct.unpack(fmt, raw[:size])[0])


class ParamService:
    """The MAVLink parameter protocol over a :class:`ParamStore` (sans-I/O)."""

    MESSAGES = ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET")

    def __init__(self, store: ParamStore):
        self.store = store
        self.rejected = 0

    def value_msg(self, name: str) -> "mavlink.MAVLink_param_value_message":
        i = self.store.index_of[name]
        return mavlink.MAVLink_param_value_message(
            name.encode(), f32(self.store[name]), mavlink.MAV_PARAM_TYPE_REAL32, len(self.store.defs), i)

    def handle(self, msg, peer: Peer, t_us: int) -> list:
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            return [(peer, self.value_msg(d.name)) for d in self.store.defs]
        if t == "PARAM_REQUEST_READ":
            name = _name(msg.param_id)
            if msg.param_index >= 0:
                if msg.param_index >= len(self.store.defs):
                    return [(peer, statustext(f"param index {msg.param_index} out of range", WARNING))]
                return [(peer, self.value_msg(self.store.defs[msg.param_index].name))]
            if name in self.store:
                return [(peer, self.value_msg(name))]
            return [(peer, statustext(f"param {name}: no such parameter", WARNING))]
        if t == "PARAM_SET":
            name = _name(msg.param_id)
            value = decode_wire_value(msg.param_value, msg.param_type)
            result, reason = self.store.set(name, value)
            if result is SetResult.OK:
                return [(ALL, self.value_msg(name))]
            self.rejected += 1
            out = [(peer, m) for m in statustexts(f"rejected {reason}", WARNING)]
            if name in self.store:
                out.insert(0, (peer, self.value_msg(name)))
            return out
        return []

    def changed_msgs(self, name: str) -> list:
        """PARAM_VALUE for every link after a change made by the vehicle itself."""
        return [(ALL, self.value_msg(name))] if name in self.store else []


def _name(param_id) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", "replace")
    return param_id.split("\x00", 1)[0]
