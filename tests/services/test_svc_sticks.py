"""RC_CHANNELS_OVERRIDE as stick input: channel map, release, lapse, RC failsafe; GUIDED position targets."""
from __future__ import annotations

from link.mavlink import mavlink as M
from autopilot.services.modes import Mode
from autopilot.services.sticks import RcSticks, sticks_from_override
from autopilot.services.vehicle_port import RcOverride, VehicleSnapshot

U16 = 0xFFFF
P = {"RCMAP_ROLL": 1, "RCMAP_PITCH": 2, "RCMAP_THROTTLE": 3, "RCMAP_YAW": 4, "RC_OVERRIDE_TIME": 3.0,
     "FS_RC_TIME": 2.0, "FS_RC_ACT": 1}


def rc(t_us, *ch):
    ch = list(ch) + [None] * (18 - len(ch))
    return RcOverride(t_us, tuple(ch), 250)


def test_channel_map_and_release():
    mc = sticks_from_override(rc(0, 2000, 1000, 1850, 1250), P)
    assert (mc.roll, mc.pitch, mc.throttle, mc.yaw) == (1.0, 1.0, 0.85, -0.5)     # pitch low = forward
    mc = sticks_from_override(rc(0, None, None, None, None), P)
    assert (mc.roll, mc.pitch, mc.throttle, mc.yaw) == (0.0, 0.0, 0.5, 0.0)        # released: centred
    remapped = dict(P, RCMAP_THROTTLE=1, RCMAP_ROLL=3)
    mc = sticks_from_override(rc(0, 1100, 1500, 1900), remapped)
    assert mc.throttle == 0.1 and mc.roll == 0.8
    assert sticks_from_override(rc(0, 2500, 500, 3000), P).throttle == 1.0          # clipped


def test_lapse_centres_then_failsafe_once():
    s = RcSticks(P)
    s.on_override(rc(1_000_000, 1500, 1500, 1850, 1500))
    a = s.tick(3_900_000, "ALTCTL", True, True)
    assert a.sticks.throttle == 0.85 and a.sticks.t_us == 3_900_000 and a.failsafe is None   # held, fresh time
    a = s.tick(4_100_000, "ALTCTL", True, True)
    assert a.sticks.throttle == 0.5 and "lapsed" in a.text                                  # centred
    assert s.tick(6_000_000, "ALTCTL", True, True).failsafe is None
    a = s.tick(6_200_000, "ALTCTL", True, True)
    assert a.failsafe == "rtl" and "RC failsafe" in a.text
    assert s.tick(7_000_000, "ALTCTL", True, True).failsafe is None                         # once
    s.on_override(rc(8_000_000, 1500, 1500, 1500, 1500))                                    # sticks back
    assert s.tick(8_100_000, "ALTCTL", True, True).sticks.throttle == 0.5


def test_no_failsafe_in_auto_modes_or_on_the_ground():
    for mode, armed, in_air in (("AUTO_MISSION", True, True), ("ALTCTL", True, False), ("POSCTL", False, False)):
        s = RcSticks(P)
        s.on_override(rc(0, 1500, 1500, 1500, 1500))
        s.tick(3_100_000, mode, armed, in_air)
        assert s.tick(5_200_000, mode, armed, in_air).failsafe is None
    s = RcSticks(dict(P, FS_RC_ACT=2))
    s.on_override(rc(0))
    s.tick(3_100_000, "STABILIZED", True, True)
    assert s.tick(5_200_000, "STABILIZED", True, True).failsafe == "land"


def test_override_reaches_the_vehicle_as_manual_control(net, gs, gcs, vehicle):
    msg = M.MAVLink_rc_channels_override_message(1, 1, 1500, 1500, 1850, 1500, 0, 0, 0, U16)
    gcs.send(msg)
    mcs = [i for i in vehicle.inputs if type(i).__name__ == "ManualControl"]
    assert mcs and abs(mcs[-1].throttle - 0.85) < 1e-9
    net.tick(4_000_000, snapshot=VehicleSnapshot(t_us=10_000_000, armed=True, custom_mode=int(Mode.ALTCTL),
                                      landed_state=M.MAV_LANDED_STATE_IN_AIR))
    texts = [m.text for m in gcs.take("STATUSTEXT")]
    assert any("lapsed" in t for t in texts)


def test_guided_position_target_switches_to_offboard(net, gs, gcs, vehicle):
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    gcs.send(M.MAVLink_set_mode_message(1, base, 4))                      # ArduCopter GUIDED
    assert vehicle.mode == int(Mode.AUTO_LOITER) and gs.commands.guided
    net.tick(snapshot=VehicleSnapshot(custom_mode=int(Mode.AUTO_LOITER), armed=True,
                                      landed_state=M.MAV_LANDED_STATE_IN_AIR))
    vehicle.calls.clear()
    gcs.send(M.MAVLink_set_position_target_local_ned_message(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                                             5.0, 0.0, -8.0, 0, 0, 0, 0, 0, 0, 0, 0))
    assert ("set_mode", int(Mode.OFFBOARD)) in vehicle.calls
    net.tick(snapshot=VehicleSnapshot(custom_mode=int(Mode.OFFBOARD), armed=True,
                                      landed_state=M.MAV_LANDED_STATE_IN_AIR))
    assert gs.commands.guided
    gcs.send(M.MAVLink_set_mode_message(1, base, int(Mode.POSCTL)))       # any other mode request ends GUIDED
    assert not gs.commands.guided
    gcs.send(M.MAVLink_set_mode_message(1, base, 4))
    net.tick(snapshot=VehicleSnapshot(custom_mode=int(Mode.AUTO_RTL), armed=True,
                                      landed_state=M.MAV_LANDED_STATE_IN_AIR))
    assert not gs.commands.guided                                          # ... and so does the vehicle leaving it
