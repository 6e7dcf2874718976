"""AUTO.MISSION: the mission items, one leg at a time (a mixin of :class:`autopilot.guidance.Guidance`).

Each position item becomes a leg: fly to the point (the MAG block and
NAV_SPEED_MAX / DO_CHANGE_SPEED limit the approach), MISSION_ITEM_REACHED on
arrival (PX4), hold for the item's time, then the next item.  DO_CHANGE_SPEED
and DO_JUMP are consumed in the same run; NAV_LAND lands at the point,
NAV_RETURN_TO_LAUNCH hands over to AUTO.RTL; after the last item the vehicle
holds where it is.  The items are :class:`autopilot.vehicle_types.NavItem` (the services convert
MAVLink's mission items at the edge, :mod:`autopilot.services.vehicle_edge`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from typing import TYPE_CHECKING

from autopilot.control.controller import Setpoint
from autopilot.vehicle_types import Current, NavItem, NavKind, Reached

if TYPE_CHECKING:
    from autopilot.guidance import NavInput


@dataclass
class _Leg:
    """Where the current navigation leg goes and what happens on arrival."""
    ne: tuple[float, float]
    alt: float
    heading: float
    radius: float
    hold_us: int = 0                   # hold time after reaching it (NAV_WAYPOINT p1, LOITER_TIME)
    forever: bool = False              # NAV_LOITER_UNLIM
    then_land: bool = False
    reached_us: int | None = None



class MissionExecutor:
    """Needs the Guidance state: mission, seq, leg, jumps, mission_done, hold_*, heading, events."""

    def _mission(self, x: NavInput) -> Setpoint:
        for _ in range(len(self.mission) + 1):      # DO_* items are consumed in the same run
            if self.mission_done or not self.mission:
                return self._hold(x)
            item = self.mission[self.seq]
            if item.kind == NavKind.CHANGE_SPEED:
                speed = item.param2                 # common.xml: -1 (or NaN) no change, -2 back to the default
                if speed == -2 or (math.isfinite(speed) and speed >= 0):
                    self.cruise_m_s = speed if speed > 0 else None
                self._advance(x)
                continue
            if item.kind == NavKind.JUMP:
                target = int(item.param1) if math.isfinite(item.param1) else -1
                repeat = int(item.param2) if math.isfinite(item.param2) else 0
                done = self.jumps.get(self.seq, 0)
                if (repeat < 0 or done < repeat) and 0 <= target < len(self.mission):
                    self.jumps[self.seq] = done + 1
                    self.seq = target
                    self.leg = None
                    self.events.append(Current(self.seq))
                else:
                    self._advance(x)
                continue
            if item.kind == NavKind.RETURN_TO_LAUNCH:
                self.events.append(Reached(self.seq))
                self.mission_done = True
                self.rtl(x)
                return self._hold(x)
            break
        if self.leg is None:
            self.leg = self._make_leg(item, x)
        leg = self.leg
        self.hold_ne, self.hold_alt, self.heading = leg.ne, leg.alt, leg.heading
        dist = math.hypot(x.pos_ne_m[0] - leg.ne[0], x.pos_ne_m[1] - leg.ne[1])
        if leg.reached_us is None and dist <= leg.radius and abs(x.alt_m - leg.alt) <= max(1.0, leg.radius):
            leg.reached_us = x.t_us                     # MISSION_ITEM_REACHED on arrival (PX4), then the hold
            self.events.append(Reached(self.seq))
            if leg.then_land:
                self.mission_done = True
                self.land(x)
                return self._hold(x)
        if leg.reached_us is not None and not leg.forever and x.t_us - leg.reached_us >= leg.hold_us:
            self._advance(x)
        return self._hold(x)

    def _make_leg(self, item: NavItem, x: NavInput) -> _Leg:
        p = x.params
        ne = x.pos_ne_m
        if item.has_position() and math.isfinite(item.lat_deg) and math.isfinite(item.lon_deg):
            ne = self.to_ne(item.lat_deg, item.lon_deg)
        alt = self.rel_alt(item)
        alt = self.hold_alt if alt is None else alt
        yaw = item.param4
        heading = math.radians(yaw) if math.isfinite(yaw) else self.heading
        radius = item.param2 if item.kind == NavKind.WAYPOINT and math.isfinite(item.param2) and item.param2 > 0 \
            else p["NAV_ACC_RAD"]
        hold = item.param1 if item.kind in (NavKind.WAYPOINT, NavKind.LOITER_TIME) and math.isfinite(item.param1) \
            else 0.0
        return _Leg(ne=ne, alt=alt, heading=heading, radius=radius, hold_us=int(max(0.0, hold) * 1e6),
                    forever=item.kind == NavKind.LOITER_UNLIM, then_land=item.kind == NavKind.LAND)

    def _advance(self, x: NavInput) -> None:
        self.leg = None
        if self.seq + 1 >= len(self.mission):
            self.mission_done = True
            self.say("mission complete")
            return
        self.seq += 1
        self.events.append(Current(self.seq))
