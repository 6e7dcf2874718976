"""Small services: TIMESYNC and PING echoes, MAVLink FTP refused with a NAK, operator inputs, GCS heartbeats.

* TIMESYNC (tc1 = 0) is answered with ``tc1`` = our time in ns and ``ts1`` echoed; PING
  (target 0) is echoed back addressed to its sender.
* FILE_TRANSFER_PROTOCOL gets a NAK (FileNotFound for open/list, UnknownCommand
  otherwise) so MAVProxy falls back to the parameter protocol at once.
* MANUAL_CONTROL, RC_CHANNELS_OVERRIDE and SET_POSITION_TARGET_LOCAL_NED /
  _GLOBAL_INT are checked by :mod:`validate`, decoded into frozen dataclasses
  (:mod:`vehicle_port`) and handed to the vehicle port; they have no reply.
  A refused one is dropped with a STATUSTEXT naming the field (at most one per
  message type and second, since setpoints stream).  An override is also stick
  input: :mod:`autopilot.services.sticks` maps it to the ManualControl the
  vehicle flies by, and times it out (sticks centre, then the RC failsafe).
  A position target while in ArduCopter's GUIDED (AUTO.LOITER here, in the
  air) switches to OFFBOARD, which flies it.
* SET_ATTITUDE_TARGET is refused with a STATUSTEXT (no attitude offboard here).
* :class:`GcsTracker` keeps when each link last saw a ground-station
  HEARTBEAT, for the vehicle's GCS-loss failsafe (in the time passed in).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Hashable

from link.mavlink import mavlink

from . import modes, validate
from .base import ALL, WARNING, Peer, statustexts
from .sticks import RcSticks
from .vehicle_port import ManualControl, PositionTarget, RcOverride, VehiclePort, VehicleSnapshot

FTP_OPCODE_NAK = 129
FTP_ERR_FAIL, FTP_ERR_UNKNOWN_COMMAND, FTP_ERR_FILE_NOT_FOUND = 1, 7, 10
FTP_OPEN_OR_LIST = {3, 4, 6, 11, 14}     # ListDirectory, OpenFileRO, CreateFile, OpenFileWO, ... CalcFileCRC32
INT16_MAX = 0x7FFF
UINT16_MAX = 0xFFFF


def timesync_reply(msg, t_us: int):
    """TIMESYNC request (tc1 == 0) -> reply, else None (a reply to someone's request)."""
    if msg.tc1 != 0:
        return None
    return mavlink.MAVLink_timesync_message(int(t_us) * 1000, msg.ts1)


def ping_reply(msg, peer: Peer):
    if msg.target_system != 0:
        return None
    return mavlink.MAVLink_ping_message(msg.time_usec, msg.seq, peer.system_id, peer.component_id)


def ftp_nak(msg, peer: Peer):
    p = bytes(msg.payload)
    if len(p) < 12:
        p = p + bytes(12 - len(p))
    seq = int.from_bytes(p[0:2], "little")
    session, opcode = p[2], p[3]
    err = FTP_ERR_FILE_NOT_FOUND if opcode in FTP_OPEN_OR_LIST else (FTP_ERR_UNKNOWN_COMMAND if opcode > 1 else FTP_ERR_FAIL)
    reply = bytearray(251)
    reply[0:2] = ((seq + 1) & 0xFFFF).to_bytes(2, "little")
    reply[2], reply[3], reply[4], reply[5] = session, FTP_OPCODE_NAK, 1, opcode
    reply[12] = err
    return mavlink.MAVLink_file_transfer_protocol_message(0, peer.system_id, peer.component_id, list(reply))


def _axis(v: int, scale: float = 1000.0) -> float:
    return math.nan if v == INT16_MAX else v / scale


def manual_control(msg, t_us: int, source: int) -> ManualControl:
    return ManualControl(t_us, _axis(msg.x), _axis(msg.y), _axis(msg.z), _axis(msg.r), msg.buttons, source)


def rc_override(msg, t_us: int, source: int) -> RcOverride:
    ch = []
    for i in range(1, 19):
        v = getattr(msg, f"chan{i}_raw")
        ignore = (0, UINT16_MAX) if i <= 8 else (0, UINT16_MAX, UINT16_MAX - 1)
        ch.append(None if v in ignore else int(v))
    return RcOverride(t_us, tuple(ch), source)


def _masked(vals, mask: int, bits) -> tuple | None:
    out = tuple(math.nan if mask & b else float(v) for v, b in zip(vals, bits))
    return None if all(math.isnan(v) for v in out) else out


def position_target(msg, t_us: int, source: int) -> PositionTarget:
    m = msg.type_mask
    is_global = msg.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"
    pos = (msg.lat_int / 1e7, msg.lon_int / 1e7, msg.alt) if is_global else (msg.x, msg.y, msg.z)
    return PositionTarget(
        t_us=t_us, is_global=is_global, frame=msg.coordinate_frame,
        position=_masked(pos, m, (1, 2, 4)),
        velocity_m_s=_masked((msg.vx, msg.vy, msg.vz), m, (8, 16, 32)),
        accel_m_s2=_masked((msg.afx, msg.afy, msg.afz), m, (64, 128, 256)),
        yaw_rad=None if m & 1024 or math.isnan(msg.yaw) else float(msg.yaw),
        yaw_rate_rad_s=None if m & 2048 or math.isnan(msg.yaw_rate) else float(msg.yaw_rate),
        type_mask=m, source_system=source)


class GcsTracker:
    """Last ground-station HEARTBEAT time per link (MAV_TYPE_GCS senders only)."""

    def __init__(self):
        self.last_seen_us: dict[Hashable, int] = {}
        self.systems: dict[Hashable, set[int]] = {}

    def heard(self, msg, peer: Peer, t_us: int) -> None:
        if msg.type == mavlink.MAV_TYPE_GCS:
            self.last_seen_us[peer.link_id] = t_us
            self.systems.setdefault(peer.link_id, set()).add(peer.system_id)

    def last_heartbeat_us(self) -> int | None:
        """The most recent GCS heartbeat on any link, or None if none was ever heard."""
        return max(self.last_seen_us.values(), default=None)

    def lost(self, now_us: int, timeout_us: int) -> bool:
        """True once a GCS was heard and none has been for ``timeout_us`` (never before the first one)."""
        last = self.last_heartbeat_us()
        return last is not None and now_us - last > timeout_us


class MiscService:
    MESSAGES = ("TIMESYNC", "PING", "FILE_TRANSFER_PROTOCOL", "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE",
                "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET", "HEARTBEAT")

    TEXT_EVERY_US = 1_000_000

    def __init__(self, port: VehiclePort, limits: Callable[[], validate.Limits] | None = None,
                 params=None, snapshot=None, guided=None):
        self.port = port
        self.gcs = GcsTracker()
        self.limits = limits or validate.Limits
        self.refused = 0
        self._last_text_us: dict[str, int] = {}
        self.rc = RcSticks(params if params is not None else {})
        self.snapshot = snapshot or VehicleSnapshot
        self.guided = guided or (lambda: False)

    def _refuse(self, t: str, refusal: validate.Refusal, peer: Peer, t_us: int) -> list:
        self.refused += 1
        last = self._last_text_us.get(t)
        if last is not None and 0 <= t_us - last < self.TEXT_EVERY_US:
            return []
        self._last_text_us[t] = t_us
        return [(peer, m) for m in statustexts(f"refused {refusal.text}", WARNING)]

    @property
    def idle(self) -> bool:
        """Nothing for :meth:`tick` to time out (RcSticks.idle)."""
        return self.rc.idle

    def tick(self, t_us: int) -> list:
        """The override's timeout and the RC failsafe (see :mod:`autopilot.services.sticks`)."""
        if self.rc.last_us is None:           # no stick input ever: nothing to time out (every tick, 60 Hz)
            return []
        s = self.snapshot()
        m = modes.decode(s.custom_mode)
        act = self.rc.tick(t_us, m.name if m is not None else None, s.armed,
                           s.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR)
        out = []
        if act.sticks is not None:
            self.port.manual_control(act.sticks)
        if act.failsafe is not None:
            result = self.port.land() if act.failsafe == "land" else self.port.rtl()
            if isinstance(result, tuple) and result[0] != mavlink.MAV_RESULT_ACCEPTED and result[1]:
                out += [(ALL, m) for m in statustexts(result[1], WARNING)]
        if act.text is not None:
            out = [(ALL, m) for m in statustexts(act.text, WARNING)] + out
        return out

    def handle(self, msg, peer: Peer, t_us: int) -> list:
        t = msg.get_type()
        if t == "HEARTBEAT":
            self.gcs.heard(msg, peer, t_us)
        elif t == "TIMESYNC":
            r = timesync_reply(msg, t_us)
            return [(peer, r)] if r is not None else []
        elif t == "PING":
            r = ping_reply(msg, peer)
            return [(peer, r)] if r is not None else []
        elif t == "FILE_TRANSFER_PROTOCOL":
            return [(peer, ftp_nak(msg, peer))]
        elif t == "SET_ATTITUDE_TARGET":           # no attitude offboard here: said, not silently dropped
            return self._refuse(t, validate.Refusal("type_mask", "SET_ATTITUDE_TARGET: not supported; fly OFFBOARD "
                                                    "with SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT"), peer, t_us)
        elif t in validate.MESSAGES and (r := validate.check_message(msg, self.limits())) is not None:
            return self._refuse(t, r, peer, t_us)
        elif t == "MANUAL_CONTROL":
            self.port.manual_control(manual_control(msg, t_us, peer.system_id))
        elif t == "RC_CHANNELS_OVERRIDE":
            rc = rc_override(msg, t_us, peer.system_id)
            self.port.rc_override(rc)
            self.port.manual_control(self.rc.on_override(rc))
        elif t in ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"):
            self.port.position_target(position_target(msg, t_us, peer.system_id))
            s = self.snapshot()
            if self.guided() and s.custom_mode == int(modes.Mode.AUTO_LOITER) \
                    and s.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR:
                self.port.set_mode(int(modes.Mode.OFFBOARD))       # GUIDED flies position targets
        return []
