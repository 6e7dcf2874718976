"""Mission microservice: upload, download, current item, clear; persisted; sans-I/O.

https://mavlink.io/en/services/mission.html, as PX4 does it (interfaces.md 4):

Upload (GCS -> vehicle)
    MISSION_COUNT -> the vehicle asks for each item with MISSION_REQUEST_INT
    -> MISSION_ITEM_INT / MISSION_ITEM -> after the last one MISSION_ACK.
    Clients differ in which request they answer: MAVProxy answers only the
    legacy MISSION_REQUEST (with MISSION_ITEM_INT), MAVSDK answers a legacy
    request with MISSION_ACK UNSUPPORTED ("use INT").  So while a client has
    not answered, each retry switches the request kind; an UNSUPPORTED ACK to a
    legacy request switches back to INT at once; the kind a client answered is
    kept for the rest of the transfer and for its next upload.  The
    vehicle drives the transfer: a request not answered within ``retry_us``
    is sent again, ``max_retries`` times, then the transfer is cancelled
    (MISSION_ACK OPERATION_CANCELLED and a STATUSTEXT).  Every item is checked
    as it arrives; the first bad one ends the transfer with its MAV_MISSION_*
    code (UNSUPPORTED command, UNSUPPORTED_FRAME, INVALID_PARAMn,
    INVALID_PARAM5_X / 6_Y / 7 for coordinates out of range).  The new list
    replaces the old one only when complete and valid (also in flight), so
    the navigator never sees half a mission.  A count above ``max_items`` is
    NO_SPACE; a second ground station starting an upload while one runs is
    DENIED; an item outside the announced count is INVALID_SEQUENCE.

Download (vehicle -> GCS)
    MISSION_REQUEST_LIST -> MISSION_COUNT (sent again until the first request
    arrives) -> MISSION_REQUEST_INT / MISSION_REQUEST -> the item from the list
    as it was when the download started -> the ground station's MISSION_ACK.

Fence and rally (MAV_MISSION_TYPE_FENCE / RALLY) are answered
MAV_MISSION_UNSUPPORTED.  seq 0 is the first real item (PX4; no home item).
"""
from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from link.mavlink import mavlink

from . import persist, validate
from .base import ALL, WARNING, Peer, statustext, statustexts
from .fast_pack import fast
from .mission_items import (DO_JUMP, FRAME_MISSION, FRAME_NORMALISE, HERE_ALLOWED, POSITION_COMMANDS,
                            SUPPORTED_COMMANDS, MissionItem)

log = logging.getLogger(__name__)

MISSION_FILE = "mission.json"
TYPE_MISSION = mavlink.MAV_MISSION_TYPE_MISSION
R = mavlink  # MAV_MISSION_* result codes live on the dialect module

# MISSION_STATE (MISSION_CURRENT.mission_state)
STATE_NO_MISSION, STATE_NOT_STARTED, STATE_ACTIVE, STATE_PAUSED, STATE_COMPLETE = 1, 2, 3, 4, 5

_MISSION_CURRENT = fast(mavlink.MAVLink_mission_current_message)     # streamed at 1 Hz


@dataclass
class _Upload:
    peer: Peer
    count: int
    items: list = field(default_factory=list)
    use_int: bool = True        # ask with MISSION_REQUEST_INT (else legacy MISSION_REQUEST)
    confirmed: bool = False     # the client has answered that kind of request in this transfer
    last_tx_us: int = 0
    retries: int = 0


@dataclass
class _Download:
    peer: Peer
    items: tuple
    last_tx_us: int = 0
    retries: int = 0
    requested: bool = False


def check_item(item: MissionItem, count: int | None = None, limits: validate.Limits | None = None) -> int:
    """The MAV_MISSION_* result for one item (ACCEPTED if good).  ``count`` enables DO_JUMP target checks."""
    return check_item_reason(item, count, limits)[0]


def check_item_reason(item: MissionItem, count: int | None = None,
                      limits: validate.Limits | None = None) -> tuple[int, str | None]:
    """``(MAV_MISSION result, reason)``: the command and frame here, every number in :mod:`validate`."""
    if item.command not in SUPPORTED_COMMANDS:
        return R.MAV_MISSION_UNSUPPORTED, f"item {item.seq}: command {item.command} not supported"
    if item.command in POSITION_COMMANDS:
        if item.frame not in FRAME_NORMALISE:
            return R.MAV_MISSION_UNSUPPORTED_FRAME, f"item {item.seq}: frame {item.frame} not supported"
        if math.isnan(item.lat_deg) and item.command not in HERE_ALLOWED:
            return R.MAV_MISSION_INVALID_PARAM5_X, f"item {item.seq}: x/y (position) missing"
    result, reason = validate.check_mission_item(item, limits)
    if result != R.MAV_MISSION_ACCEPTED:
        return result, reason
    if item.command == DO_JUMP:
        p1 = item.param1
        if p1 == item.seq or (count is not None and p1 >= count):
            return R.MAV_MISSION_INVALID_PARAM1, f"item {item.seq} DO_JUMP: param1 (target) {p1:g} not in the mission"
    return R.MAV_MISSION_ACCEPTED, None


INT32_MAX = 2**31 - 1


def item_from_msg(msg) -> MissionItem:
    """A :class:`MissionItem` from MISSION_ITEM_INT (degE7) or legacy MISSION_ITEM (degrees)."""
    if msg.get_type() == "MISSION_ITEM_INT":
        lat, lon = msg.x / 1e7, msg.y / 1e7
        # 0, 0 or INT32_MAX ("not set" in MISSION_ITEM_INT's x/y, the integer NaN) = here
        zero = (msg.x == 0 and msg.y == 0) or msg.x == INT32_MAX or msg.y == INT32_MAX
    else:
        lat, lon = float(msg.x), float(msg.y)
        zero = lat == 0.0 and lon == 0.0
    cmd = msg.command
    if cmd in POSITION_COMMANDS:
        frame = FRAME_NORMALISE.get(msg.frame, msg.frame)
        if cmd in HERE_ALLOWED and (zero or math.isnan(lat) or math.isnan(lon)):
            lat = lon = math.nan
        alt = float(msg.z)
    else:
        frame, lat, lon, alt = FRAME_MISSION, math.nan, math.nan, math.nan
    return MissionItem(seq=msg.seq, command=cmd, frame=frame, param1=msg.param1, param2=msg.param2,
                       param3=msg.param3, param4=msg.param4, lat_deg=lat, lon_deg=lon, alt_m=alt,
                       autocontinue=bool(msg.autocontinue))


def item_to_msg(item: MissionItem, peer: Peer, current: bool, use_int: bool):
    lat = 0.0 if math.isnan(item.lat_deg) else item.lat_deg
    lon = 0.0 if math.isnan(item.lon_deg) else item.lon_deg
    if use_int:
        return mavlink.MAVLink_mission_item_int_message(
            peer.system_id, peer.component_id, item.seq, item.frame, item.command, int(current),
            int(item.autocontinue), item.param1, item.param2, item.param3, item.param4,
            int(round(lat * 1e7)), int(round(lon * 1e7)), item.alt_m, TYPE_MISSION)
    return mavlink.MAVLink_mission_item_message(
        peer.system_id, peer.component_id, item.seq, item.frame, item.command, int(current),
        int(item.autocontinue), item.param1, item.param2, item.param3, item.param4,
        lat, lon, item.alt_m, TYPE_MISSION)


class MissionService:
    """The vehicle's mission list and the MAVLink mission protocol around it.

    Parameters
    ----------
    path : JSON file for the accepted mission (``work_dir / "mission.json"``), or None.
    max_items : larger uploads are refused with MAV_MISSION_NO_SPACE.
    retry_us, max_retries : vehicle-side timeout per request and how often it is repeated.

    The navigator reads :attr:`items` (a tuple of :class:`MissionItem`) and
    :attr:`current`, subscribes with :meth:`subscribe` (``cb(items)`` after an
    upload or clear is applied) and :meth:`subscribe_current` (``cb(seq)``
    after MISSION_SET_CURRENT), and reports progress with :meth:`set_current`
    and :meth:`item_reached`, whose returned messages go to every link.
    """

    MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
                "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_SET_CURRENT",
                "MISSION_CLEAR_ALL")

    def __init__(self, path: str | os.PathLike | None = None, max_items: int = 500,
                 retry_us: int = 500_000, max_retries: int = 6,
                 limits: Callable[[], validate.Limits] | None = None):
        self.path = Path(path) if path is not None else None
        self.limits = limits or validate.Limits
        self.max_items = max_items
        self.retry_us = retry_us
        self.max_retries = max_retries
        self.items: tuple[MissionItem, ...] = ()
        self.current = 0
        self._upload: _Upload | None = None
        self._done: tuple[Peer, int] | None = None     # last completed upload, to re-ACK a repeated last item
        self._downloads: dict[tuple, _Download] = {}
        self._prefers_int: dict[tuple, bool] = {}      # per peer: which request kind it answered last
        self._subs: list[Callable[[tuple], None]] = []
        self._cur_subs: list[Callable[[int], None]] = []
        self.load_warnings: list[str] = []
        self.load()

    # -- observers -----------------------------------------------------------------
    def subscribe(self, cb: Callable[[tuple], None]) -> None:
        self._subs.append(cb)

    def subscribe_current(self, cb: Callable[[int], None]) -> None:
        self._cur_subs.append(cb)

    @property
    def busy(self) -> bool:
        return self._upload is not None

    @property
    def idle(self) -> bool:
        """No transfer for :meth:`tick` to retry or time out."""
        return self._upload is None and not self._downloads

    # -- persistence -----------------------------------------------------------------
    def save(self) -> None:
        if self.path is not None:
            persist.atomic_write_json(self.path, {"format": "minirotor-mission", "version": 1,
                                                  "current": self.current,
                                                  "items": [i.to_dict() for i in self.items]})

    def load(self) -> None:
        if self.path is None:
            return
        persist.clean_stale(self.path)
        try:
            data = persist.read_json(self.path)
            if data is None:
                return
            items = tuple(MissionItem.from_dict({k: persist.as_float(v) if k not in ("autocontinue",) else v
                                                 for k, v in d.items()}) for d in data["items"])
        except (ValueError, KeyError, TypeError, OSError) as exc:
            self.load_warnings.append(f"{self.path.name}: unreadable ({exc}); starting with no mission")
            return
        bad = [i.seq for n, i in enumerate(items) if i.seq != n or check_item(i, len(items)) != R.MAV_MISSION_ACCEPTED]
        if bad:
            self.load_warnings.append(f"{self.path.name}: invalid items {bad}; starting with no mission")
            return
        self.items = items
        cur = int(data.get("current", 0))
        self.current = cur if 0 <= cur < len(items) else 0

    # -- applying ------------------------------------------------------------------------
    def replace(self, items: tuple[MissionItem, ...]) -> None:
        """Make ``items`` the mission (atomically, persisted) and tell the subscribers."""
        self.items = tuple(items)
        self.current = 0
        self.save()
        for cb in list(self._subs):
            cb(self.items)

    def set_current(self, seq: int, notify: bool = False) -> list:
        """Move to ``seq``; MISSION_CURRENT to every link.

        The navigator calls this as it moves on (``notify=False``); a ground
        station's MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT uses
        ``notify=True`` so that the navigator's :meth:`subscribe_current`
        callbacks hear of the jump.
        """
        if 0 <= seq < max(1, len(self.items)):
            self.current = seq
            if notify:
                for cb in list(self._cur_subs):
                    cb(self.current)
        return [(ALL, self.current_msg())]

    def current_msg(self, mission_state: int | None = None, in_mission_mode: bool = False):
        if mission_state is None:
            mission_state = STATE_NO_MISSION if not self.items else STATE_NOT_STARTED
        return _MISSION_CURRENT(self.current, len(self.items), mission_state, int(in_mission_mode))

    def item_reached(self, seq: int) -> list:
        """MISSION_ITEM_REACHED for every link (MAVSDK calls a mission finished on the last one)."""
        return [(ALL, mavlink.MAVLink_mission_item_reached_message(seq))]

    # -- protocol --------------------------------------------------------------------------
    def _ack(self, peer: Peer, result: int, mission_type: int = TYPE_MISSION):
        return (peer, mavlink.MAVLink_mission_ack_message(peer.system_id, peer.component_id, result,
                                                          mission_type))

    def _request(self, up: _Upload, t_us: int):
        seq = len(up.items)
        up.last_tx_us = t_us
        cls = mavlink.MAVLink_mission_request_int_message if up.use_int else mavlink.MAVLink_mission_request_message
        return (up.peer, cls(up.peer.system_id, up.peer.component_id, seq, TYPE_MISSION))

    def _count(self, dl: _Download, t_us: int):
        dl.last_tx_us = t_us
        return (dl.peer, mavlink.MAVLink_mission_count_message(dl.peer.system_id, dl.peer.component_id,
                                                               len(dl.items), TYPE_MISSION))

    @staticmethod
    def _key(p: Peer) -> tuple:
        return (p.link_id, p.system_id, p.component_id)

    @staticmethod
    def _same(a: Peer, b: Peer) -> bool:
        return (a.link_id, a.system_id, a.component_id) == (b.link_id, b.system_id, b.component_id)

    def handle(self, msg, peer: Peer, t_us: int) -> list:
        t = msg.get_type()
        mtype = getattr(msg, "mission_type", TYPE_MISSION)
        if t in ("MISSION_COUNT", "MISSION_REQUEST_LIST", "MISSION_CLEAR_ALL", "MISSION_ITEM_INT",
                 "MISSION_ITEM", "MISSION_REQUEST_INT", "MISSION_REQUEST") and mtype != TYPE_MISSION:
            if not (t == "MISSION_CLEAR_ALL" and mtype == mavlink.MAV_MISSION_TYPE_ALL):
                return [self._ack(peer, R.MAV_MISSION_UNSUPPORTED, mtype)]
        if t == "MISSION_COUNT":
            return self._on_count(msg, peer, t_us)
        if t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(msg, peer, t_us)
        if t == "MISSION_REQUEST_LIST":
            dl = _Download(peer, self.items)
            self._downloads[(peer.link_id, peer.system_id, peer.component_id)] = dl
            return [self._count(dl, t_us)]
        if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            key = (peer.link_id, peer.system_id, peer.component_id)
            dl = self._downloads.get(key)
            items = dl.items if dl is not None else self.items
            if dl is not None:
                dl.requested, dl.last_tx_us, dl.retries = True, t_us, 0
            if not 0 <= msg.seq < len(items):
                self._downloads.pop(key, None)
                return [self._ack(peer, R.MAV_MISSION_INVALID_SEQUENCE)]
            return [(peer, item_to_msg(items[msg.seq], peer, msg.seq == self.current,
                                       t == "MISSION_REQUEST_INT"))]
        if t == "MISSION_ACK":
            self._downloads.pop((peer.link_id, peer.system_id, peer.component_id), None)
            up = self._upload
            if up is not None and self._same(up.peer, peer):
                if msg.type == R.MAV_MISSION_UNSUPPORTED and not up.use_int:
                    # MAVSDK's answer to a legacy MISSION_REQUEST: "ask me with MISSION_REQUEST_INT"
                    up.use_int, up.confirmed = True, True
                    return [self._request(up, t_us)]
                self._upload = None      # the ground station cancelled its upload
            return []
        if t == "MISSION_SET_CURRENT":
            if not 0 <= msg.seq < len(self.items):
                return [(peer, statustext(f"mission: no item {msg.seq}", WARNING)), (peer, self.current_msg())]
            return self.set_current(msg.seq, notify=True)
        if t == "MISSION_CLEAR_ALL":
            self._upload = None
            self.replace(())
            return [self._ack(peer, R.MAV_MISSION_ACCEPTED, mtype)]
        return []

    def _on_count(self, msg, peer: Peer, t_us: int) -> list:
        up = self._upload
        if up is not None and not self._same(up.peer, peer):
            return [self._ack(peer, R.MAV_MISSION_DENIED)]
        if up is not None and up.count == msg.count and up.items:
            # the client repeats its COUNT (it missed our request): go on where we are, do not restart
            return [self._request(up, t_us)]
        self._done = None
        if msg.count > self.max_items:
            self._upload = None
            return [self._ack(peer, R.MAV_MISSION_NO_SPACE)]
        if msg.count == 0:
            self._upload = None
            self.replace(())
            return [self._ack(peer, R.MAV_MISSION_ACCEPTED)]
        self._upload = _Upload(peer, msg.count, use_int=self._prefers_int.get(self._key(peer), True))
        return [self._request(self._upload, t_us)]

    def _on_item(self, msg, peer: Peer, t_us: int) -> list:
        up = self._upload
        if up is None or not self._same(up.peer, peer):
            if self._done is not None and self._same(self._done[0], peer) and msg.seq == self._done[1] - 1:
                return [self._ack(peer, R.MAV_MISSION_ACCEPTED)]   # our final ACK was lost
            if up is None:
                return [self._ack(peer, R.MAV_MISSION_DENIED)]     # no upload in progress
            return [self._ack(peer, R.MAV_MISSION_DENIED)]
        up.confirmed = True                       # whatever item type it sends, it answers this request type
        self._prefers_int[self._key(peer)] = up.use_int
        expected = len(up.items)
        if msg.seq >= up.count:
            self._upload = None
            return [self._ack(peer, R.MAV_MISSION_INVALID_SEQUENCE)]
        if msg.seq != expected:
            # a duplicate (a late answer to a retried request) or an early item: ignore it, the retry
            # timer covers a real loss; asking again here would double every later request
            return []
        item = item_from_msg(msg)
        result, reason = check_item_reason(item, up.count, self.limits())
        if result != R.MAV_MISSION_ACCEPTED:
            self._upload = None
            return [self._ack(peer, result)] + [
                (peer, m) for m in statustexts(f"mission {reason} ({_result_name(result)})", WARNING)]
        up.items.append(item)
        up.retries = 0
        if len(up.items) < up.count:
            return [self._request(up, t_us)]
        self._upload = None
        self._done = (peer, up.count)
        self.replace(tuple(up.items))
        return [self._ack(peer, R.MAV_MISSION_ACCEPTED), (ALL, self.current_msg())]

    def tick(self, t_us: int) -> list:
        """Vehicle-side retries and timeouts; call often (every loop)."""
        out = []
        up = self._upload
        if up is not None and t_us - up.last_tx_us >= self.retry_us:
            if up.retries >= self.max_retries:
                self._upload = None
                out += [self._ack(up.peer, R.MAV_MISSION_OPERATION_CANCELLED),
                        # every ground station: the others may be showing the mission that was not replaced
                        (ALL, statustext("mission upload timed out; mission unchanged", WARNING))]
            else:
                up.retries += 1
                if not up.confirmed:
                    up.use_int = not up.use_int       # no answer to this kind yet: try the other one
                out.append(self._request(up, t_us))
        for key, dl in list(self._downloads.items()):
            idle_us = t_us - dl.last_tx_us
            if dl.requested or not dl.items:
                if idle_us >= self.retry_us * (self.max_retries + 1) or not dl.items:
                    del self._downloads[key]          # finished without an ACK, or the GCS vanished
            elif idle_us >= self.retry_us:
                if dl.retries >= self.max_retries:
                    del self._downloads[key]
                else:
                    dl.retries += 1
                    out.append(self._count(dl, t_us))
        return out


def _result_name(code: int) -> str:
    e = mavlink.enums["MAV_MISSION_RESULT"].get(code)
    return e.name.removeprefix("MAV_MISSION_") if e is not None else str(code)

