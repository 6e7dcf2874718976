"""The ground station's requests: commands, the parameter protocol and the mission protocol.

A mixin of :class:`gcs_tools.vehicle.Vehicle`, which provides the connection,
the reader thread's subscriptions (``_subscribe``, ``_next``) and the
STATUSTEXT bookkeeping (``_failure_text``, ``_recent_text``).  Every call
sends, waits with a bounded wall-clock timeout, retries a bounded number of
times, and raises a :mod:`gcs_tools.errors` exception naming the MAVLink result.
"""
from __future__ import annotations

import math
import time
from typing import Callable

from link import units
from link.mavlink import mavlink

from . import modes as _modes
from ._common import ANSWER_TIMEOUT_S, GCS_SYSTEM_ID, NAN, RETRIES, _operation, _text, param_value
from .errors import CommandRejected, MissionError, ModeError, ParamError, Timeout, command_name, enum_name
from .mission import Home, MissionItem
from .paramfile import NAME_MAX, f32


class Operations:
    # ---- commands ----------------------------------------------------------------------
    @_operation
    def command_long(self, command: int, p1: float = 0.0, p2: float = 0.0, p3: float = 0.0, p4: float = 0.0,
                     p5: float = 0.0, p6: float = 0.0, p7: float = 0.0, *,
                     timeout_s: float = ANSWER_TIMEOUT_S, retries: int = RETRIES):
        """Send COMMAND_LONG and wait for its COMMAND_ACK; return the ACK.

        Retries (confirmation 0, 1, 2, ...) when no ACK arrives; waits on while
        the vehicle answers MAV_RESULT_IN_PROGRESS.  Raises :class:`CommandRejected`
        naming the result for anything but MAV_RESULT_ACCEPTED, :class:`Timeout`
        when every attempt goes unanswered.
        """
        def make(confirmation):
            return mavlink.MAVLink_command_long_message(self.target_system, self.target_component, command,
                                                        confirmation, p1, p2, p3, p4, p5, p6, p7)
        return self._command(command, make, timeout_s, retries)

    @_operation
    def command_int(self, command: int, frame: int, p1: float = 0.0, p2: float = 0.0, p3: float = 0.0,
                    p4: float = 0.0, x: int = 0, y: int = 0, z: float = 0.0, *,
                    timeout_s: float = ANSWER_TIMEOUT_S, retries: int = RETRIES):
        """Send COMMAND_INT (x/y integers, e.g. degE7) and wait for its COMMAND_ACK, as :meth:`command_long`."""
        def make(_confirmation):
            return mavlink.MAVLink_command_int_message(self.target_system, self.target_component, frame, command,
                                                       0, 0, p1, p2, p3, p4, x, y, z)
        return self._command(command, make, timeout_s, retries)

    def _command(self, command: int, make: Callable[[int], object], timeout_s: float, retries: int):
        name = command_name(command)

        def ours(ack):
            return ack.command == command and getattr(ack, "target_system", 0) in (0, GCS_SYSTEM_ID,
                                                                                   self._conn.mav.srcSystem)
        with self._subscribe("COMMAND_ACK") as sub:
            for attempt in range(retries):
                t_sent = time.monotonic()
                self.send(make(attempt))
                ack = self._next(sub, timeout_s, ours)
                while ack is not None and ack.result == mavlink.MAV_RESULT_IN_PROGRESS:
                    ack = self._next(sub, 10 * timeout_s, ours)
                if ack is None:
                    continue
                if ack.result != mavlink.MAV_RESULT_ACCEPTED:
                    raise CommandRejected(f"{name} rejected", enum_name("MAV_RESULT", ack.result),
                                          self._failure_text(t_sent))
                return ack
        raise Timeout(f"{name}: no COMMAND_ACK after {retries} attempts of {timeout_s:g} s",
                      statustext=self._recent_text())

    @_operation
    def request_message(self, msg_id: int, timeout_s: float = 2.0):
        """MAV_CMD_REQUEST_MESSAGE for ``msg_id``; return the message once it arrives."""
        mtype = mavlink.mavlink_map[msg_id].msgname
        with self._subscribe(mtype) as sub:
            self.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id, 0, 0, 0, 0, 0, 0)
            m = self._next(sub, timeout_s)
        if m is None:
            raise Timeout(f"{mtype} requested and acknowledged but not sent within {timeout_s:g} s")
        return m

    @_operation
    def set_message_interval(self, msg_id: int, rate_hz: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: stream ``msg_id`` at ``rate_hz`` (0 = stop, -1 = default)."""
        interval_us = -1 if rate_hz == 0 else 0 if rate_hz < 0 else 1e6 / rate_hz
        self.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us)

    @_operation
    def arm(self, force: bool = False, wait: bool = True, timeout_wall_s: float = 5.0) -> None:
        """COMPONENT_ARM_DISARM(1); with ``wait``, until HEARTBEAT shows SAFETY_ARMED."""
        self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)
        if wait:
            self.wait_until(lambda v: v.armed, 5.0, timeout_wall_s, what="HEARTBEAT to show armed")

    @_operation
    def disarm(self, force: bool = False, wait: bool = True, timeout_wall_s: float = 5.0) -> None:
        """COMPONENT_ARM_DISARM(0) (``force`` = 21196, disarm in flight)."""
        self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0)
        if wait:
            self.wait_until(lambda v: v.armed is False, 5.0, timeout_wall_s, what="HEARTBEAT to show disarmed")

    @_operation
    def set_mode(self, name: str, confirm: bool = True, timeout_wall_s: float = 5.0) -> None:
        """Change flight mode by name (``POSCTL``, ``AUTO.MISSION``, ``hold``, ...).

        MAV_CMD_DO_SET_MODE with base mode MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and
        PX4's main/sub mode numbers; with ``confirm``, waits for a HEARTBEAT in that mode.
        """
        try:
            mode = _modes.mode_by_name(name)
        except ValueError as e:
            raise ModeError(str(e)) from None
        with self._subscribe("HEARTBEAT") as sub:
            # params 4-7 NaN ("unset"): the vehicle reads 0.0 there as an ArduCopter mode number in param2
            self.command_long(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                              mode.main, mode.sub, NAN, NAN, NAN, NAN)
            if not confirm:
                return
            t0 = time.monotonic()
            if self._lockstep is not None:           # time is held: step until a HEARTBEAT shows the mode
                self.wait_until(lambda v: v.custom_mode == mode.custom_mode, timeout_wall_s, what=f"mode {mode.name}")
                return
            hb = self._next(sub, timeout_wall_s, lambda m: m.get_srcComponent() == self.target_component
                            and m.custom_mode == mode.custom_mode)
        if hb is None:
            raise ModeError(f"{mode.name} acknowledged but the vehicle still reports {self.mode}",
                            statustext=self._failure_text(t0, 0.0))

    @_operation
    def home_or_request(self, timeout_s: float = 2.0) -> Home:
        """Home (HOME_POSITION), asking the vehicle for it when none has been streamed yet."""
        h = self.home
        if h is None:
            self.request_message(mavlink.MAVLINK_MSG_ID_HOME_POSITION, timeout_s)
            h = self.home
        return h

    @_operation
    def takeoff(self, alt_rel_m: float | None) -> None:
        """MAV_CMD_NAV_TAKEOFF to ``alt_rel_m`` above home (param7 = home AMSL + alt_rel_m).

        ``None`` or NaN sends param7 = NaN: the vehicle's own takeoff altitude.
        """
        if alt_rel_m is None or math.isnan(alt_rel_m):
            alt_amsl_m = NAN            # the vehicle's takeoff-altitude parameter
        else:
            alt_amsl_m = self.home_or_request().alt_m + alt_rel_m
        self.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, alt_amsl_m)

    @_operation
    def land(self) -> None:
        """MAV_CMD_NAV_LAND where the vehicle is (all fields NaN = unset)."""
        self.command_long(mavlink.MAV_CMD_NAV_LAND, NAN, NAN, NAN, NAN, NAN, NAN, NAN)

    @_operation
    def rtl(self) -> None:
        """MAV_CMD_NAV_RETURN_TO_LAUNCH."""
        self.command_long(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    @_operation
    def reposition(self, lat_deg: float, lon_deg: float, alt_rel_m: float, ground_speed_m_s: float = -1.0,
                   yaw_deg: float = NAN) -> None:
        """MAV_CMD_DO_REPOSITION (COMMAND_INT, frame GLOBAL_RELATIVE_ALT): go there and hold.

        param1 ground speed (-1 = default), param2 bit 0 (CHANGE_MODE) set, param4 yaw in degrees (NaN = keep).
        """
        self.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                         ground_speed_m_s, mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0.0,
                         yaw_deg,                                   # degrees, as in common.xml
                         units.deg_to_e7(lat_deg), units.deg_to_e7(lon_deg), alt_rel_m)

    @_operation
    def reposition_ned(self, north_m: float, east_m: float, alt_rel_m: float, **kw) -> None:
        """:meth:`reposition` to a point ``north_m``/``east_m`` from home."""
        from link.geo import ned_to_geodetic
        h = self.home_or_request()
        lat, lon, _ = ned_to_geodetic(north_m, east_m, 0.0, h.lat_deg, h.lon_deg, h.alt_m)
        self.reposition(lat, lon, alt_rel_m, **kw)

    @_operation
    def mission_start(self, first: int = 0, last: int = 0) -> None:
        """MAV_CMD_MISSION_START (first/last 0 = the whole mission); takes off first when on the ground."""
        self.command_long(mavlink.MAV_CMD_MISSION_START, first, last)

    # ---- parameters --------------------------------------------------------------------
    @staticmethod
    def _check_name(name: str) -> None:
        if not name or len(name) > NAME_MAX:
            raise ParamError(f"invalid parameter name {name!r} (1 to {NAME_MAX} characters)")

    @_operation
    def param_get(self, name: str, timeout_s: float = ANSWER_TIMEOUT_S, retries: int = RETRIES) -> float:
        """PARAM_REQUEST_READ by name; return the value.  Unknown names raise :class:`ParamError`."""
        self._check_name(name)
        with self._subscribe("PARAM_VALUE", "PARAM_ERROR") as sub:
            for _ in range(retries):
                t0 = time.monotonic()
                self.send(mavlink.MAVLink_param_request_read_message(self.target_system, self.target_component,
                                                                     name.encode(), -1))
                m = self._next(sub, timeout_s, lambda m: _text(m.param_id) == name)
                if m is None:
                    continue
                if m.get_type() == "PARAM_ERROR":
                    raise ParamError(f"cannot read {name}", enum_name("MAV_PARAM_ERROR", m.error),
                                     self._failure_text(t0))
                return param_value(m)
        raise ParamError(f"unknown parameter {name}: no PARAM_VALUE after {retries} requests",
                         statustext=self._recent_text())

    @_operation
    def param_set(self, name: str, value: float, timeout_s: float = ANSWER_TIMEOUT_S,
                  retries: int = RETRIES) -> float:
        """PARAM_SET (REAL32: the vehicle takes an integer-valued float for an INT32 parameter too)
        and verify the echo (decoded by its type); return the value the vehicle holds.

        The vehicle echoes the unchanged value when it refuses a set (out of
        range, wrong type, unknown): that raises :class:`ParamError` with its
        STATUSTEXT.  No echo after ``retries`` attempts raises it too.
        """
        self._check_name(name)
        want = f32(value)
        ptype = mavlink.MAV_PARAM_TYPE_REAL32
        with self._subscribe("PARAM_VALUE", "PARAM_ERROR") as sub:
            for _ in range(retries):
                t0 = time.monotonic()
                self.send(mavlink.MAVLink_param_set_message(self.target_system, self.target_component,
                                                            name.encode(), want, ptype))
                m = self._next(sub, timeout_s, lambda m: _text(m.param_id) == name)
                if m is None:
                    continue
                if m.get_type() == "PARAM_ERROR":
                    raise ParamError(f"PARAM_SET {name}={value:g} refused", enum_name("MAV_PARAM_ERROR", m.error),
                                     self._failure_text(t0))
                got = param_value(m)
                if got == want or (math.isnan(got) and math.isnan(want)):
                    return got
                raise ParamError(f"PARAM_SET {name}={value:g} refused: the vehicle kept {got:g}",
                                 statustext=self._failure_text(t0))
        raise ParamError(f"PARAM_SET {name}={value:g}: no echo after {retries} attempts",
                         statustext=self._recent_text())

    @_operation
    def param_list(self, timeout_s: float = 30.0, quiet_s: float = 0.5) -> dict[str, float]:
        """Fetch every parameter (PARAM_REQUEST_LIST, then re-read missing indexes); name -> value in index order."""
        got: dict[int, tuple[str, float]] = {}
        count: int | None = None
        deadline = time.monotonic() + timeout_s
        list_requests = 0
        with self._subscribe("PARAM_VALUE") as sub:
            self.send(mavlink.MAVLink_param_request_list_message(self.target_system, self.target_component))
            list_requests += 1
            while count is None or len(got) < count:
                left = deadline - time.monotonic()
                if left <= 0:
                    missing = "?" if count is None else count - len(got)
                    raise Timeout(f"parameter list incomplete after {timeout_s:g} s: {missing} missing",
                                  statustext=self._recent_text())
                m = self._next(sub, min(quiet_s, left))
                if m is not None:
                    count = m.param_count
                    if 0 <= m.param_index < count:
                        got[m.param_index] = (_text(m.param_id), param_value(m))
                    continue
                # quiet: ask again for what is missing
                if count is None:
                    if list_requests >= RETRIES:
                        raise Timeout(f"no PARAM_VALUE after {list_requests} PARAM_REQUEST_LIST",
                                      statustext=self._recent_text())
                    self.send(mavlink.MAVLink_param_request_list_message(self.target_system,
                                                                         self.target_component))
                    list_requests += 1
                else:
                    for idx in [i for i in range(count) if i not in got][:32]:
                        self.send(mavlink.MAVLink_param_request_read_message(
                            self.target_system, self.target_component, b"", idx))
        return {name: value for _, (name, value) in sorted(got.items())}

    # ---- missions ----------------------------------------------------------------------
    @_operation
    def mission_upload(self, items: list[MissionItem], timeout_s: float = ANSWER_TIMEOUT_S,
                       retries: int = RETRIES, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> None:
        """Upload ``items`` (seq 0 = first item) with the MISSION_ITEM_INT protocol.

        Answers MISSION_REQUEST_INT with MISSION_ITEM_INT and legacy MISSION_REQUEST
        with MISSION_ITEM.  Raises :class:`MissionError` naming the MAV_MISSION_*
        result of a negative MISSION_ACK, :class:`Timeout` when the vehicle goes quiet.
        """
        items = list(items)
        n = len(items)
        count_msg = mavlink.MAVLink_mission_count_message(self.target_system, self.target_component, n, mission_type)
        with self._subscribe("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK") as sub:
            t0 = time.monotonic()
            self.send(count_msg)
            sent_any, silent = False, 0
            while True:
                m = self._next(sub, timeout_s, lambda m: getattr(m, "mission_type", 0) == mission_type)
                if m is None:
                    silent += 1
                    if silent >= retries:
                        raise Timeout(f"mission upload: vehicle silent for {retries} x {timeout_s:g} s",
                                      statustext=self._recent_text())
                    if not sent_any:
                        self.send(count_msg)
                    continue
                silent = 0
                if m.get_type() == "MISSION_ACK":
                    if m.type != mavlink.MAV_MISSION_ACCEPTED:
                        raise MissionError("mission upload rejected", enum_name("MAV_MISSION_RESULT", m.type),
                                           self._failure_text(t0))
                    return
                if not 0 <= m.seq < n:
                    raise MissionError(f"mission upload: vehicle asked for item {m.seq} of {n}",
                                       statustext=self._recent_text())
                item = items[m.seq]
                sent_any = True
                if m.get_type() == "MISSION_REQUEST_INT":
                    self.send(item.to_msg(self.target_system, self.target_component, m.seq, mission_type))
                else:
                    self.send(mavlink.MAVLink_mission_item_message(
                        self.target_system, self.target_component, m.seq, item.frame, item.command, 0,
                        int(item.autocontinue), item.param1, item.param2, item.param3, item.param4,
                        item.x, item.y, item.z, mission_type))

    @_operation
    def mission_download(self, timeout_s: float = ANSWER_TIMEOUT_S, retries: int = RETRIES,
                         mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> list[MissionItem]:
        """Download the vehicle's mission (MISSION_REQUEST_LIST, MISSION_REQUEST_INT per item, final ACK)."""
        def of_type(m):
            return getattr(m, "mission_type", 0) == mission_type
        with self._subscribe("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK") as sub:
            count = None
            for _ in range(retries):
                t0 = time.monotonic()
                self.send(mavlink.MAVLink_mission_request_list_message(self.target_system, self.target_component,
                                                                       mission_type))
                m = self._next(sub, timeout_s, lambda m: of_type(m) and m.get_type() in ("MISSION_COUNT",
                                                                                        "MISSION_ACK"))
                if m is None:
                    continue
                if m.get_type() == "MISSION_ACK":
                    raise MissionError("mission download refused", enum_name("MAV_MISSION_RESULT", m.type),
                                       self._failure_text(t0))
                count = m.count
                break
            if count is None:
                raise Timeout(f"mission download: no MISSION_COUNT after {retries} requests",
                              statustext=self._recent_text())
            items = []
            for seq in range(count):
                for _ in range(retries):
                    self.send(mavlink.MAVLink_mission_request_int_message(self.target_system, self.target_component,
                                                                          seq, mission_type))
                    m = self._next(sub, timeout_s, lambda m, s=seq: of_type(m) and (
                        m.get_type() == "MISSION_ACK" or (m.get_type() != "MISSION_COUNT" and m.seq == s)))
                    if m is not None:
                        break
                else:
                    raise Timeout(f"mission download: item {seq} of {count} not sent after {retries} requests",
                                  statustext=self._recent_text())
                if m.get_type() == "MISSION_ACK":
                    raise MissionError(f"mission download aborted at item {seq}",
                                       enum_name("MAV_MISSION_RESULT", m.type), self._recent_text())
                items.append(MissionItem.from_msg(m))
            self.send(mavlink.MAVLink_mission_ack_message(self.target_system, self.target_component,
                                                          mavlink.MAV_MISSION_ACCEPTED, mission_type))
        return items

    @_operation
    def mission_clear(self, timeout_s: float = ANSWER_TIMEOUT_S, retries: int = RETRIES,
                      mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> None:
        """MISSION_CLEAR_ALL and wait for its MISSION_ACK."""
        with self._subscribe("MISSION_ACK") as sub:
            for _ in range(retries):
                t0 = time.monotonic()
                self.send(mavlink.MAVLink_mission_clear_all_message(self.target_system, self.target_component,
                                                                    mission_type))
                m = self._next(sub, timeout_s, lambda m: getattr(m, "mission_type", 0) == mission_type)
                if m is None:
                    continue
                if m.type != mavlink.MAV_MISSION_ACCEPTED:
                    raise MissionError("mission clear rejected", enum_name("MAV_MISSION_RESULT", m.type),
                                       self._failure_text(t0))
                return
        raise Timeout(f"mission clear: no MISSION_ACK after {retries} attempts", statustext=self._recent_text())

    @_operation
    def mission_set_current(self, seq: int, timeout_s: float = 2.0) -> None:
        """MISSION_SET_CURRENT, confirmed by MISSION_CURRENT showing ``seq``."""
        with self._subscribe("MISSION_CURRENT") as sub:
            for _ in range(RETRIES):
                self.send(mavlink.MAVLink_mission_set_current_message(self.target_system, self.target_component,
                                                                      seq))
                if self._next(sub, timeout_s, lambda m: m.seq == seq) is not None:
                    return
        raise Timeout(f"MISSION_SET_CURRENT {seq}: MISSION_CURRENT never showed it", statustext=self._recent_text())
