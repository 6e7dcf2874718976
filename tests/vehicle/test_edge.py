"""The edge between MAVLink's numbers and the flight core's types (autopilot/services/vehicle_edge.py)."""
import math

from autopilot.services import mission_items as mi
from autopilot.services.modes import Mode
from autopilot.services.vehicle_edge import VehicleEdge, nav_item
from autopilot.vehicle_types import Calibration, FlightMode, NavKind, Outcome, Severity
from link.mavlink import mavlink as M


def test_results_modes_and_snapshot_in_mavlink_numbers(tmp_path):
    e = VehicleEdge.in_work_dir(tmp_path)
    assert e.arm(False) == (M.MAV_RESULT_DENIED, "arming denied: no plant link")
    assert e.set_mode(0x7F0000) == (M.MAV_RESULT_DENIED, "unknown mode")
    assert e.calibrate(Calibration.LEVEL)[0] == M.MAV_RESULT_TEMPORARILY_REJECTED    # not aligned yet
    s = e.snapshot()
    assert s.custom_mode == int(Mode.POSCTL) and e.vehicle.guidance.mode == FlightMode.POSCTL
    assert s.landed_state == M.MAV_LANDED_STATE_ON_GROUND and s.system_status == M.MAV_STATE_STANDBY
    assert s.mission_state is None and s.core_faults == 0


def test_mission_items_become_the_executors_items():
    rel = mi.MissionItem(0, mi.NAV_WAYPOINT, mi.FRAME_RELATIVE, 2.0, 1.5, math.nan, 90.0, 34.7, -86.7, 10.0)
    n = nav_item(rel)
    assert (n.kind, n.relative_alt, n.param1, n.param2, n.param4, n.lat_deg, n.alt_m) == \
        (NavKind.WAYPOINT, True, 2.0, 1.5, 90.0, 34.7, 10.0) and n.has_position()
    amsl = mi.MissionItem(1, mi.NAV_LAND, mi.FRAME_GLOBAL, lat_deg=34.7, lon_deg=-86.7, alt_m=200.0)
    assert nav_item(amsl).kind == NavKind.LAND and not nav_item(amsl).relative_alt
    jump = mi.MissionItem(2, mi.DO_JUMP, mi.FRAME_MISSION, 0.0, 3.0)
    assert nav_item(jump).kind == NavKind.JUMP and not nav_item(jump).has_position()
    unknown = mi.MissionItem(3, 31000, mi.FRAME_MISSION)                # flown as a JUMP nowhere: skipped
    assert nav_item(unknown).kind == NavKind.JUMP and math.isnan(nav_item(unknown).param1)


def test_events_go_out_as_the_services_messages(tmp_path):
    calls = []

    class Services:
        def statustext(self, text, severity):
            calls.append(("text", severity, text))
            return []

        def command_complete(self, command, result):
            calls.append(("ack", command, result))
            return []

        def mission_set_current(self, seq):
            calls.append(("current", seq))
            return []

        def mission_item_reached(self, seq):
            calls.append(("reached", seq))
            return []
    e = VehicleEdge.in_work_dir(tmp_path)
    v = e.vehicle
    v.say("hello", Severity.CRITICAL)
    v.current_changes.append(2)
    v.reached.append(1)
    v.completed.append((Calibration.GYRO, Outcome.FAILED))
    e.drain_events(Services())
    assert calls == [("text", M.MAV_SEVERITY_CRITICAL, "hello"), ("current", 2), ("reached", 1),
                     ("ack", M.MAV_CMD_PREFLIGHT_CALIBRATION, M.MAV_RESULT_FAILED)]
    assert not v.has_events()
