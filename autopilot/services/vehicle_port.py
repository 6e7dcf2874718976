"""The boundary between the ground-station services and the vehicle: what they ask of it, what it tells them.

:class:`autopilot.services.vehicle_edge.VehicleEdge` implements
:class:`VehiclePort` (the flight modes, arming, navigation) over the flight
core's Vehicle and fills a :class:`VehicleSnapshot` for every telemetry tick.
Services never reach into the vehicle otherwise.

Every command method returns ``(mav_result, reason)``: a ``MAV_RESULT`` value
(``ACCEPTED``, ``DENIED``, ``TEMPORARILY_REJECTED``, ``FAILED``,
``IN_PROGRESS``, ``UNSUPPORTED``) and, when not accepted, a short reason that
the ground station gets as a STATUSTEXT (``"arming denied: GPS no fix"``).
Units are SI; angles in radians; altitudes AMSL in metres unless named
otherwise.  ``None`` means "not given, use your default" (MAVLink's NaN).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from autopilot import vehicle_types
from link.mavlink import mavlink

Result = tuple[int, "str | None"]
ACCEPTED: Result = (mavlink.MAV_RESULT_ACCEPTED, None)


# PREFLIGHT_CALIBRATION kinds (param1 = 1 gyro, param2 = 1 mag, param3 = 1 baro, param5 = 2 level): the
# flight core's enum, defined once there
Calibration = vehicle_types.Calibration


@dataclass(frozen=True, slots=True)
class ManualControl:
    """MANUAL_CONTROL, normalised: pitch/roll/yaw -1..1, throttle 0..1 (NaN = axis not sent)."""

    t_us: int
    pitch: float          # x, forward positive
    roll: float           # y, right positive
    throttle: float       # z, 0..1 (PX4: 0..1000 -> 0..1)
    yaw: float            # r, clockwise positive
    buttons: int
    source_system: int


@dataclass(frozen=True, slots=True)
class RcOverride:
    """RC_CHANNELS_OVERRIDE: ``channels_us[i]`` for channel i+1, None = not overridden / released."""

    t_us: int
    channels_us: tuple[int | None, ...]
    source_system: int


@dataclass(frozen=True, slots=True)
class PositionTarget:
    """SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT with the ignored fields (type_mask) set to None.

    ``is_global``: position is ``(lat_deg, lon_deg, alt_m)`` in ``frame``
    (MAV_FRAME_GLOBAL_INT = AMSL, _RELATIVE_ALT_INT = above home); otherwise
    ``(x, y, z)`` metres in local NED (``frame`` MAV_FRAME_LOCAL_NED, or a
    body frame if the sender said so).  Velocity NED m/s, acceleration m/s^2,
    yaw rad, yaw_rate rad/s.
    """

    t_us: int
    is_global: bool
    frame: int
    position: tuple[float, float, float] | None
    velocity_m_s: tuple[float, float, float] | None
    accel_m_s2: tuple[float, float, float] | None
    yaw_rad: float | None
    yaw_rate_rad_s: float | None
    type_mask: int
    source_system: int


@runtime_checkable
class VehiclePort(Protocol):
    """What the command service calls.  Each returns ``(MAV_RESULT, reason or None)``."""

    def arm(self, force: bool) -> Result:
        """Arm after the pre-arm checks (``force``: skip them, MAVLink magic 21196)."""

    def disarm(self, force: bool) -> Result:
        """Disarm (only on the ground unless ``force``)."""

    def set_mode(self, custom_mode: int) -> Result:
        """Switch to a PX4 custom_mode (:class:`autopilot.services.modes.Mode`)."""

    def takeoff(self, alt_amsl_m: float | None) -> Result:
        """Climb above the current position to ``alt_amsl_m`` (None: the takeoff-altitude parameter above home)."""

    def land(self) -> Result: ...

    def rtl(self) -> Result: ...

    def mission_start(self, first: int, last: int | None) -> Result:
        """Fly the mission from item ``first`` (taking off first when on the ground)."""

    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl_m: float | None,
                   yaw_rad: float | None, speed_m_s: float | None, hold_mode: bool) -> Result:
        """Go to a point and hold there (DO_REPOSITION; ``hold_mode`` = param2 bit 0)."""

    def set_home(self, lat_deg: float | None, lon_deg: float | None, alt_amsl_m: float | None) -> Result:
        """New home; all None = the current position."""

    def change_speed(self, speed_m_s: float | None, ground: bool) -> Result:
        """Cruise speed (None = back to the default)."""

    def calibrate(self, kind: Calibration) -> Result:
        """Start a calibration; return IN_PROGRESS or ACCEPTED, report completion with a STATUSTEXT."""

    def reboot(self, shutdown: bool) -> Result:
        """PREFLIGHT_REBOOT_SHUTDOWN (only when disarmed); on ACCEPTED the process exits (and ``minirotor sitl``
        starts a new one for a reboot)."""

    def manual_control(self, mc: ManualControl) -> None: ...

    def rc_override(self, rc: RcOverride) -> None: ...

    def position_target(self, target: PositionTarget) -> None:
        """An offboard setpoint; the vehicle holds when they stop coming."""


@dataclass(slots=True)
class VehicleSnapshot:
    """Everything telemetry reports, at one instant (``t_us`` = simulated time since boot).

    Read-only by convention, not frozen: the edge builds one at the fastest stream rate (12 Hz), and a
    frozen dataclass's ``__init__`` sets each of its ~60 fields through ``object.__setattr__``, four
    times the cost of plain slot stores (about 2 % of the autopilot's CPU per sample).  Make a changed
    copy with ``dataclasses.replace``; never assign to a snapshot the services were given.

    Angles rad, rates rad/s, positions degrees / metres, velocities NED m/s,
    quaternion scalar-last ``[x, y, z, w]`` (converted at the MAVLink edge).
    Leave a field at its default when you do not have it.
    """

    t_us: int = 0
    armed: bool = False
    custom_mode: int = 0                   # PX4 layout (modes.Mode)
    intended_mode: int | None = None       # the mode asked for, if it differs (CURRENT_MODE)
    system_status: int = mavlink.MAV_STATE_STANDBY
    landed_state: int = mavlink.MAV_LANDED_STATE_ON_GROUND
    # attitude (estimate)
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    q_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    rates_b_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # position (estimate)
    lat_deg: float = math.nan
    lon_deg: float = math.nan
    alt_amsl_m: float = math.nan
    pos_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)     # from home
    vel_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    airspeed_m_s: float = 0.0
    throttle_pct: float = 0.0
    # home (None = not set yet)
    home_lat_deg: float | None = None
    home_lon_deg: float | None = None
    home_alt_amsl_m: float | None = None
    # GPS receiver
    gps_fix_type: int = 0                  # GPS_FIX_TYPE
    gps_satellites: int = 0
    gps_lat_deg: float = math.nan
    gps_lon_deg: float = math.nan
    gps_alt_amsl_m: float = math.nan
    gps_eph_m: float = math.nan
    gps_epv_m: float = math.nan
    gps_vel_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # raw sensors (body FRD)
    accel_b_m_s2: tuple[float, float, float] = (0.0, 0.0, -9.80665)
    gyro_b_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mag_b_gauss: tuple[float, float, float] = (0.0, 0.0, 0.0)
    abs_pressure_hpa: float = 1013.25
    diff_pressure_hpa: float = 0.0
    temperature_c: float = 15.0
    # power
    battery_voltage_v: float = math.nan
    battery_current_a: float = math.nan
    battery_remaining_pct: int = -1
    # health (SYS_STATUS); present/enabled are taken as True for the sensors the plant provides
    gyro_ok: bool = True
    accel_ok: bool = True
    mag_ok: bool = True
    baro_ok: bool = True
    gps_ok: bool = True
    estimator_ok: bool = True
    prearm_ok: bool = False
    load_pct: float = 0.0
    # the scheduler's counts since start (autopilot.scheduler: deadlines missed / compute over budget),
    # sent as SYS_STATUS errors_count1 / errors_count2 (saturating at 65535)
    sched_slips: int = 0
    sched_overruns: int = 0
    # faults caught in the flight core's 120 Hz path (exceptions, non-finite values), SYS_STATUS errors_count3
    core_faults: int = 0
    # outputs: PWM microseconds for channels 1..8 (0 = unused)
    servo_us: tuple[int, ...] = (0,) * 8
    # control variables for NAMED_VALUE_FLOAT (names <= 10 characters), e.g. ("phi_true", 0.01)
    control_vars: tuple[tuple[str, float], ...] = ()
    # mission progress (MISSION_CURRENT.mission_state, modes: in AUTO.MISSION)
    mission_state: int | None = None
    # the last SIM_STATE from the plant (a link.hil_codec.SimState or a pymavlink message), forwarded unchanged
    sim_state: Any = field(default=None, compare=False)
    sim_state_t_us: int = 0                # the simulated time of that truth sample
