"""The mission item the navigator consumes: one frozen record per accepted MISSION_ITEM(_INT).

Conventions (interfaces.md 4, PX4):

* ``seq`` 0 is the first real item (no home item at 0).
* ``frame`` is normalised to ``MAV_FRAME_GLOBAL`` (``alt_m`` AMSL) or
  ``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (``alt_m`` above home) for items with a
  position, and ``MAV_FRAME_MISSION`` for items without one (DO_JUMP,
  DO_CHANGE_SPEED, RTL).  The ``_INT`` frames arrive as the same numbers
  without ``_INT``, as PX4 stores them.
* ``lat_deg`` / ``lon_deg`` are degrees (WGS84); NaN means "where the vehicle
  is" (NAV_TAKEOFF / NAV_LAND / loiters sent with 0, 0 or NaN).  ``alt_m`` NaN
  means "the current altitude" (or, for NAV_TAKEOFF, the takeoff-altitude
  parameter).
* ``param1..4`` as in MAV_CMD, NaN = not set, use the default:

  ============================ ====================================================
  NAV_WAYPOINT (16)            p1 hold time s, p2 acceptance radius m, p4 yaw deg
  NAV_LOITER_UNLIM (17)        p4 yaw deg
  NAV_LOITER_TIME (19)         p1 loiter time s, p4 yaw deg
  NAV_RETURN_TO_LAUNCH (20)    no parameters
  NAV_LAND (21)                p4 yaw deg
  NAV_TAKEOFF (22)             p4 yaw deg; alt_m the takeoff altitude
  DO_JUMP (177)                p1 target seq, p2 repeat count (-1 = forever)
  DO_CHANGE_SPEED (178)        p1 speed type (0 air, 1 ground), p2 speed m/s (-1 no change, -2 the default)
  ============================ ====================================================
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from link.mavlink import mavlink

NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
NAV_LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME
NAV_RETURN_TO_LAUNCH = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
NAV_LAND = mavlink.MAV_CMD_NAV_LAND
NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
DO_JUMP = mavlink.MAV_CMD_DO_JUMP
DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED

POSITION_COMMANDS = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF})
"""Commands whose x/y/z are a position (and whose frame matters)."""
HERE_ALLOWED = frozenset({NAV_TAKEOFF, NAV_LAND, NAV_LOITER_UNLIM, NAV_LOITER_TIME})
"""Position commands for which lat/lon 0, 0 or NaN mean "the current position"."""
SUPPORTED_COMMANDS = POSITION_COMMANDS | {NAV_RETURN_TO_LAUNCH, DO_JUMP, DO_CHANGE_SPEED}

FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL
FRAME_RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
FRAME_MISSION = mavlink.MAV_FRAME_MISSION
FRAME_NORMALISE = {
    mavlink.MAV_FRAME_GLOBAL: FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_INT: FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT: FRAME_RELATIVE,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: FRAME_RELATIVE,
}
"""Accepted frames for position commands, mapped to the stored frame."""


@dataclass(frozen=True, slots=True)
class MissionItem:
    seq: int
    command: int
    frame: int
    param1: float = math.nan
    param2: float = math.nan
    param3: float = math.nan
    param4: float = math.nan
    lat_deg: float = math.nan
    lon_deg: float = math.nan
    alt_m: float = math.nan
    autocontinue: bool = True

    def has_position(self) -> bool:
        """A method (the navigator calls ``item.has_position()``): a property made every MISSION_START fail."""
        return self.command in POSITION_COMMANDS

    @property
    def relative_alt(self) -> bool:
        """True when ``alt_m`` is above home, False when AMSL."""
        return self.frame == FRAME_RELATIVE

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "MissionItem":
        f = {k: d[k] for k in ("seq", "command", "frame")}
        for k in ("param1", "param2", "param3", "param4", "lat_deg", "lon_deg", "alt_m"):
            f[k] = float(d.get(k, math.nan))
        f["autocontinue"] = bool(d.get("autocontinue", True))
        return cls(**{k: int(v) if k in ("seq", "command", "frame") else v for k, v in f.items()})
