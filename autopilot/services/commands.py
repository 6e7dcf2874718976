"""Command microservice: COMMAND_LONG / COMMAND_INT dispatch, one COMMAND_ACK to the sender for every command.

https://mavlink.io/en/services/command.html.  Unknown commands get
MAV_RESULT_UNSUPPORTED.  Every handled command's numbers are checked first by
:mod:`validate` (NaN only where it means "not set, use the default",
interfaces.md 4; ranges and the NAV_* limits): a refusal is DENIED with a
STATUSTEXT naming the field, and the vehicle never sees the command.  A result
other than ACCEPTED / IN_PROGRESS comes with a STATUSTEXT carrying the reason.  The SET_MODE message is handled
here too and answered with COMMAND_ACK ``command = 11`` (as ArduPilot does).

Position conventions
    COMMAND_LONG positions are degrees in param5/param6 and altitude AMSL in
    param7.  COMMAND_INT positions are degE7 in x/y (INT32_MAX = unset) and z
    in ``frame``: GLOBAL(_INT) = AMSL, GLOBAL_RELATIVE_ALT(_INT) = above home
    (converted to AMSL with the home altitude of the latest snapshot).

NAV_TAKEOFF altitude (one rule for PX4 and ArduPilot clients, :func:`takeoff_target`)
    PX4 reads COMMAND_LONG param7 as AMSL, ArduPilot as metres above home.
    A param7 at or above home's AMSL altitude is AMSL; one below it would put
    the target under home (into the ground), so it is read as relative to
    home.  NaN = MIS_TAKEOFF_ALT above home.  The result must lie between
    MIN_TAKEOFF_M and NAV_ALT_MAX (at most the MIS_TAKEOFF_ALT bound, 120 m)
    above home, else DENIED.
    COMMAND_INT takes its frame as written (GLOBAL = AMSL, RELATIVE_ALT =
    above home); an AMSL target below home is DENIED there.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from link.mavlink import mavlink

from . import modes, validate
from .base import INFO, WARNING, Peer, statustexts
from .vehicle_port import Calibration, Result, VehiclePort, VehicleSnapshot

C = mavlink
ACCEPTED, DENIED, FAILED, UNSUPPORTED, TEMP_REJECTED, IN_PROGRESS = (
    C.MAV_RESULT_ACCEPTED, C.MAV_RESULT_DENIED, C.MAV_RESULT_FAILED, C.MAV_RESULT_UNSUPPORTED,
    C.MAV_RESULT_TEMPORARILY_REJECTED, C.MAV_RESULT_IN_PROGRESS)
ARM_FORCE_MAGIC = 21196
INT32_MAX = 2**31 - 1
MIN_TAKEOFF_M = 0.5           # a takeoff target at least this far above home
MAX_TAKEOFF_M = 120.0         # ... and at most this (the MIS_TAKEOFF_ALT upper bound)

CAPABILITIES = (C.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | C.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | C.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | C.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | C.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | C.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)
FLIGHT_SW_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 0   # 0.1.0, FIRMWARE_VERSION_TYPE_DEV

GLOBAL_FRAMES = (C.MAV_FRAME_GLOBAL, C.MAV_FRAME_GLOBAL_INT)
RELATIVE_FRAMES = (C.MAV_FRAME_GLOBAL_RELATIVE_ALT, C.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


@dataclass(frozen=True, slots=True)
class Command:
    """COMMAND_LONG and COMMAND_INT in one shape: params 1-4, position (lat/lon degrees or NaN), z, frame."""

    command: int
    p1: float
    p2: float
    p3: float
    p4: float
    x: float          # COMMAND_LONG param5; COMMAND_INT x as degrees (NaN when INT32_MAX)
    y: float
    z: float          # param7 / z
    frame: int        # COMMAND_LONG: MAV_FRAME_GLOBAL (positions AMSL)
    is_int: bool
    confirmation: int = 0
    r5: float = math.nan   # param5 / x as sent (not scaled), for commands without a position
    r6: float = math.nan

    @classmethod
    def from_msg(cls, msg) -> "Command":
        if msg.get_type() == "COMMAND_INT":
            x = math.nan if msg.x == INT32_MAX else msg.x / 1e7
            y = math.nan if msg.y == INT32_MAX else msg.y / 1e7
            return cls(msg.command, msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z, msg.frame, True,
                       0, float(msg.x), float(msg.y))
        return cls(msg.command, msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                   msg.param7, C.MAV_FRAME_GLOBAL, False, msg.confirmation, msg.param5, msg.param6)


def _opt(v: float) -> float | None:
    return None if v is None or math.isnan(v) else float(v)


def _is(v: float, target: float) -> bool:
    return not math.isnan(v) and round(v) == target


def takeoff_target(z: float, frame: int, is_int: bool, home_amsl: float | None,
                   ceiling_m: float = MAX_TAKEOFF_M) -> tuple[float | None, str | None]:
    """NAV_TAKEOFF altitude as AMSL metres (None = the MIS_TAKEOFF_ALT default), or an error text.

    See the module docstring: param7 below home is relative to home (ArduPilot), at or above
    home AMSL (PX4); COMMAND_INT's frame is taken as written.
    """
    if z is None or math.isnan(z):
        return None, None
    if not math.isfinite(z):
        return None, f"altitude {z} is not finite"
    if home_amsl is None:
        return None, "needs a home position (AMSL or above home?)"
    if is_int and frame in RELATIVE_FRAMES:
        rel = z
    elif is_int and frame not in GLOBAL_FRAMES:
        return None, f"frame {frame} not supported"
    elif is_int or z >= home_amsl:
        rel = z - home_amsl
    else:
        rel = z                     # COMMAND_LONG below home: ArduPilot's "above home"
    top = min(MAX_TAKEOFF_M, ceiling_m)
    if not MIN_TAKEOFF_M <= rel <= top:
        return None, (f"{rel:.1f} m above home outside {MIN_TAKEOFF_M:g}..{top:g} m "
                      f"(param7: AMSL, or above home when below home's {home_amsl:.1f} m AMSL)")
    return home_amsl + rel, None


def protocol_version_msg():
    """PROTOCOL_VERSION (the project dialect): MAVLink 2 in use, 1 and 2 understood."""
    return mavlink.MAVLink_protocol_version_message(200, 100, 200, [0] * 8, [0] * 8)


def autopilot_version_msg(system_id: int):
    uid = 0x4D52_0000_0000_0000 | system_id
    return mavlink.MAVLink_autopilot_version_message(
        CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, uid, [0] * 18)


class CommandService:
    """Dispatch commands to a :class:`VehiclePort` and to the other services.

    Parameters
    ----------
    port : the vehicle.
    system_id : ours, for AUTOPILOT_VERSION's uid.
    params, mission : the ParamStore / MissionService (PREFLIGHT_STORAGE, MISSION_START bounds).
    streams : the StreamScheduler (SET_MESSAGE_INTERVAL).
    snapshot : callable returning the latest :class:`VehicleSnapshot` (home altitude, REQUEST_MESSAGE).
    build : callable ``(msg_id, param2, snapshot) -> list[msg] | None`` for REQUEST_MESSAGE;
        None = not available now, [] = unknown message.
    """

    MESSAGES = ("COMMAND_LONG", "COMMAND_INT", "SET_MODE")

    def __init__(self, port: VehiclePort, system_id: int, params=None, mission=None, streams=None,
                 snapshot: Callable[[], VehicleSnapshot] | None = None,
                 build: Callable[[int, float, VehicleSnapshot], list | None] | None = None, hold=None):
        self.port = port
        self.hold = hold
        self.system_id = system_id
        self.params = params
        self.mission = mission
        self.streams = streams
        self.snapshot = snapshot or VehicleSnapshot
        self.build = build
        self.counts: dict[int, int] = {}
        self.refused = 0                            # commands refused by the validation layer
        self.in_progress: dict[int, Peer] = {}     # command -> who waits for its final COMMAND_ACK
        self.reboot_request: str | None = None    # "reboot" | "shutdown" once accepted (the process acts)
        self.guided = False       # the last mode set was ArduCopter's GUIDED (position targets fly OFFBOARD)
        self._handlers: dict[int, Callable] = {
            C.MAV_CMD_COMPONENT_ARM_DISARM: self._arm,
            C.MAV_CMD_DO_SET_MODE: self._do_set_mode,
            C.MAV_CMD_DO_SET_STANDARD_MODE: self._do_set_standard_mode,
            C.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            C.MAV_CMD_NAV_LAND: lambda c, p, t: (self.port.land(), []),
            C.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda c, p, t: (self.port.rtl(), []),
            C.MAV_CMD_MISSION_START: self._mission_start,
            C.MAV_CMD_DO_REPOSITION: self._reposition,
            C.MAV_CMD_DO_SET_HOME: self._set_home,
            C.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            C.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_mission_current,
            C.MAV_CMD_PREFLIGHT_CALIBRATION: self._calibrate,
            C.MAV_CMD_PREFLIGHT_STORAGE: self._storage,
            C.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._reboot,
            C.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            C.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._capabilities,
            C.MAV_CMD_REQUEST_PROTOCOL_VERSION: lambda c, p, t: ((ACCEPTED, None), [protocol_version_msg()]),
            C.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_interval,
            C.MAV_CMD_GET_MESSAGE_INTERVAL: self._get_interval,
            C.MAV_CMD_GET_HOME_POSITION: self._get_home,
        }
        if hold is not None:                    # the script lockstep (services/hold.py)
            self._handlers[C.MAV_CMD_USER_1] = lambda c, p, t: (self.hold.command(c.r5, p), [])

    @property
    def supported(self) -> frozenset[int]:
        return frozenset(self._handlers)

    # -- entry point -------------------------------------------------------------------
    def handle(self, msg, peer: Peer, t_us: int) -> list:
        if msg.get_type() == "SET_MODE":
            result = self._mode(msg.custom_mode if msg.base_mode & C.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED else -1)
            return self._ack(peer, C.MAVLINK_MSG_ID_SET_MODE, result, [])
        cmd = Command.from_msg(msg)
        self.counts[cmd.command] = self.counts.get(cmd.command, 0) + 1
        handler = self._handlers.get(cmd.command)
        if handler is None:
            return self._ack(peer, cmd.command, (UNSUPPORTED, None), [])
        refusal = validate.check_command(cmd, validate.Limits.of(self.params, self.snapshot()))
        if refusal is not None:
            self.refused += 1
            return self._ack(peer, cmd.command, (DENIED, refusal.text), [])
        try:
            result, extra = handler(cmd, peer, t_us)
        except Exception as exc:  # a vehicle bug is a FAILED ack, never a silent drop
            result, extra = (FAILED, f"{type(exc).__name__}: {exc}"), []
        if (result == IN_PROGRESS or (isinstance(result, tuple) and result and result[0] == IN_PROGRESS)) \
                and cmd.command != C.MAV_CMD_USER_1:    # the hold sends its own final ACK
            self.in_progress[cmd.command] = peer
        return self._ack(peer, cmd.command, result, extra)

    def complete(self, command: int, result: int, reason: str | None = None) -> list:
        """The final COMMAND_ACK of a command that was answered IN_PROGRESS (MAVLink command protocol)."""
        peer = self.in_progress.pop(command, None)
        return [] if peer is None else self._ack(peer, command, (result, reason), [])

    def _ack(self, peer: Peer, command: int, result, extra: list) -> list:
        if isinstance(result, int):
            result = (result, None)
        try:
            code, reason = result
            code = int(code)
        except (TypeError, ValueError):
            code, reason = FAILED, f"command {command}: vehicle gave no result"
        out = [(peer, m) for m in extra]
        out.append((peer, mavlink.MAVLink_command_ack_message(command, code, 0, 0, peer.system_id,
                                                              peer.component_id)))
        if reason:
            sev = INFO if code in (ACCEPTED, IN_PROGRESS) else WARNING
            out += [(peer, m) for m in statustexts(reason, sev)]
        return out

    # -- helpers ---------------------------------------------------------------------------------
    def _alt_amsl(self, c: Command) -> tuple[float | None, str | None]:
        """z as AMSL metres (None if NaN); an error text when a relative frame has no home."""
        z = _opt(c.z)
        if z is None or not c.is_int or c.frame in GLOBAL_FRAMES:
            return z, None
        if c.frame in RELATIVE_FRAMES:
            home = self.snapshot().home_alt_amsl_m
            if home is None:
                return None, "no home position yet"
            return z + home, None
        return None, f"frame {c.frame} not supported"

    def _mode(self, custom_mode: int) -> Result:
        m = modes.decode_any(custom_mode) if custom_mode >= 0 else None
        if m is None:
            if 0 <= custom_mode < modes.PX4_LAYOUT_MIN:
                return DENIED, f"{modes.arducopter_name(custom_mode)}: no such mode here"
            return DENIED, f"mode {custom_mode:#x} unknown (PX4 layout: main<<16 | sub<<24)"
        return self._set_mode(m, custom_mode == modes.GUIDED)

    def _set_mode(self, m: "modes.Mode", guided: bool) -> Result:
        result = self.port.set_mode(int(m))
        if (result[0] if isinstance(result, tuple) else result) == ACCEPTED:
            self.guided = guided
        return result

    # -- handlers: (cmd, peer, t_us) -> (result, extra messages) ----------------------------------
    def _arm(self, c: Command, peer, t_us):
        force = _is(c.p2, ARM_FORCE_MAGIC)
        if _is(c.p1, 1):
            return self.port.arm(force), []
        if _is(c.p1, 0):
            return self.port.disarm(force), []
        return (DENIED, "arm/disarm: param1 must be 0 or 1"), []

    def _do_set_mode(self, c: Command, peer, t_us):
        m, ardu = modes.from_do_set_mode(c.p1, c.p2, c.p3, (c.p4, c.r5, c.r6, c.z))
        if m is None:
            if ardu:
                return (DENIED, f"{modes.arducopter_name(int(c.p2))}: no such mode here"), []
            return (DENIED, f"DO_SET_MODE {c.p1:g}/{c.p2:g}/{c.p3:g}: not a PX4 custom mode"), []
        return self._set_mode(m, ardu and int(c.p2) == modes.GUIDED), []

    def _do_set_standard_mode(self, c: Command, peer, t_us):
        m = None if math.isnan(c.p1) else modes.BY_STANDARD.get(int(c.p1))
        if m is None:
            return (DENIED, f"standard mode {c.p1:g} not available"), []
        return self._set_mode(m, False), []

    def _takeoff(self, c: Command, peer, t_us):
        ceiling = self.params.get("NAV_ALT_MAX", MAX_TAKEOFF_M) if self.params is not None else MAX_TAKEOFF_M
        alt, err = takeoff_target(c.z, c.frame, c.is_int, self.snapshot().home_alt_amsl_m, ceiling)
        if err:
            return (DENIED, f"NAV_TAKEOFF: z (altitude) {err}"), []
        return self.port.takeoff(alt), []

    def _mission_start(self, c: Command, peer, t_us):
        n = len(self.mission.items) if self.mission is not None else 0
        if n == 0:
            return (DENIED, "mission start: no mission"), []
        first = 0 if math.isnan(c.p1) else int(c.p1)
        last = None if math.isnan(c.p2) or int(c.p2) <= 0 else int(c.p2)
        if not 0 <= first < n or (last is not None and not first <= last < n):
            return (DENIED, f"mission start: items {first}..{last} outside 0..{n - 1}"), []
        return self.port.mission_start(first, last), []

    def _position(self, c: Command) -> tuple[float, float] | None:
        if math.isnan(c.x) or math.isnan(c.y):
            s = self.snapshot()
            if not (math.isfinite(s.lat_deg) and math.isfinite(s.lon_deg)):
                return None
            return s.lat_deg, s.lon_deg
        return c.x, c.y

    def _reposition(self, c: Command, peer, t_us):
        pos = self._position(c)
        if pos is None:
            return (TEMP_REJECTED, "reposition: no position"), []
        if not (-90 <= pos[0] <= 90 and -180 <= pos[1] <= 180):
            return (DENIED, "reposition: coordinates out of range"), []
        alt, err = self._alt_amsl(c)
        if err:
            return (DENIED, f"reposition: {err}"), []
        speed = _opt(c.p1)
        if speed is not None and speed < 0:
            speed = None
        yaw = _opt(c.p4)
        hold = not math.isnan(c.p2) and bool(int(c.p2) & 1)
        return self.port.reposition(pos[0], pos[1], alt, None if yaw is None else math.radians(yaw), speed, hold), []

    def _set_home(self, c: Command, peer, t_us):
        if _is(c.p1, 1):
            return self.port.set_home(None, None, None), []
        if math.isnan(c.x) or math.isnan(c.y):
            return (DENIED, "set home: no position given"), []
        if not (-90 <= c.x <= 90 and -180 <= c.y <= 180):
            return (DENIED, "set home: coordinates out of range"), []
        z = _opt(c.z)
        if z is not None and c.is_int and c.frame in RELATIVE_FRAMES:
            return (DENIED, "set home: altitude must be AMSL (frame GLOBAL)"), []
        return self.port.set_home(c.x, c.y, z), []

    def _change_speed(self, c: Command, peer, t_us):
        kind = 1 if math.isnan(c.p1) else int(c.p1)
        if kind not in (0, 1):
            return (UNSUPPORTED, "change speed: only air (0) and ground (1) speed"), []
        speed = _opt(c.p2)                        # common.xml: -1 no change, -2 back to the default speed
        if speed is None or speed == -1:
            return (ACCEPTED, None), []
        return self.port.change_speed(None if speed == -2 else speed, kind == 1), []

    def _set_mission_current(self, c: Command, peer, t_us):
        if self.mission is None or math.isnan(c.p1) or not 0 <= int(c.p1) < len(self.mission.items):
            return (DENIED, "no such mission item"), []
        out = self.mission.set_current(int(c.p1), notify=True)
        return (ACCEPTED, None), [m for _, m in out]

    def _calibrate(self, c: Command, peer, t_us):
        kinds = []
        if _is(c.p1, 1):
            kinds.append(Calibration.GYRO)
        if _is(c.p2, 1):
            kinds.append(Calibration.MAG)
        if _is(c.p3, 1):
            kinds.append(Calibration.BARO)
        if _is(c.r5, 2):                      # param5 = 2: board level
            kinds.append(Calibration.LEVEL)
        unsupported = [n for n, v in (("radio", c.p4), ("accel", math.nan if _is(c.r5, 2) else c.r5),
                                      ("param6", c.r6), ("param7", c.z))
                       if not math.isnan(v) and round(v) != 0]
        if unsupported:
            return (UNSUPPORTED, f"calibration {', '.join(unsupported)} not supported"), []
        if not kinds:
            return (ACCEPTED, None), []
        worst: Result = (ACCEPTED, None)
        for k in kinds:
            r = self.port.calibrate(k)
            if r[0] not in (ACCEPTED, IN_PROGRESS):
                return r, []
            if r[0] == IN_PROGRESS:
                worst = r
        return worst, []

    def _storage(self, c: Command, peer, t_us):
        p, m = (-1 if math.isnan(v) else int(v) for v in (c.p1, c.p2))
        if self.params is not None:
            if p == 0:
                self.params.load()
            elif p == 1:
                self.params.save()
            elif p == 2:
                self.params.reset_to_defaults()
        if self.mission is not None:
            if m == 0:
                self.mission.load()
            elif m == 1:
                self.mission.save()
            elif m == 2:
                self.mission.replace(())
        return (ACCEPTED, None), []

    def _reboot(self, c: Command, peer, t_us):
        """param1 1 = reboot, 2 = shutdown the autopilot: the vehicle decides (disarmed only); the process
        then ends with REBOOT_EXIT_CODE (``minirotor sitl`` starts it again) or 0 (``reboot_request``)."""
        if _is(c.p1, 1) or _is(c.p1, 2):
            shutdown = _is(c.p1, 2)
            result = self.port.reboot(shutdown)
            if (result[0] if isinstance(result, tuple) else result) == ACCEPTED:
                self.reboot_request = "shutdown" if shutdown else "reboot"
            return result, []
        if math.isnan(c.p1) or round(c.p1) == 0:
            return (ACCEPTED, None), []
        return (UNSUPPORTED, "only reboot (1) and shutdown (2)"), []

    def _request_message(self, c: Command, peer, t_us):
        if math.isnan(c.p1):
            return (DENIED, "request message: no id"), []
        msg_id = int(c.p1)
        if msg_id == C.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return (ACCEPTED, None), [autopilot_version_msg(self.system_id)]
        if msg_id == C.MAVLINK_MSG_ID_PROTOCOL_VERSION:
            return (ACCEPTED, None), [protocol_version_msg()]
        if msg_id == C.MAVLINK_MSG_ID_MESSAGE_INTERVAL:      # param2: the message whose interval is asked
            return self._interval_of(c.p2, peer)
        if self.build is None:
            return (UNSUPPORTED, None), []
        msgs = self.build(msg_id, c.p2, self.snapshot())
        if msgs is None:
            return (FAILED, None), []
        if not msgs:
            return (UNSUPPORTED, None), []
        return (ACCEPTED, None), msgs

    def _get_home(self, c: Command, peer, t_us):
        """MAV_CMD_GET_HOME_POSITION (MAVProxy asks until it has a home): HOME_POSITION, or FAILED without one."""
        msgs = self.build(C.MAVLINK_MSG_ID_HOME_POSITION, math.nan, self.snapshot()) if self.build else None
        if not msgs:
            return (FAILED, None), []
        return (ACCEPTED, None), msgs

    def _capabilities(self, c: Command, peer, t_us):
        return (ACCEPTED, None), [autopilot_version_msg(self.system_id)]

    def _set_interval(self, c: Command, peer, t_us):
        if self.streams is None or math.isnan(c.p1):
            return (DENIED, None), []
        interval = 0.0 if math.isnan(c.p2) else c.p2
        if not self.streams.set_interval(peer.link_id, int(c.p1), interval):
            return (UNSUPPORTED, f"message {int(c.p1)} cannot be streamed"), []
        return (ACCEPTED, None), []

    def _get_interval(self, c: Command, peer, t_us):
        return self._interval_of(c.p1, peer)

    def _interval_of(self, msg_id: float, peer: Peer):
        """MESSAGE_INTERVAL for ``msg_id`` on the asker's link (-1 = not sent, 0 = not available)."""
        if self.streams is None or math.isnan(msg_id) or msg_id < 0:
            return (DENIED, "message interval: no message id"), []
        iv = self.streams.interval_us(peer.link_id, int(msg_id))
        wire = 0 if iv < 0 else (-1 if iv == 0 else iv)
        return (ACCEPTED, None), [mavlink.MAVLink_message_interval_message(int(msg_id), wire)]
