"""Flight modes and navigation: what the helicopter should do now, as a controller Setpoint.

Pure logic over explicit inputs (no I/O, no clock): the vehicle calls
:meth:`Guidance.update` from the 12 Hz task with a :class:`NavInput` and gets
a :class:`autopilot.control.controller.Setpoint` plus events (STATUSTEXT
lines, mission items reached, a request to disarm after touch-down).

Frames: positions local NED at home (m), altitudes up-positive above home (m,
the barometric datum), headings true (rad).

Modes (:class:`autopilot.vehicle_types.FlightMode`; on the wire PX4's layout, :mod:`autopilot.services.modes`):

==============  ==============================================================
STABILIZED      attitude from MANUAL_CONTROL sticks, stick collective
ALTCTL          sticks tilt, altitude held (throttle stick = climb rate)
POSCTL          hover at a point (the report's hover, Sec. VI); sticks move it
AUTO.TAKEOFF    spool up, climb above the take-off point, then AUTO.LOITER
AUTO.LOITER     hold a point (DO_REPOSITION moves it)
AUTO.MISSION    the mission items, one after another (take-off first on the ground)
AUTO.RTL        climb to RTL_ALT, fly home, hover RTL_LAND_DELAY, land
AUTO.LAND       descend at LAND_SPEED, detect touch-down, disarm
OFFBOARD        SET_POSITION_TARGET_* points; hold when they stop
==============  ==============================================================
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum, auto

from autopilot.control.controller import Setpoint
from autopilot.mission_exec import MissionExecutor, _Leg
from autopilot.vehicle_types import (Current, Disarm, FlightMode, ModeChanged, NavKind, OffboardTarget, Severity,
                                     Spin, Sticks, Text)
from link import geo
from link.units import wrap_pi

OFFBOARD_TIMEOUT_US = 500_000       # a setpoint stream older than this: hold (PX4: COM_OF_LOSS_T 0.5 s)
TOUCHDOWN_CLIMB_M_S = 0.2           # |climb| below this while descending ...
TOUCHDOWN_TIME_US = 1_500_000       # ... for this long = landed
TOUCHDOWN_ALT_M = 3.0               # ... and no higher than this above home (baro drift allowed for)
TOUCHDOWN_COL_MARGIN = 0.1          # ... with the collective this far below COL_HOVER
LIFTOFF_M = 0.5                     # above the take-off altitude = in the air
ALT_REACHED_M = 0.5
STICK_TILT_RAD = 0.35
STICK_YAW_RATE = 1.5                # rad/s at full stick
STICK_CLIMB_M_S = 2.0
STICK_SPEED_M_S = 3.0               # POSCTL: full stick moves the hold point this fast
MANUAL_TIMEOUT_US = 1_000_000
MAG_SPIN_RATE_RAD_S = math.radians(30.0)    # magnetometer calibration spin: the heading target turns this fast ...
MAG_SPIN_ANGLE_RAD = math.radians(400.0)    # ... through this angle, then returns to the heading before the spin
MAG_SPIN_MODES = (FlightMode.AUTO_LOITER, FlightMode.POSCTL)
NEEDS_POSITION = (FlightMode.POSCTL, FlightMode.AUTO_LOITER, FlightMode.AUTO_MISSION, FlightMode.AUTO_RTL,
                  FlightMode.OFFBOARD)


class Phase(Enum):
    """Where a mode is in its sequence."""
    IDLE = auto()
    HOLD = auto()          # POSCTL, AUTO.LOITER, ...
    SPOOL = auto()         # AUTO.TAKEOFF: rotor to governor speed
    CLIMB = auto()         # AUTO.TAKEOFF, AUTO.RTL
    RETURN = auto()        # AUTO.RTL: fly home
    WAIT = auto()          # AUTO.RTL: hover over home
    DESCEND = auto()       # AUTO.LAND
    RUN = auto()           # AUTO.MISSION
    TRACK = auto()         # OFFBOARD: following the setpoints
    STALE = auto()         # OFFBOARD: setpoints stopped, holding


@dataclass(frozen=True, slots=True)
class NavInput:
    """What guidance sees at one 12 Hz run."""
    t_us: int
    armed: bool
    spooled: bool                          # rotor at governor speed: the loops are flying
    pos_ne_m: tuple[float, float] | None   # None: no GPS position
    alt_m: float                           # barometric, above home, up +
    climb_m_s: float                       # up +
    yaw_rad: float
    params: dict
    collective: float = 0.0                # the plate collective of the last 12 Hz run (u_col)


@dataclass
class Guidance(MissionExecutor):
    """Mode state machine and mission executor.  See the module docstring."""
    home: tuple[float, float, float] | None = None    # lat, lon, alt AMSL: the NED origin
    mode: FlightMode = FlightMode.POSCTL
    phase: Phase = Phase.IDLE
    hold_ne: tuple[float, float] = (0.0, 0.0)
    hold_alt: float = 0.0
    heading: float = 0.0                # psi_DES
    takeoff_alt: float = 0.0
    after_takeoff: FlightMode = FlightMode.AUTO_LOITER
    cruise_m_s: float | None = None     # DO_CHANGE_SPEED; None = NAV_SPEED_MAX
    mission: tuple = ()
    seq: int = 0
    mission_done: bool = False
    jumps: dict = field(default_factory=dict)
    leg: _Leg | None = None
    in_air: bool = False
    still_since_us: int | None = None
    phase_since_us: int = 0
    manual: Sticks | None = None        # the latest stick input
    offboard: OffboardTarget | None = None   # the latest offboard setpoint
    gps_lost: bool = False
    events: list = field(default_factory=list)
    mag_spin: Spin = Spin.NONE          # the magnetometer calibration spin (the vehicle's calibration reads it)
    mag_spin_t0_us: int = 0
    mag_spin_heading0: float = 0.0

    # ---- helpers -------------------------------------------------------------------------------

    def say(self, text: str, severity: Severity = Severity.INFO) -> None:
        self.events.append(Text(text, Severity(severity)))

    def to_ne(self, lat: float, lon: float) -> tuple[float, float]:
        n, e, _ = geo.geodetic_to_ned(lat, lon, self.home[2], self.home[0], self.home[1], self.home[2])
        return (n, e)

    def rel_alt(self, item) -> float | None:
        if not math.isfinite(item.alt_m):
            return None
        if not item.relative_alt:
            return item.alt_m - self.home[2]
        return item.alt_m

    def _speed(self, p) -> float:
        return self.cruise_m_s if self.cruise_m_s else p["NAV_SPEED_MAX"]

    def _enter(self, mode: FlightMode, phase: Phase, t_us: int) -> None:
        if mode != self.mode:
            self.events.append(ModeChanged(mode))
        self.mode, self.phase, self.phase_since_us = mode, phase, t_us
        self.still_since_us = None

    def _hold_here(self, x: NavInput) -> None:
        if x.pos_ne_m is not None:
            self.hold_ne = x.pos_ne_m
        self.hold_alt = x.alt_m
        self.heading = x.yaw_rad

    # ---- mode requests (from commands) ---------------------------------------------------------

    def safe_hold(self, x: NavInput, land: bool = False) -> None:
        """After a fault: forget the mode's targets and hover where the vehicle is (AUTO.LOITER at the
        default speed), or land there."""
        self.leg, self.cruise_m_s, self.offboard, self.mag_spin = None, None, None, Spin.NONE
        if x.pos_ne_m is None:
            self.hold_ne = (0.0, 0.0)       # no fix (the no-GPS failsafe flies level): a finite target at least
        if land:
            self.land(x)
            return
        self._hold_here(x)
        self._enter(FlightMode.AUTO_LOITER, Phase.HOLD, x.t_us)

    def set_mode(self, mode: FlightMode, x: NavInput) -> str | None:
        """Switch mode; None if accepted, else the reason."""
        if mode in NEEDS_POSITION and x.pos_ne_m is None:
            return f"{mode.name} needs a GPS position"
        if mode == FlightMode.OFFBOARD and (self.offboard is None or x.t_us - self.offboard.t_us > OFFBOARD_TIMEOUT_US):
            return "OFFBOARD needs a setpoint stream first"
        if mode == FlightMode.AUTO_MISSION:
            return self.mission_start(self.seq if not self.mission_done else 0, x)
        if mode == FlightMode.AUTO_TAKEOFF:
            return self.takeoff(None, x)
        if mode == FlightMode.AUTO_RTL:
            return self.rtl(x)
        if mode == FlightMode.AUTO_LAND:
            return self.land(x)
        self._hold_here(x)
        self._enter(mode, Phase.HOLD, x.t_us)
        return None

    def takeoff(self, alt_rel_m: float | None, x: NavInput, then: FlightMode = FlightMode.AUTO_LOITER) -> str | None:
        if not x.armed:
            return "takeoff denied: not armed"
        if x.pos_ne_m is None:
            return "takeoff denied: no GPS position"
        self._hold_here(x)
        target = x.params["MIS_TAKEOFF_ALT"] if alt_rel_m is None else alt_rel_m
        if self.in_air:
            target = max(target, x.alt_m)
        self.takeoff_alt = target
        self.after_takeoff = then
        self._enter(FlightMode.AUTO_TAKEOFF, Phase.CLIMB if self.in_air else Phase.SPOOL, x.t_us)
        self.say(f"takeoff to {target:.1f} m")
        return None

    def land(self, x: NavInput) -> str | None:
        self._hold_here(x)
        self._enter(FlightMode.AUTO_LAND, Phase.DESCEND, x.t_us)
        self.say("landing")
        return None

    def rtl(self, x: NavInput) -> str | None:
        if x.pos_ne_m is None or self.home is None:
            return "RTL denied: no position or no home"
        if not self.in_air:
            return "RTL denied: on the ground"
        self._hold_here(x)
        self.hold_alt = max(x.alt_m, x.params["RTL_ALT"])
        self._enter(FlightMode.AUTO_RTL, Phase.CLIMB, x.t_us)
        self.say("returning to launch")
        return None

    def reposition(self, ne: tuple[float, float], alt_rel: float | None, yaw: float | None,
                   speed: float | None, x: NavInput) -> str | None:
        if not self.in_air:
            return "reposition denied: on the ground"
        self.hold_ne = ne
        if alt_rel is not None:
            self.hold_alt = alt_rel
        if yaw is not None:
            self.heading = yaw
        if speed is not None and speed > 0:
            self.cruise_m_s = speed
        if self.mode != FlightMode.AUTO_LOITER:
            self._enter(FlightMode.AUTO_LOITER, Phase.HOLD, x.t_us)
        return None

    def mission_start(self, first: int, x: NavInput) -> str | None:
        if not self.mission:
            return "mission start denied: no mission"
        if not x.armed:
            return "mission start denied: not armed"
        if x.pos_ne_m is None:
            return "mission start denied: no GPS position"
        self.seq = max(0, min(first, len(self.mission) - 1))
        self.mission_done = False
        self.jumps = {}
        self.leg = None
        self.events.append(Current(self.seq))
        if not self.in_air:
            alt = None
            for it in self.mission[self.seq:]:
                if it.has_position() and self.rel_alt(it) is not None:
                    alt = self.rel_alt(it)
                    break
            first_item = self.mission[self.seq]
            if first_item.kind == NavKind.TAKEOFF and self.rel_alt(first_item) is not None:
                alt = self.rel_alt(first_item)
            return self.takeoff(alt, x, then=FlightMode.AUTO_MISSION)
        self._enter(FlightMode.AUTO_MISSION, Phase.RUN, x.t_us)
        return None

    def set_mission(self, items: tuple, x_t_us: int) -> None:
        """A new mission (uploaded in flight too): keep flying it from the same index if possible."""
        self.mission = tuple(items)
        self.jumps = {}
        self.leg = None
        if self.seq >= len(self.mission):
            self.seq = max(0, len(self.mission) - 1)
            self.mission_done = self.mode == FlightMode.AUTO_MISSION
        if self.mode == FlightMode.AUTO_MISSION and not self.mission:
            self._enter(FlightMode.AUTO_LOITER, Phase.HOLD, x_t_us)

    def set_current(self, seq: int) -> None:
        self.seq = seq
        self.leg = None
        self.mission_done = False

    # ---- the 12 Hz step ------------------------------------------------------------------------

    def update(self, x: NavInput) -> Setpoint:
        self._mag_spin(x)
        if not x.armed:
            self.in_air = False
            self.still_since_us = None
            if x.pos_ne_m is not None:
                self.hold_ne = x.pos_ne_m
            self.hold_alt, self.heading = x.alt_m, x.yaw_rad
            return Setpoint(armed=False)

        self._detect_liftoff(x)
        if x.pos_ne_m is None and self.mode not in (FlightMode.STABILIZED, FlightMode.ALTCTL):
            return self._no_gps(x)
        if self.gps_lost:
            self.gps_lost = False
            self.say("GPS back")

        if self.mode == FlightMode.STABILIZED:
            return self._stabilized(x)
        if self.mode == FlightMode.ALTCTL:
            return self._altctl(x)
        if self.mode == FlightMode.POSCTL:
            return self._posctl(x)
        if self.mode == FlightMode.AUTO_TAKEOFF:
            return self._takeoff(x)
        if self.mode == FlightMode.AUTO_MISSION:
            return self._mission(x)
        if self.mode == FlightMode.AUTO_RTL:
            return self._rtl(x)
        if self.mode == FlightMode.AUTO_LAND:
            return self._land(x)
        if self.mode == FlightMode.OFFBOARD:
            return self._offboard(x)
        return self._hold(x)      # AUTO_LOITER

    def start_mag_spin(self, t_us: int) -> str | None:
        """Turn the heading target through MAG_SPIN_ANGLE_RAD in the hover (magnetometer calibration).

        Only hovering in AUTO.LOITER or POSCTL; None if started, else the reason.  ``mag_spin``
        is TURNING until the target is back at the previous heading (DONE), or ABORTED
        when the hover ends first (mode change, landing, disarm)."""
        if not self.in_air or self.mode not in MAG_SPIN_MODES:
            return "calibration spin: hover in AUTO.LOITER or POSCTL first"
        self.mag_spin, self.mag_spin_t0_us, self.mag_spin_heading0 = Spin.TURNING, t_us, self.heading
        self.say(f"calibration spin: {math.degrees(MAG_SPIN_ANGLE_RAD):.0f} deg at "
                 f"{math.degrees(MAG_SPIN_RATE_RAD_S):.0f} deg/s")
        return None

    def _mag_spin(self, x: NavInput) -> None:
        if self.mag_spin != Spin.TURNING:
            return
        if not x.armed or not self.in_air or self.mode not in MAG_SPIN_MODES:
            self.mag_spin = Spin.ABORTED
            return
        turned = MAG_SPIN_RATE_RAD_S * (x.t_us - self.mag_spin_t0_us) * 1e-6
        if turned >= MAG_SPIN_ANGLE_RAD:
            self.heading, self.mag_spin = self.mag_spin_heading0, Spin.DONE
        else:
            self.heading = float(wrap_pi(self.mag_spin_heading0 + turned))

    def _detect_liftoff(self, x: NavInput) -> None:
        if not self.in_air and x.spooled and x.alt_m > LIFTOFF_M and self.mode != FlightMode.AUTO_LAND:
            self.in_air = True

    def _hold(self, x: NavInput, speed: float | None = None) -> Setpoint:
        p = x.params
        return Setpoint.hover(self.hold_ne[0], self.hold_ne[1], self.hold_alt, self.heading,
                              speed_max_m_s=speed if speed is not None else self._speed(p),
                              climb_rate_m_s=p["MIS_TKO_SPEED"])

    def _sticks(self, x: NavInput):
        mc = self.manual
        if mc is None or x.t_us - mc.t_us > MANUAL_TIMEOUT_US:
            return 0.0, 0.0, 0.0, 0.5
        f = lambda v, d=0.0: d if v is None or not math.isfinite(v) else v  # noqa: E731
        return f(mc.roll), f(mc.pitch), f(mc.yaw), f(mc.throttle, 0.5)

    def _stabilized(self, x: NavInput) -> Setpoint:
        roll, pitch, yaw, thr = self._sticks(x)
        p = x.params
        col = p["COL_HOVER"] + (thr - 0.5) * 2.0 * (p["COL_MAX"] - p["COL_HOVER"] if thr > 0.5
                                                     else p["COL_HOVER"] - p["COL_MIN"])
        return Setpoint.stabilized(roll * STICK_TILT_RAD, -pitch * STICK_TILT_RAD, yaw * STICK_YAW_RATE, col)

    def _altctl(self, x: NavInput) -> Setpoint:
        roll, pitch, yaw, thr = self._sticks(x)
        return Setpoint.altitude_hold(roll * STICK_TILT_RAD, -pitch * STICK_TILT_RAD, yaw * STICK_YAW_RATE,
                                      (thr - 0.5) * 2.0 * STICK_CLIMB_M_S)

    def _posctl(self, x: NavInput) -> Setpoint:
        roll, pitch, yaw, thr = self._sticks(x)
        dt = 1.0 / x.params["CTL_ATT_HZ"]
        if abs(roll) > 0.05 or abs(pitch) > 0.05:       # sticks move the hold point, body axes
            c, s = math.cos(x.yaw_rad), math.sin(x.yaw_rad)
            fwd, right = pitch * STICK_SPEED_M_S * dt, roll * STICK_SPEED_M_S * dt
            self.hold_ne = (self.hold_ne[0] + c * fwd - s * right, self.hold_ne[1] + s * fwd + c * right)
        if abs(thr - 0.5) > 0.05:
            self.hold_alt += (thr - 0.5) * 2.0 * STICK_CLIMB_M_S * dt
        if abs(yaw) > 0.05:
            self.heading = float(wrap_pi(self.heading + yaw * STICK_YAW_RATE * dt))
        return self._hold(x)

    def _takeoff(self, x: NavInput) -> Setpoint:
        p = x.params
        if self.phase == Phase.SPOOL:
            if not x.spooled:
                return Setpoint.hover(self.hold_ne[0], self.hold_ne[1], x.alt_m, self.heading)
            self.phase = Phase.CLIMB
            self.hold_alt = x.alt_m
        sp = Setpoint.hover(self.hold_ne[0], self.hold_ne[1], self.takeoff_alt, self.heading,
                            climb_rate_m_s=p["MIS_TKO_SPEED"], speed_max_m_s=self._speed(p))
        if x.alt_m >= self.takeoff_alt - ALT_REACHED_M:
            self.in_air = True
            self.hold_alt = self.takeoff_alt
            self.say("takeoff complete")
            if self.after_takeoff == FlightMode.AUTO_MISSION:
                self._enter(FlightMode.AUTO_MISSION, Phase.RUN, x.t_us)
            else:
                self._enter(FlightMode.AUTO_LOITER, Phase.HOLD, x.t_us)
        return sp

    def _land(self, x: NavInput, level: bool = False) -> Setpoint:
        p = x.params
        # touch-down (PX4's land detector, in short): not descending although the altitude loop has
        # taken the collective well below hover, low above home, for TOUCHDOWN_TIME_US; a stalled
        # descent in the air keeps the collective near hover and is not taken for the ground
        on_ground = (abs(x.climb_m_s) < TOUCHDOWN_CLIMB_M_S and x.alt_m < TOUCHDOWN_ALT_M
                     and x.collective < p["COL_HOVER"] - TOUCHDOWN_COL_MARGIN)
        if on_ground and x.t_us - self.phase_since_us > 2_000_000:
            if self.still_since_us is None:
                self.still_since_us = x.t_us
            elif x.t_us - self.still_since_us > TOUCHDOWN_TIME_US:
                self.in_air = False
                self.say("landed")
                self.events.append(Disarm("landed"))
                self.still_since_us = None
        else:
            self.still_since_us = None
        if level:
            return Setpoint.altitude_hold(0.0, 0.0, 0.0, -p["LAND_SPEED"])
        return Setpoint.hover(self.hold_ne[0], self.hold_ne[1], x.alt_m - 5.0, self.heading,
                              climb_rate_m_s=p["LAND_SPEED"])

    def _rtl(self, x: NavInput) -> Setpoint:
        p = x.params
        if self.phase == Phase.CLIMB:
            if x.alt_m >= self.hold_alt - ALT_REACHED_M:
                self.phase, self.phase_since_us = Phase.RETURN, x.t_us
            return self._hold(x)
        if self.phase == Phase.RETURN:
            self.hold_ne = (0.0, 0.0)
            if math.hypot(*x.pos_ne_m) < p["NAV_ACC_RAD"]:
                self.phase, self.phase_since_us = Phase.WAIT, x.t_us
            return self._hold(x)
        if self.phase == Phase.WAIT:
            if x.t_us - self.phase_since_us >= p["RTL_LAND_DELAY"] * 1e6:
                self.land(x)
                self.hold_ne = (0.0, 0.0)
            return self._hold(x)
        return self._hold(x)

    def _offboard(self, x: NavInput) -> Setpoint:
        t = self.offboard
        if t is None or x.t_us - t.t_us > OFFBOARD_TIMEOUT_US:
            if self.phase != Phase.STALE:
                self.phase = Phase.STALE
                self._hold_here(x)
                self.say("offboard setpoints stopped: holding", Severity.WARNING)
            return self._hold(x)
        if self.phase == Phase.STALE:
            self.say("offboard setpoints resumed")
        self.phase = Phase.TRACK
        if t.position is not None:
            if t.is_global:
                lat, lon, alt = t.position
                self.hold_ne = self.to_ne(lat, lon)
                self.hold_alt = alt if t.relative_alt else alt - self.home[2]
            else:
                n, e, d = t.position
                self.hold_ne, self.hold_alt = (n, e), -d
        if t.yaw_rad is not None:
            self.heading = t.yaw_rad
        return self._hold(x)

    def _no_gps(self, x: NavInput) -> Setpoint:
        """GPS lost: hold level attitude and altitude a moment, then land (issue 4 failsafe)."""
        if not self.gps_lost:
            self.gps_lost = True
            self.say("GPS lost: holding level, landing", Severity.CRITICAL)
            self._enter(FlightMode.AUTO_LAND, Phase.DESCEND, x.t_us)
        if self.in_air:
            return self._land(x, level=True)
        return Setpoint.altitude_hold(0.0, 0.0, 0.0, -x.params["LAND_SPEED"])
