"""DO_CHANGE_SPEED in a mission, as common.xml defines param2: a speed sets the cruise, -1 keeps it, -2 returns
to the default (NAV_SPEED_MAX)."""
import math

from autopilot.guidance import Guidance, NavInput
from autopilot.params import defaults
from autopilot.vehicle_types import FlightMode, NavItem, NavKind


def _cruise_after(*speeds):
    g = Guidance(home=(34.7, -86.7, 180.0), mode=FlightMode.AUTO_MISSION)
    wp = NavItem(NavKind.WAYPOINT, lat_deg=34.7001, lon_deg=-86.7, alt_m=10.0)
    g.set_mission(tuple(NavItem(NavKind.CHANGE_SPEED, param1=1.0, param2=s) for s in speeds) + (wp,), 0)
    x = NavInput(t_us=0, armed=True, spooled=True, pos_ne_m=(0.0, 0.0), alt_m=10.0, climb_m_s=0.0, yaw_rad=0.0,
                 params=defaults())
    g._mission(x)
    assert g.mission[g.seq].kind == NavKind.WAYPOINT          # the DO items were consumed in the same run
    return g.cruise_m_s


def test_change_speed_minus_one_keeps_and_minus_two_restores_the_default():
    assert _cruise_after(3.0) == 3.0
    assert _cruise_after(3.0, -1.0) == 3.0
    assert _cruise_after(3.0, math.nan) == 3.0
    assert _cruise_after(3.0, -2.0) is None
    assert _cruise_after(3.0, 2.0) == 2.0
