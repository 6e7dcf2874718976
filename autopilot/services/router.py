"""GroundServices: the one object the autopilot process owns for all its ground-station links.

Sans-I/O: it never touches a socket or reads a clock.  The I/O adapter calls

* ``receive(link_id, data, t_us, addr=None, stream=False)`` with every datagram /
  TCP chunk, or ``handle(msg, link_id, t_us, addr=None)`` with decoded messages,
  and sends the returned :class:`Outgoing` records (``encode(out)`` gives the
  bytes, packed by the link's own codec: MAVLink 2, our system/component id,
  per-link sequence numbers and optional signing);
* ``tick(t_us, snapshot)`` every loop (at least at the fastest stream rate,
  12 Hz) for streams, mission retries/timeouts and parameter changes made by
  the vehicle.

Replies go to the link and the address the request came from; events
(parameter changes, mission progress, STATUSTEXT) go to every link.
"""
from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from link.hil_codec import reframe
from link.mavlink import mavlink, new_codec, parse_datagram

from . import modes, signing, telemetry, validate
from .base import ALL, INFO, WARNING, Outgoing, Peer, statustext, statustexts, targets_us
from .commands import CommandService
from .hold import SimHold
from .misc import MiscService
from .mission import STATE_ACTIVE, MissionService, MISSION_FILE
from .params import PARAM_FILE, ParamService, ParamStore
from .vehicle_port import VehiclePort, VehicleSnapshot

log = logging.getLogger(__name__)

HELD_BEAT = (mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_SYS_STATUS)
NVF_RATE_PARAM = "TLM_NVF_HZ"      # NAMED_VALUE_FLOAT default rate, if the table has it


@dataclass
class LinkStats:
    datagrams: int = 0
    messages: int = 0
    bad: int = 0              # mis-CRC'd, truncated, unknown or random bytes (counted, ignored)
    not_for_us: int = 0       # addressed to another system / component
    unsigned_rejected: int = 0
    sent: int = 0


@dataclass
class _Link:
    codec: object
    stats: LinkStats = field(default_factory=LinkStats)
    allow_setup_signing: bool = False


class GroundServices:
    """All ground-station microservices behind several links.

    Parameters
    ----------
    port : the vehicle (:class:`autopilot.services.vehicle_port.VehiclePort`).
    system_id, component_id : ours (1 + instance, 1).
    work_dir : where ``params.json`` and ``mission.json`` live (None = nothing persisted).
    params : an existing :class:`ParamStore` (else one is made from ``autopilot.params.PARAMS``
        in ``work_dir``, with defaults overlaid from ``parm_file``).
    named_values : which NAMED_VALUE_FLOAT names to stream (a predicate or a collection; None = all).
    mission_retry_us, mission_max_retries : vehicle-side mission transfer timeouts.
    stream_hz : default rates to change, ``{msg_id: hz}`` (0 = off).
    allow_unsigned, signing_timestamp : for a signing key kept in ``work_dir`` (:mod:`.signing`): accept
        unsigned input too; the signing timestamp to start from (the process's wall clock).
    """

    def __init__(self, port: VehiclePort, *, system_id: int = 1, component_id: int = 1,
                 work_dir: str | os.PathLike | None = None, params: ParamStore | None = None,
                 parm_file: str | os.PathLike | None = None,
                 named_values: Callable[[str], bool] | Iterable[str] | None = None,
                 mission_retry_us: int = 500_000, mission_max_retries: int = 6,
                 stream_hz: dict[int, float] | None = None, allow_unsigned: bool = False,
                 signing_timestamp: int = 0):
        self.port = port
        self.system_id, self.component_id = system_id, component_id
        wd = Path(work_dir) if work_dir is not None else None
        if params is None:
            params = ParamStore.in_work_dir(wd, parm_file=parm_file) if wd is not None else ParamStore()
        self.params = params
        self.param_service = ParamService(params)
        self.mission = MissionService(wd / MISSION_FILE if wd is not None else None,
                                      retry_us=mission_retry_us, max_retries=mission_max_retries,
                                      limits=self.limits)
        self.streams = telemetry.StreamScheduler(stream_hz)
        self.snapshot = VehicleSnapshot()
        self.hold = SimHold()          # the script lockstep: the I/O edge consults it per sample
        self.commands = CommandService(port, system_id, params=params, mission=self.mission,
                                       streams=self.streams, snapshot=lambda: self.snapshot,
                                       build=self._build_requested, hold=self.hold)
        self.misc = MiscService(port, limits=self.limits, params=params, snapshot=lambda: self.snapshot,
                                guided=lambda: self.commands.guided)
        if named_values is None or callable(named_values):
            self._nvf_filter = named_values
        else:
            allowed = frozenset(named_values)
            self._nvf_filter = allowed.__contains__
        self.links: dict[Hashable, _Link] = {}
        self._packed: dict[int, object] = {}      # id -> message pymavlink packed since the last tick (encode)
        self._pending_params: list[str] = []
        self._pending_out: list[tuple] = []
        self._last_beat: dict[int, list] = {}
        params.subscribe(self._param_changed)
        if NVF_RATE_PARAM in params:
            self.streams.set_default(mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, params[NVF_RATE_PARAM])
        self._routes: dict[str, Callable] = {}
        for svc in (self.param_service, self.mission, self.commands, self.misc):
            for name in svc.MESSAGES:
                self._routes[name] = svc.handle
        self._signing: tuple | None = None
        self._work_dir = wd
        key_warning = None
        if wd is not None:                       # a key set by SETUP_SIGNING before a restart
            key, key_warning = signing.load(wd)
            if key is not None:
                self.enable_signing(key, allow_unsigned=allow_unsigned, initial_timestamp=signing_timestamp)
        for w in list(params.load_warnings) + list(self.mission.load_warnings) + [key_warning] * bool(key_warning):
            self._pending_out += [(ALL, m) for m in statustexts(w, WARNING)]   # told on the first tick

    # -- links -----------------------------------------------------------------------------
    def add_link(self, link_id: Hashable, *, allow_setup_signing: bool = False) -> None:
        """Register a link (streams start on the next tick).  Links that send first are added by themselves."""
        if link_id not in self.links:
            codec = new_codec(self.system_id, self.component_id)
            self.links[link_id] = _Link(codec, allow_setup_signing=allow_setup_signing)
            if self._signing is not None:
                self._setup_codec_signing(codec, *self._signing)
            self.streams.add_link(link_id)

    def remove_link(self, link_id: Hashable) -> None:
        self.links.pop(link_id, None)
        self.streams.remove_link(link_id)

    def stats(self, link_id: Hashable) -> LinkStats:
        return self.links[link_id].stats

    # -- bytes in / out ---------------------------------------------------------------------
    def receive(self, link_id: Hashable, data: bytes, t_us: int, addr=None, stream: bool = False,
                transfer_us: int | None = None) -> list[Outgoing]:
        """Decode a datagram (``stream=True`` for TCP chunks) and handle every good message in it.

        ``transfer_us``: the time base for mission-transfer retries and
        timeouts, if it should differ from ``t_us`` (see :meth:`tick`).
        """
        self.add_link(link_id)
        link = self.links[link_id]
        link.stats.datagrams += 1
        msgs, bad = parse_datagram(link.codec, data, stream=stream)
        link.stats.bad += bad
        out: list[Outgoing] = []
        for m in msgs:
            out += self.handle(m, link_id, t_us, addr, transfer_us)
        return out

    def encode(self, out: Outgoing) -> bytes:
        """The frame for ``out``, packed by its link's codec (its own sequence number, counting up per frame).

        A message that goes to several links in one tick is packed by pymavlink
        once; the other links get it re-framed (link.hil_codec.reframe: new
        header and CRC, the same payload).
        """
        return self._frames(out.link_id, (out.msg,))[0]

    def encode_streams(self, streams: dict[Hashable, list]) -> dict[Hashable, list[bytes]]:
        """:meth:`encode` of each message of :meth:`tick_streams`' streams, link by link, in order: the
        same frames, without an Outgoing each (a hundred a second a link)."""
        return {link_id: self._frames(link_id, msgs) for link_id, msgs in streams.items()}

    def _frames(self, link_id: Hashable, msgs) -> list[bytes]:
        link = self.links[link_id]
        link.stats.sent += len(msgs)
        codec, packed, out = link.codec, self._packed, []
        for msg in msgs:
            data = reframe(msg, codec) if packed.get(id(msg)) is msg else None
            if data is None:
                data = msg.pack(codec)
                if len(packed) > 256:
                    packed.clear()
                packed[id(msg)] = msg
            codec.seq = (codec.seq + 1) & 0xFF
            out.append(data)
        return out

    # -- messages in ------------------------------------------------------------------------------
    def handle(self, msg, link_id: Hashable, t_us: int, addr=None, transfer_us: int | None = None) -> list[Outgoing]:
        """Handle one decoded message; the replies (and any broadcast it causes) are returned now."""
        self.add_link(link_id)
        link = self.links[link_id]
        link.stats.messages += 1
        t = msg.get_type()
        if self._signing is not None and not getattr(msg, "_signed", False) and not self._signing[1]:
            link.stats.unsigned_rejected += 1   # pymavlink normally drops these already
            return []
        peer = Peer(link_id, msg.get_srcSystem(), msg.get_srcComponent(), addr)
        if msg.get_srcSystem() == self.system_id and t != "HEARTBEAT":
            return []      # our own echo (a loop in the network)
        if t == "MANUAL_CONTROL":
            if msg.target not in (0, self.system_id):
                link.stats.not_for_us += 1
                return []
        elif t == "SETUP_SIGNING":
            return self._setup_signing_msg(msg, link, peer)
        elif not targets_us(msg, self.system_id, None if t == "PING" else self.component_id):
            link.stats.not_for_us += 1
            return []
        fn = self._routes.get(t)
        if fn is None:
            return []
        res = fn(msg, peer, t_us if fn != self.mission.handle or transfer_us is None else transfer_us)
        if t == "PARAM_SET":
            name = msg.param_id.split("\x00", 1)[0] if isinstance(msg.param_id, str) else ""
            self._pending_params = [n for n in self._pending_params if n != name]
        return self._route(res, peer)

    def _route(self, res: list, peer: Peer | None = None) -> list[Outgoing]:
        """``(dest, msg)`` pairs -> Outgoing; a broadcast caused by a request reaches the requester's address too."""
        out = []
        for dest, m in res:
            if dest is ALL:
                out += [Outgoing(lid, m, peer.addr if peer is not None and lid == peer.link_id else None)
                        for lid in self.links]
            else:
                out.append(Outgoing(dest.link_id, m, dest.addr))
        return out

    # -- periodic ------------------------------------------------------------------------------------
    def idle(self, t_us: int) -> bool:
        """Nothing for :meth:`tick` to do at ``t_us``: no stream due, nothing queued, no mission transfer or
        stick input to time out, no GUIDED flag to clear.  (The telemetry task runs at up to 60 Hz, for the
        fastest stream a ground station may ask for; at the default rates most of its ticks are idle.)"""
        guided_left = self.commands.guided and modes.decode(self.snapshot.custom_mode) not in modes.GUIDED_FAMILY
        return (t_us < self.streams.next_due_us() and not self._pending_out and not self._pending_params
                and self.mission.idle and self.misc.idle and not guided_left)

    def tick(self, t_us: int, snapshot: VehicleSnapshot | None = None,
             transfer_us: int | None = None, attitude_only: bool = False) -> list[Outgoing]:
        """Streams due now, mission retries and timeouts, PARAM_VALUE for vehicle-made changes, queued events.

        ``t_us`` (simulated time) paces the streams.  Mission transfers time out
        on ``transfer_us`` when given (pass a monotonic wall-clock reading in
        microseconds, the same one as to :meth:`receive`, if a ground station at
        a high speed-up must not see the vehicle give up in a few wall
        milliseconds); otherwise on ``t_us``.

        ``attitude_only``: ``snapshot`` holds the time and the attitude only
        (VehicleEdge.attitude_snapshot, when no stream but
        :data:`telemetry.ATTITUDE_ONLY` is due: ``streams.next_due_us(True)``);
        it builds those streams and is not kept as :attr:`snapshot`.
        """
        out, streams = self.tick_streams(t_us, snapshot, transfer_us, attitude_only)
        new = tuple.__new__
        return out + [new(Outgoing, (link_id, m, None)) for link_id, msgs in streams.items() for m in msgs]

    def tick_streams(self, t_us: int, snapshot: VehicleSnapshot | None = None, transfer_us: int | None = None,
                     attitude_only: bool = False) -> tuple[list[Outgoing], dict[Hashable, list]]:
        """:meth:`tick` with the streams apart: ``(outgoing, {link_id: [message, ...]})``, the streams' messages
        in the order :meth:`tick` gives them after ``outgoing``, for :meth:`encode_streams`."""
        self._packed.clear()          # messages are built afresh from here on
        if snapshot is not None and not attitude_only:
            self.snapshot = snapshot
        s = self.snapshot
        att = snapshot if attitude_only and snapshot is not None else s
        if self.commands.guided and modes.decode(s.custom_mode) not in modes.GUIDED_FAMILY:
            self.commands.guided = False         # the vehicle left GUIDED by itself (failsafe, landing, ...)
        res = self.mission.tick(t_us if transfer_us is None else transfer_us)
        res += self.misc.tick(t_us)
        for name in self._pending_params:
            res += self.param_service.changed_msgs(name)
        self._pending_params = []
        res += self._pending_out
        self._pending_out = []
        cache: dict[int, list] = {}
        streams: dict[Hashable, list] = {}
        for link_id, ids in self.streams.due(t_us).items():
            msgs = streams[link_id] = []
            for msg_id in ids:
                built = cache.get(msg_id)
                if built is None:
                    built = cache[msg_id] = self._build_stream(msg_id, att if msg_id in telemetry.ATTITUDE_ONLY else s)
                msgs += built
        for msg_id in HELD_BEAT:
            if msg_id in cache:
                self._last_beat[msg_id] = cache[msg_id]
        return self._route(res), streams

    def held_heartbeat(self) -> list[Outgoing]:
        """While a script holds time: the last streamed HEARTBEAT and SYS_STATUS again, unchanged.

        They keep a ground station's link alive and show nothing new, so what a
        script sees never depends on when in wall time they happen to arrive.
        """
        empty = VehicleSnapshot()
        msgs = [m for mid in HELD_BEAT for m in (self._last_beat.get(mid) or self._build_stream(mid, empty))]
        return [Outgoing(link_id, m) for link_id in self.links for m in msgs]

    def _build_stream(self, msg_id: int, s: VehicleSnapshot) -> list:
        if msg_id == mavlink.MAVLINK_MSG_ID_MISSION_CURRENT:
            return [self._mission_current(s)]
        if msg_id == mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
            return telemetry.named_value_floats(s, self._nvf_filter)
        b = telemetry.BUILDERS.get(msg_id)
        m = b(s) if b is not None else None
        if m is not None and msg_id == mavlink.MAVLINK_MSG_ID_SIM_STATE:
            # SIM_STATE has no time field: a SYSTEM_TIME just before it dates the truth to its own sample,
            # which may be samples older than this tick (the plant sends it at 30 Hz), so that a log compares
            # the estimate with the truth of the same instant
            return [telemetry.SYSTEM_TIME(0, (s.sim_state_t_us // 1000) & 0xFFFFFFFF), m]
        if m is not None and msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            # "dropped packets on all links (corrupted on reception)": the malformed datagrams counted so far
            m.errors_comm = min(0xFFFF, self.bad_total())
        return [] if m is None else [m]

    def bad_total(self) -> int:
        """Malformed input counted on every link so far (SYS_STATUS.errors_comm, saturating at 65535)."""
        return sum(link.stats.bad for link in self.links.values())

    def _mission_current(self, s: VehicleSnapshot):
        in_mission = s.custom_mode == int(modes.Mode.AUTO_MISSION)
        state = s.mission_state
        if state is None and in_mission and self.mission.items:
            state = STATE_ACTIVE
        return self.mission.current_msg(state, in_mission)

    def _build_requested(self, msg_id: int, p2: float, s: VehicleSnapshot) -> list | None:
        """REQUEST_MESSAGE: the message(s), None when not available now, [] when not supported."""
        if msg_id == mavlink.MAVLINK_MSG_ID_AVAILABLE_MODES:
            idx = 0 if math.isnan(p2) else int(p2)
            return modes.available_modes_msgs(idx) or None
        if msg_id == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
            m = telemetry.home_position(s)
            return None if m is None else [m]
        if msg_id in telemetry.BY_ID:
            msgs = self._build_stream(msg_id, s)
            return msgs or None
        return []    # COMPONENT_METADATA, GIMBAL_...: UNSUPPORTED

    def limits(self) -> validate.Limits:
        """What the validation layer checks against now: the parameters and the latest home."""
        return validate.Limits.of(self.params, self.snapshot)

    # -- events from the vehicle ------------------------------------------------------------------------
    def _param_changed(self, name: str, value: float) -> None:
        if name == NVF_RATE_PARAM:
            self.streams.set_default(mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, value)
        if name not in self._pending_params:
            self._pending_params.append(name)

    def statustext(self, text: str, severity: int = INFO) -> list[Outgoing]:
        """A STATUSTEXT for every link, now (arming refused, failsafe, calibration done...)."""
        return self._route([(ALL, m) for m in statustexts(text, severity)])

    def mission_item_reached(self, seq: int) -> list[Outgoing]:
        return self._route(self.mission.item_reached(seq))

    def mission_set_current(self, seq: int) -> list[Outgoing]:
        """The navigator moved on to item ``seq``: MISSION_CURRENT to every link."""
        return self._route(self.mission.set_current(seq))

    def command_complete(self, command: int, result: int, reason: str | None = None) -> list[Outgoing]:
        """The vehicle finished a command it accepted IN_PROGRESS: the final COMMAND_ACK to its sender."""
        return self._route(self.commands.complete(command, result, reason))

    def hold_due(self, t_us: int, next_t_us: int) -> list[Outgoing]:
        """The script lockstep's final COMMAND_ACK, once the samples up to its hold are processed."""
        return self._route(self.hold.due(t_us, next_t_us))

    def queue(self, outgoing_pairs: list) -> None:
        """Queue ``(ALL | Peer, msg)`` pairs for the next tick (for events raised outside a call)."""
        self._pending_out += outgoing_pairs

    # -- GCS liveness -------------------------------------------------------------------------------------
    def gcs_last_heartbeat_us(self) -> int | None:
        return self.misc.gcs.last_heartbeat_us()

    def gcs_lost(self, now_us: int, timeout_us: int) -> bool:
        return self.misc.gcs.lost(now_us, timeout_us)

    # -- signing ------------------------------------------------------------------------------------------
    def enable_signing(self, secret_key: bytes, *, allow_unsigned: bool = False, initial_timestamp: int = 0) -> None:
        """MAVLink 2 signing on every link (now and later ones); unsigned input is dropped unless ``allow_unsigned``.

        ``initial_timestamp`` is in MAVLink signing units (10 us since 2015-01-01);
        the adapter passes it from its clock (pymavlink itself advances it).
        """
        if len(secret_key) != 32:
            raise ValueError("a MAVLink 2 signing key has 32 bytes")
        self._signing = (bytes(secret_key), allow_unsigned, int(initial_timestamp))
        for link in self.links.values():
            self._setup_codec_signing(link.codec, *self._signing)

    @staticmethod
    def _setup_codec_signing(codec, key: bytes, allow_unsigned: bool, ts: int) -> None:
        codec.signing.secret_key = key
        codec.signing.sign_outgoing = True
        codec.signing.allow_unsigned_callback = (lambda mav, msgid: True) if allow_unsigned else None
        codec.signing.timestamp = max(ts, codec.signing.timestamp)
        codec.signing.link_id = 0

    def _setup_signing_msg(self, msg, link: _Link, peer: Peer) -> list[Outgoing]:
        if not link.allow_setup_signing:
            return self._route([(peer, statustext("SETUP_SIGNING refused on this link", 4))])
        key = bytes(msg.secret_key)
        if not any(key):
            self._signing = None
            for lk in self.links.values():
                lk.codec.signing.secret_key = None
                lk.codec.signing.sign_outgoing = False
            self._keep_key(None)
            return self._route([(peer, statustext("signing disabled", INFO))])
        allow = self._signing[1] if self._signing is not None else False
        self.enable_signing(key, allow_unsigned=allow, initial_timestamp=msg.initial_timestamp)
        self._keep_key(key)
        return self._route([(peer, statustext("signing enabled", INFO))])

    def _keep_key(self, key: bytes | None) -> None:
        """Persist a SETUP_SIGNING key (or its removal) in the work directory (:mod:`.signing`)."""
        if self._work_dir is None:
            return
        try:
            signing.save(self._work_dir, key)
        except OSError as exc:          # signing works on; only the restart would lose it
            self._pending_out += [(ALL, m) for m in statustexts(f"signing key not saved: {exc}", WARNING)]


__all__ = ["GroundServices", "Outgoing", "Peer", "LinkStats", "PARAM_FILE", "MISSION_FILE"]
