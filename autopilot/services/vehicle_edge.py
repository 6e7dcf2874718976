"""The edge between MAVLink's numbers and the flight core's types: :class:`VehicleEdge`.

The flight core (:mod:`autopilot.vehicle` and its collaborators) speaks
:mod:`autopilot.vehicle_types`; the services speak :class:`VehiclePort` and
:class:`VehicleSnapshot` with MAVLink's codes.  This adapter converts, in one
place: PX4 custom_mode <-> :class:`FlightMode` (:mod:`.modes`), :class:`Outcome`
-> MAV_RESULT, MANUAL_CONTROL -> :class:`Sticks`, SET_POSITION_TARGET_* ->
:class:`OffboardTarget`, mission items (MAV_CMD) -> :class:`NavItem`, and the
vehicle's events (STATUSTEXT, mission progress, finished commands) -> the
services' messages.
"""
from __future__ import annotations

from pathlib import Path

from autopilot import vehicle_types as vt
from autopilot.vehicle import Vehicle
from link import hil
from link.mavlink import mavlink

from . import mission_items as mi
from .modes import Mode
from .params import ParamStore
from .vehicle_port import Calibration, ManualControl, PositionTarget, RcOverride, Result, VehicleSnapshot

RESULT = {vt.Outcome.ACCEPTED: mavlink.MAV_RESULT_ACCEPTED, vt.Outcome.DENIED: mavlink.MAV_RESULT_DENIED,
          vt.Outcome.TEMPORARILY_REJECTED: mavlink.MAV_RESULT_TEMPORARILY_REJECTED,
          vt.Outcome.FAILED: mavlink.MAV_RESULT_FAILED, vt.Outcome.IN_PROGRESS: mavlink.MAV_RESULT_IN_PROGRESS,
          vt.Outcome.UNSUPPORTED: mavlink.MAV_RESULT_UNSUPPORTED}
LANDED = {vt.Landed.ON_GROUND: mavlink.MAV_LANDED_STATE_ON_GROUND, vt.Landed.TAKEOFF: mavlink.MAV_LANDED_STATE_TAKEOFF,
          vt.Landed.IN_AIR: mavlink.MAV_LANDED_STATE_IN_AIR, vt.Landed.LANDING: mavlink.MAV_LANDED_STATE_LANDING}
HEALTH = {vt.Health.STANDBY: mavlink.MAV_STATE_STANDBY, vt.Health.ACTIVE: mavlink.MAV_STATE_ACTIVE,
          vt.Health.CRITICAL: mavlink.MAV_STATE_CRITICAL}
NAV_KIND = {mi.NAV_WAYPOINT: vt.NavKind.WAYPOINT, mi.NAV_LOITER_UNLIM: vt.NavKind.LOITER_UNLIM,
            mi.NAV_LOITER_TIME: vt.NavKind.LOITER_TIME, mi.NAV_RETURN_TO_LAUNCH: vt.NavKind.RETURN_TO_LAUNCH,
            mi.NAV_LAND: vt.NavKind.LAND, mi.NAV_TAKEOFF: vt.NavKind.TAKEOFF, mi.DO_JUMP: vt.NavKind.JUMP,
            mi.DO_CHANGE_SPEED: vt.NavKind.CHANGE_SPEED}
RELATIVE_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


def flight_mode(mode: Mode) -> vt.FlightMode:
    """PX4's mode (services) -> the core's (same names)."""
    return vt.FlightMode[Mode(mode).name]


def px4_mode(mode: vt.FlightMode) -> Mode:
    return Mode[mode.name]


def mav_result(r: vt.Result) -> Result:
    outcome, reason = r
    return RESULT[outcome], reason


def nav_item(item: mi.MissionItem) -> vt.NavItem:
    """A stored mission item -> the executor's.  A command the executor does not fly (the mission service
    stores only those it does) becomes a JUMP without a target: skipped, the indexes kept."""
    kind = NAV_KIND.get(item.command)
    if kind is None:
        return vt.NavItem(vt.NavKind.JUMP)
    return vt.NavItem(kind, relative_alt=item.frame == mi.FRAME_RELATIVE, param1=item.param1, param2=item.param2,
                      param3=item.param3, param4=item.param4, lat_deg=item.lat_deg, lon_deg=item.lon_deg,
                      alt_m=item.alt_m)


class VehicleEdge:
    """:class:`VehiclePort` over a core :class:`autopilot.vehicle.Vehicle` (``.vehicle``)."""

    def __init__(self, vehicle: Vehicle):
        self.vehicle = vehicle

    def __getattr__(self, name: str):
        """Anything else is the core vehicle's (``on_sensor``, ``on_gps``, ``params``, ``guidance``, ...), for
        whoever drives the vehicle through the edge (the process, in-memory tests)."""
        if name == "vehicle" or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.vehicle, name)

    @classmethod
    def in_work_dir(cls, workdir: str | Path | None = None, rate_hz: float = hil.DEFAULT_RATE_HZ) -> "VehicleEdge":
        """A vehicle whose parameters persist in ``workdir`` (None: in memory only)."""
        params = ParamStore.in_work_dir(workdir) if workdir is not None else ParamStore()
        return cls(Vehicle(params, rate_hz=rate_hz))

    # ---- VehiclePort -----------------------------------------------------------------------------

    def arm(self, force: bool) -> Result:
        return mav_result(self.vehicle.arm(force))

    def disarm(self, force: bool) -> Result:
        return mav_result(self.vehicle.disarm(force))

    def set_mode(self, custom_mode: int) -> Result:
        try:
            mode = flight_mode(Mode(custom_mode))
        except (ValueError, KeyError):
            return mavlink.MAV_RESULT_DENIED, "unknown mode"
        return mav_result(self.vehicle.set_mode(mode))

    def takeoff(self, alt_amsl_m: float | None) -> Result:
        return mav_result(self.vehicle.takeoff(alt_amsl_m))

    def land(self) -> Result:
        return mav_result(self.vehicle.land())

    def rtl(self) -> Result:
        return mav_result(self.vehicle.rtl())

    def mission_start(self, first: int, last: int | None) -> Result:
        return mav_result(self.vehicle.mission_start(first, last))

    def reposition(self, lat_deg, lon_deg, alt_amsl_m, yaw_rad, speed_m_s, hold_mode) -> Result:
        return mav_result(self.vehicle.reposition(lat_deg, lon_deg, alt_amsl_m, yaw_rad, speed_m_s, hold_mode))

    def set_home(self, lat_deg, lon_deg, alt_amsl_m) -> Result:
        return mav_result(self.vehicle.set_home(lat_deg, lon_deg, alt_amsl_m))

    def change_speed(self, speed_m_s, ground) -> Result:
        return mav_result(self.vehicle.change_speed(speed_m_s, ground))

    def calibrate(self, kind: Calibration) -> Result:
        return mav_result(self.vehicle.calibrate(kind))

    def reboot(self, shutdown: bool) -> Result:
        return mav_result(self.vehicle.reboot(shutdown))

    def manual_control(self, mc: ManualControl) -> None:
        self.vehicle.sticks(vt.Sticks(mc.t_us, mc.roll, mc.pitch, mc.yaw, mc.throttle))

    def rc_override(self, rc: RcOverride) -> None:
        """The raw override; the services turn it into sticks (:mod:`autopilot.services.sticks`) and call
        :meth:`manual_control`, this vehicle's one stick input (STABILIZED, ALTCTL, POSCTL)."""

    def position_target(self, t: PositionTarget) -> None:
        self.vehicle.offboard(vt.OffboardTarget(t.t_us, t.is_global, t.frame in RELATIVE_FRAMES, t.position,
                                                t.yaw_rad))

    # ---- missions (the mission service's subscribers) --------------------------------------------

    def set_mission(self, items) -> None:
        self.vehicle.set_mission(tuple(nav_item(i) for i in items))

    def set_mission_current(self, seq: int) -> None:
        self.vehicle.set_mission_current(seq)

    # ---- what goes out -----------------------------------------------------------------------------

    def snapshot(self) -> VehicleSnapshot:
        """Everything the telemetry streams report, now (see VehicleSnapshot)."""
        kw = self.vehicle.report.fields()
        return VehicleSnapshot(custom_mode=int(px4_mode(kw.pop("mode"))), system_status=HEALTH[kw.pop("health")],
                               landed_state=LANDED[kw.pop("landed")],
                               mission_state=mavlink.MISSION_STATE_COMPLETE if kw.pop("mission_complete") else None,
                               **kw)

    def attitude_snapshot(self) -> VehicleSnapshot:
        """The time and the attitude only, every other field at its default: what the streams of
        ``telemetry.ATTITUDE_ONLY`` read, at a tick when nothing else is due (GroundServices.tick
        ``attitude_only``; the full snapshot costs several times more, and those ticks are most of them)."""
        v = self.vehicle
        return VehicleSnapshot(t_us=v.t_us, **v.report.attitude_fields())

    def tick_snapshot(self, streams, t_us: int) -> tuple[VehicleSnapshot | None, bool]:
        """``(snapshot, attitude_only)`` for ``GroundServices.tick`` at ``t_us`` (``streams``: its
        StreamScheduler): none while no stream is due, the attitude only while nothing else is."""
        if t_us < streams.next_due_us():
            return None, False
        if t_us < streams.next_due_us(beyond_attitude=True):
            return self.attitude_snapshot(), True
        return self.snapshot(), False

    def drain_events(self, services) -> list:
        """The vehicle's STATUSTEXTs, mission progress and finished commands as the services' messages
        (``services``: the GroundServices); the vehicle's queues are emptied."""
        v, out = self.vehicle, []
        for severity, text in v.texts:
            out += services.statustext(text, int(severity))
        for seq in v.current_changes:
            out += services.mission_set_current(seq)
        for seq in v.reached:
            out += services.mission_item_reached(seq)
        for _kind, outcome in v.completed:           # every calibration is one PREFLIGHT_CALIBRATION
            out += services.command_complete(mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, RESULT[outcome])
        v.texts.clear(), v.current_changes.clear(), v.reached.clear(), v.completed.clear()
        return out
