"""Hostile messages for every service, in memory, through the sans-I/O services into the real Vehicle (issue 9).

One hover is flown once (the real :class:`autopilot.vehicle.Vehicle` on the
real plant model, in memory, HIL latency included); every hypothesis example
starts from a deep copy of it and sends 1-4 messages drawn from every kind the
services accept: COMMAND_LONG / COMMAND_INT (every handled command and some
unknown ones, params and x/y/z from the whole float32 / int32 range with NaN,
+-inf, INT32_MAX and the MAVLink magic values), SET_MODE, PARAM_SET (every
parameter, every wire type), a one-item mission upload (MISSION_ITEM_INT and
MISSION_ITEM), MISSION_SET_CURRENT, SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT
(random type masks), MANUAL_CONTROL and RC_CHANNELS_OVERRIDE.  Each message
goes in as bytes (packed by a client codec, decoded by GroundServices), then
the vehicle is stepped for 0.1 s of sensor samples.  Asserted for every message:

1. no exception leaves the services or the vehicle;
2. every actuator output is finite (swash, tail, throttle in range);
3. a refused message (COMMAND_ACK not ACCEPTED / IN_PROGRESS, a MISSION_ACK
   error, a PARAM_SET echoed unchanged, a setpoint dropped by the validation
   layer) changes no vehicle state: mode, targets, home, armed, parameters,
   mission, offboard and stick inputs.

Size: ``FUZZ_EXAMPLES`` examples per message kind (default 8: 96 examples,
about 190 messages, each followed by 12 sensor samples), derandomized so a CI
run is reproducible; runtime a few tens of seconds on a loaded 2-core machine.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import os
import tempfile
from collections import deque

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from link import geo
from link.hil import DEFAULT_LATENCY_SAMPLES, INITIAL_COMMAND
from link.mavlink import mavlink as M, new_codec, parse_datagram
from autopilot.params import PARAMS
from autopilot.services import validate
from autopilot.services.router import GroundServices

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "8"))    # per message kind (12 kinds)
settings.register_profile("services-fuzz", max_examples=EXAMPLES, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
                          database=None)
STEPS_AFTER = 12                      # 0.1 s at 120 Hz: at least one 12 Hz control run per message
INT32_MAX = 2**31 - 1


class World:
    """The real Vehicle on the plant model (deep-copied per example) and fresh services in front of it."""

    def __init__(self, flying=None):
        if flying is None:
            from autopilot.services.vehicle_edge import VehicleEdge
            from plant.model import Helicopter
            v = VehicleEdge.in_work_dir(tempfile.mkdtemp(prefix="fuzz-"), rate_hz=120)
            heli = Helicopter(sensors="report", seed=3)
            heli.reset_on_ground()
            flying = (v, heli, deque([INITIAL_COMMAND] * DEFAULT_LATENCY_SAMPLES), 0)
        self.v, self.heli, self.pending, self.t_us = flying
        self.gs: GroundServices | None = None
        self.codec = None

    def copy_with_services(self) -> "World":
        """A deep copy of the flying vehicle and plant (the services hold pymavlink codecs: made anew)."""
        w = World(copy.deepcopy((self.v, self.heli, self.pending, self.t_us)))
        w.gs = GroundServices(w.v, system_id=1, params=w.v.params)
        w.gs.mission.subscribe(w.v.set_mission)
        w.gs.mission.subscribe_current(w.v.set_mission_current)
        w.codec = new_codec(255, 190)
        w.gs.tick(w.t_us, w.v.snapshot())              # the services learn home and position, as in flight
        return w

    def step(self, n: int) -> list:
        cmds = []
        for _ in range(n):
            s, g, _ = self.heli.step(self.pending.popleft())
            if g:
                self.v.on_gps(g)
            c = self.v.on_sensor(s)
            self.pending.append(c)
            cmds.append(c)
            self.t_us = s.t_us
        if self.gs is not None:
            self.gs.tick(self.t_us, self.v.snapshot())
        return cmds

    def send(self, msg) -> list:
        out = self.gs.receive("gcs", msg.pack(self.codec), self.t_us)
        msgs = []
        for o in out:
            got, bad = parse_datagram(self.codec, self.gs.encode(o))
            assert bad == 0
            msgs += got
        return msgs


@pytest.fixture(scope="module")
def hover():
    w = World()
    w.step(120 * 5)
    assert w.v.arm(False)[0] == M.MAV_RESULT_ACCEPTED, w.v.prearm_failure()
    assert w.v.takeoff(None)[0] == M.MAV_RESULT_ACCEPTED
    for _ in range(120 * 60 // 12):
        w.step(12)
        if w.v.guidance.mode.name != "AUTO_TAKEOFF":
            break
    assert w.v.guidance.in_air and w.v.guidance.mode.name == "AUTO_LOITER", "no hover to fuzz"
    w.step(120 * 2)
    return w


def state(w: World):
    """Everything a message could change: guidance fields (its event queue aside), arming, home, params, mission."""
    g = w.v.guidance
    gf = {f.name: getattr(g, f.name) for f in dataclasses.fields(g) if f.name not in ("events", "phase_since_us")}
    return (gf, w.v.armed, w.v.origin, w.v.params.values(), w.gs.mission.items, w.gs.mission.current)


# -- strategies ---------------------------------------------------------------------------------------------
SPECIAL = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1.0, -1.0, -2.0, 2.0, 21196.0, 1e30, -1e30, 3.4e38,
           -3.4e38, 1e-40, 90.0, 180.0, 360.0, 4e6]
f32 = st.one_of(st.sampled_from(SPECIAL), st.floats(width=32), st.floats(-200.0, 200.0, width=32))
HOME_E7 = (int(geo.DEFAULT_HOME[0] * 1e7), int(geo.DEFAULT_HOME[1] * 1e7))
i32 = st.one_of(st.sampled_from([0, INT32_MAX, -INT32_MAX - 1, 900000001, 1]), st.integers(-2**31, 2**31 - 1))
lat7 = st.one_of(i32, st.integers(HOME_E7[0] - 20000, HOME_E7[0] + 20000))     # +-200 m of home, or anything
lon7 = st.one_of(i32, st.integers(HOME_E7[1] - 20000, HOME_E7[1] + 20000))
COMMANDS = sorted(validate.COMMANDS) + [0, 31000, 65535]
FRAMES = [M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
          M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_MISSION, 11, 255]
MISSION_CMDS = sorted(validate.MISSION_ITEMS) + [0, 400]

command_long = st.builds(lambda c, p, conf: M.MAVLink_command_long_message(1, 1, c, conf, *p),
                         st.sampled_from(COMMANDS), st.lists(f32, min_size=7, max_size=7), st.integers(0, 255))
command_int = st.builds(lambda c, fr, p, x, y, z: M.MAVLink_command_int_message(1, 1, fr, c, 0, 0, *p, x, y, z),
                        st.sampled_from(COMMANDS), st.sampled_from(FRAMES), st.lists(f32, min_size=4, max_size=4),
                        lat7, lon7, f32)
set_mode = st.builds(lambda b, c: M.MAVLink_set_mode_message(1, b, c), st.integers(0, 255),
                     st.one_of(st.integers(0, 2**32 - 1), st.sampled_from([3 << 16, 4 << 16 | 3 << 24, 6 << 16])))
param_set = st.builds(lambda n, v, t: M.MAVLink_param_set_message(1, 1, n.encode(), v, t),
                      st.one_of(st.sampled_from([p.name for p in PARAMS]), st.text("ABCXYZ_", max_size=16)), f32,
                      st.sampled_from([M.MAV_PARAM_TYPE_REAL32, M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_UINT8,
                                       M.MAV_PARAM_TYPE_INT16]))
item_int = st.builds(lambda c, fr, p, x, y, z: M.MAVLink_mission_item_int_message(1, 1, 0, fr, c, 0, 1, *p, x, y, z, 0),
                     st.sampled_from(MISSION_CMDS), st.sampled_from(FRAMES), st.lists(f32, min_size=4, max_size=4),
                     lat7, lon7, f32)
item_float = st.builds(lambda c, fr, p, z: M.MAVLink_mission_item_message(1, 1, 0, fr, c, 0, 1, *p[:4], p[4], p[5], z, 0),
                       st.sampled_from(MISSION_CMDS), st.sampled_from(FRAMES), st.lists(f32, min_size=6, max_size=6),
                       f32)
set_current = st.builds(lambda s: M.MAVLink_mission_set_current_message(1, 1, s), st.integers(0, 65535))
pt_local = st.builds(lambda m, fr, v: M.MAVLink_set_position_target_local_ned_message(0, 1, 1, fr, m, *v),
                     st.integers(0, 65535), st.sampled_from([1, 7, 8, 9, 0]), st.lists(f32, min_size=11, max_size=11))
pt_global = st.builds(lambda m, fr, la, lo, v: M.MAVLink_set_position_target_global_int_message(0, 1, 1, fr, m, la, lo,
                                                                                                *v),
                      st.integers(0, 65535), st.sampled_from(FRAMES), lat7, lon7, st.lists(f32, min_size=9, max_size=9))
i16 = st.one_of(st.sampled_from([0x7FFF, -32768, 1000, -1000, 0]), st.integers(-32768, 32767))
manual = st.builds(lambda x, y, z, r, b: M.MAVLink_manual_control_message(1, x, y, z, r, b), i16, i16, i16, i16,
                   st.integers(0, 65535))
rc = st.builds(lambda ch: M.MAVLink_rc_channels_override_message(1, 1, *ch),
               st.lists(st.integers(0, 65535), min_size=18, max_size=18))
HOSTILE = [math.inf, -math.inf, math.nan, 1e30, -1e30, 3.4e38, -3.4e38, 1e6, -1e6]


def one_bad(n: int):
    """``n`` values, each plausible (small, or NaN) or hostile, about half and half: the live failures' shape."""
    ok = st.one_of(st.just(math.nan), st.floats(-20.0, 20.0, width=32))
    return st.lists(st.one_of(ok, st.sampled_from(HOSTILE)), min_size=n, max_size=n)


near7 = st.tuples(st.integers(HOME_E7[0] - 5000, HOME_E7[0] + 5000), st.integers(HOME_E7[1] - 5000, HOME_E7[1] + 5000))
# near-valid: a reposition / takeoff / speed change / waypoint near home, in a MAVLink frame, one number hostile
def near_command(*cmds):
    return st.builds(lambda c, fr, v, xy: M.MAVLink_command_int_message(1, 1, fr, c, 0, 0, *v[:4], *xy, v[4] + 10),
                     st.sampled_from(cmds),
                     st.sampled_from([M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT]),
                     one_bad(5), near7)


reposition = near_command(M.MAV_CMD_DO_REPOSITION)
guided = near_command(M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_CMD_NAV_LAND, M.MAV_CMD_DO_SET_HOME)
waypoint = st.builds(lambda c, v, xy: M.MAVLink_mission_item_int_message(1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                                                         c, 0, 1, *v[:4], *xy, v[4] + 10, 0),
                     st.sampled_from(sorted(validate.MISSION_ITEMS)), one_bad(5), near7)
KINDS = {"COMMAND_LONG": command_long, "COMMAND_INT": st.one_of(command_int, guided), "DO_REPOSITION": reposition, "SET_MODE": set_mode,
         "PARAM_SET": param_set, "MISSION_ITEM_INT": st.tuples(st.just("upload"), st.one_of(item_int, waypoint, waypoint)),
         "MISSION_ITEM": st.tuples(st.just("upload"), item_float), "MISSION_SET_CURRENT": set_current,
         "SET_POSITION_TARGET_LOCAL_NED": pt_local, "SET_POSITION_TARGET_GLOBAL_INT": pt_global,
         "MANUAL_CONTROL": manual, "RC_CHANNELS_OVERRIDE": rc}
message = st.one_of(*KINDS.values())


def refused(msg, replies, w: World, counters_before) -> bool:
    """Did the services (or the vehicle) refuse ``msg``?"""
    t = msg.get_type()
    if t in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE"):
        acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1, (msg, replies)
        return acks[0].result not in (M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_IN_PROGRESS)
    if t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
        acks = [r for r in replies if r.get_type() == "MISSION_ACK"]
        return bool(acks) and acks[0].type != M.MAV_MISSION_ACCEPTED
    if t == "PARAM_SET":
        return w.gs.param_service.rejected > counters_before[0]
    if t in validate.MESSAGES:
        return w.gs.misc.refused > counters_before[1]
    return False


def finite_output(cmds) -> None:
    for c in cmds:
        vals = (*c.swash, c.tail, c.throttle)
        assert all(math.isfinite(x) for x in vals), c
        assert all(-1.0 <= x <= 1.0 for x in c.swash) and -1.0 <= c.tail <= 1.0 and 0.0 <= c.throttle <= 1.0, c


@pytest.mark.parametrize("kind", sorted(KINDS))
@settings(settings.get_profile("services-fuzz"))
@given(data=st.data())
def test_hostile_messages_never_crash_never_reach_the_actuators_refusals_change_nothing(hover, kind, data):
    """Each example: one message of ``kind`` (so every service is covered), then up to two of any kind."""
    msgs = [data.draw(KINDS[kind], label=kind)] + data.draw(st.lists(message, max_size=2), label="then")
    w = hover.copy_with_services()
    for m in msgs:
        if isinstance(m, tuple):                                # a one-item upload: COUNT, then the item
            w.send(M.MAVLink_mission_count_message(1, 1, 1, 0))
            m = m[1]
        before = state(w)
        counters = (w.gs.param_service.rejected, w.gs.misc.refused)
        validated = w.gs.commands.refused
        replies = w.send(m)
        if refused(m, replies, w, counters):
            assert state(w) == before, (m, replies)
        if w.gs.commands.refused > validated:                   # the validation layer's refusal names the field
            assert any(r.get_type() == "STATUSTEXT" for r in replies), (m, replies)
        finite_output(w.step(STEPS_AFTER))


def _live(cmd, p=(math.nan,) * 4, dz=10.0, dlat7=0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, z=None):
    return ("cmd", cmd, frame, p, dlat7, dz if z is None else z)


LIVE_FAILURES = {
    "reposition yaw +inf": _live(M.MAV_CMD_DO_REPOSITION, (-1.0, 1.0, 0.0, math.inf)),
    "reposition alt +inf": _live(M.MAV_CMD_DO_REPOSITION, z=math.inf),
    "reposition alt -inf": _live(M.MAV_CMD_DO_REPOSITION, z=-math.inf),
    "reposition speed +inf": _live(M.MAV_CMD_DO_REPOSITION, (math.inf, 1.0, 0.0, math.nan)),
    "reposition 2000 km": _live(M.MAV_CMD_DO_REPOSITION, dlat7=180_000_000),
    "takeoff alt +inf (airborne)": _live(M.MAV_CMD_NAV_TAKEOFF, z=math.inf),
    "change speed +inf": _live(M.MAV_CMD_DO_CHANGE_SPEED, (1.0, math.inf, -1.0, 0.0)),
    "waypoint pass radius +inf": ("item", M.MAV_CMD_NAV_WAYPOINT, (0.0, 1.0, math.inf, math.nan)),
    "loiter radius +inf": ("item", M.MAV_CMD_NAV_LOITER_UNLIM, (0.0, 0.0, math.inf, math.nan)),
}


@pytest.mark.parametrize("name", sorted(LIVE_FAILURES))
def test_issue_9_live_failures_into_the_hovering_vehicle(hover, name):
    """Each hostile command and item of issue 9, in flight: refused, nothing changes, the loops fly on."""
    w = hover.copy_with_services()
    kind, cmd, *rest = LIVE_FAILURES[name]
    before = state(w)
    alt0 = w.v.alt_m
    if kind == "cmd":
        frame, p, dlat7, z = rest
        replies = w.send(M.MAVLink_command_int_message(1, 1, frame, cmd, 0, 0, *p, HOME_E7[0] + dlat7, HOME_E7[1], z))
        acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
        assert [a.result for a in acks] == [M.MAV_RESULT_DENIED]
    else:
        w.send(M.MAVLink_mission_count_message(1, 1, 1, 0))
        replies = w.send(M.MAVLink_mission_item_int_message(1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1,
                                                            *rest[0], HOME_E7[0], HOME_E7[1], 10.0, 0))
        assert [r.type for r in replies if r.get_type() == "MISSION_ACK"] == [M.MAV_MISSION_INVALID_PARAM3]
    assert any(r.get_type() == "STATUSTEXT" for r in replies)
    assert state(w) == before
    finite_output(w.step(120 * 3))
    assert w.v.guidance.mode.name == "AUTO_LOITER" and abs(w.v.alt_m - alt0) < 1.0
