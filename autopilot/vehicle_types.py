"""The flight core's own vocabulary: modes, results, events, stick and offboard inputs, mission items.

The core (vehicle, guidance, mission executor, scheduler) speaks only these
types; the ground-station edge (:mod:`autopilot.services.vehicle_edge`) turns
MAVLink's numbers into them and back: PX4 custom_mode <-> :class:`FlightMode`
(:mod:`autopilot.services.modes`), MAV_RESULT <-> :class:`Outcome`, MAV_CMD
mission items <-> :class:`NavItem`.  No MAVLink here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum, IntEnum, auto


class FlightMode(Enum):
    """The modes the vehicle flies (guidance.py's table)."""
    STABILIZED = auto()
    ALTCTL = auto()
    POSCTL = auto()
    AUTO_TAKEOFF = auto()
    AUTO_LOITER = auto()
    AUTO_MISSION = auto()
    AUTO_RTL = auto()
    AUTO_LAND = auto()
    OFFBOARD = auto()


class Outcome(Enum):
    """What a request to the vehicle came to (the edge sends it as MAV_RESULT)."""
    ACCEPTED = auto()
    DENIED = auto()
    TEMPORARILY_REJECTED = auto()
    FAILED = auto()
    IN_PROGRESS = auto()
    UNSUPPORTED = auto()


Result = tuple[Outcome, "str | None"]       # the outcome and, when not accepted, the reason (a STATUSTEXT)
ACCEPTED: Result = (Outcome.ACCEPTED, None)


class Severity(IntEnum):
    """STATUSTEXT severity: the syslog levels (RFC 5424), which MAV_SEVERITY numbers the same way."""
    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


class Calibration(Enum):
    """The sensor calibrations the vehicle runs (PREFLIGHT_CALIBRATION at the edge)."""
    GYRO = "gyro"            # gyro bias, vehicle still
    MAG = "mag"              # magnetometer hard-iron offsets (rotate the vehicle)
    BARO = "baro"            # ground pressure / altitude reference
    LEVEL = "level"          # board level (roll/pitch trim) while standing level


class Landed(Enum):
    ON_GROUND = auto()
    TAKEOFF = auto()
    IN_AIR = auto()
    LANDING = auto()


class Spin(Enum):
    """The magnetometer calibration's hover spin (guidance turns, the calibration reads it)."""
    NONE = auto()
    TURNING = auto()
    DONE = auto()
    ABORTED = auto()


class Health(Enum):
    """The vehicle's overall state (HEARTBEAT system_status at the edge)."""
    STANDBY = auto()          # disarmed
    ACTIVE = auto()           # armed
    CRITICAL = auto()         # armed with a failsafe active (GPS or GCS lost)


# ---- events from guidance to the vehicle (one 12 Hz run's worth) -------------------------------

@dataclass(frozen=True, slots=True)
class Text:
    """A STATUSTEXT line."""
    text: str
    severity: Severity = Severity.INFO


@dataclass(frozen=True, slots=True)
class Reached:
    """Mission item ``seq`` reached."""
    seq: int


@dataclass(frozen=True, slots=True)
class Current:
    """The mission moved on to item ``seq``."""
    seq: int


@dataclass(frozen=True, slots=True)
class Disarm:
    """Touch-down: disarm (``why`` for the STATUSTEXT)."""
    why: str


@dataclass(frozen=True, slots=True)
class ModeChanged:
    mode: FlightMode


Event = Text | Reached | Current | Disarm | ModeChanged


# ---- inputs ---------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Sticks:
    """Stick input, whatever link it came from (MANUAL_CONTROL, RC override): pitch forward +, roll
    right +, yaw clockwise +, each -1..1; throttle 0..1; NaN = axis not given."""
    t_us: int
    roll: float
    pitch: float
    yaw: float
    throttle: float


@dataclass(frozen=True, slots=True)
class OffboardTarget:
    """An offboard setpoint: ``position`` either (lat_deg, lon_deg, alt_m) when ``is_global`` (``alt_m``
    above home when ``relative_alt``, else AMSL), or local NED (n, e, d) metres; None = no position.
    ``yaw_rad`` None = keep the heading."""
    t_us: int
    is_global: bool
    relative_alt: bool
    position: tuple[float, float, float] | None
    yaw_rad: float | None


class NavKind(Enum):
    """The mission items the executor flies (mission_exec.py)."""
    WAYPOINT = auto()          # p1 hold time s, p2 acceptance radius m, p4 yaw deg
    LOITER_UNLIM = auto()      # p4 yaw deg
    LOITER_TIME = auto()       # p1 loiter time s, p4 yaw deg
    RETURN_TO_LAUNCH = auto()
    LAND = auto()              # p4 yaw deg
    TAKEOFF = auto()           # p4 yaw deg; alt_m the takeoff altitude
    JUMP = auto()              # p1 target seq, p2 repeat count (-1 = forever)
    CHANGE_SPEED = auto()      # p2 speed m/s (-1 no change, -2 the default)


POSITION_KINDS = frozenset({NavKind.WAYPOINT, NavKind.LOITER_UNLIM, NavKind.LOITER_TIME, NavKind.LAND,
                            NavKind.TAKEOFF})


@dataclass(frozen=True, slots=True)
class NavItem:
    """One mission item as the executor flies it.  ``lat_deg`` / ``lon_deg`` NaN = where the vehicle is;
    ``alt_m`` NaN = the current altitude (for TAKEOFF: MIS_TAKEOFF_ALT), above home when
    ``relative_alt``, else AMSL; params NaN = not set."""
    kind: NavKind
    relative_alt: bool = True
    param1: float = math.nan
    param2: float = math.nan
    param3: float = math.nan
    param4: float = math.nan
    lat_deg: float = math.nan
    lon_deg: float = math.nan
    alt_m: float = math.nan

    def has_position(self) -> bool:
        return self.kind in POSITION_KINDS
