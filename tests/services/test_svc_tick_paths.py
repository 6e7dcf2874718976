"""The process's ways through a services tick give the frames of the plain one: ``tick_streams`` with
``encode_streams`` (the streams without an Outgoing each), and skipping the ticks ``idle`` calls idle."""
from __future__ import annotations

import dataclasses
import math

from autopilot.services.base import ALL, statustext
from autopilot.services.modes import Mode
from autopilot.services.params import ParamStore
from autopilot.services.router import GroundServices
from link.mavlink import mavlink as M

from conftest import FakeVehicle, make_defs
from test_svc_telemetry import SNAP

LINKS = ("gcs", "api", "extra")
TICK_US = 16_667          # the telemetry task's 60 Hz


def services(tmp_path, name: str, fast_vfr_hud: bool = True) -> GroundServices:
    defs = make_defs()
    g = GroundServices(FakeVehicle(), system_id=1, work_dir=tmp_path / name,
                       params=ParamStore.in_work_dir(tmp_path / name, defs),
                       mission_retry_us=200_000, mission_max_retries=5)
    for link in LINKS:
        g.add_link(link)
    # the third link streams differently: no ATTITUDE, VFR_HUD at 20 Hz (then only 1 tick in 5 is idle)
    g.streams.set_interval("extra", M.MAVLINK_MSG_ID_ATTITUDE, -1)
    if fast_vfr_hud:
        g.streams.set_interval("extra", M.MAVLINK_MSG_ID_VFR_HUD, 50_000)
    return g


def snap(k: int):
    """Flying in POSCTL (a stick mode: the RC failsafe acts there)."""
    return dataclasses.replace(SNAP, t_us=k * TICK_US, roll_rad=0.001 * k, custom_mode=int(Mode.POSCTL),
                               q_xyzw=(0.0, 0.0, math.sin(k / 99), math.cos(k / 99)))


def events(g: GroundServices, k: int) -> list:
    """What happens between ticks (before ticks that would be idle): a ground station starts a mission
    upload and sends no item (the vehicle asks again until the transfer times out), the vehicle changes a
    parameter, and a ground station moves the sticks (the override goes to the vehicle again at every
    tick until it lapses; then the RC failsafe)."""
    if k == 31:
        count = M.MAVLink_mission_count_message(1, 1, 2, M.MAV_MISSION_TYPE_MISSION)
        return g.receive("gcs", count.pack(M.MAVLink(None, 255, 190)), k * TICK_US)
    if k == 111:
        g.params.set(next(iter(g.params.values())), 1.0)
    if k == 121:
        rc = M.MAVLink_rc_channels_override_message(1, 1, 1600, 1400, 1500, 1550, *[0] * 14)
        return g.receive("api", rc.pack(M.MAVLink(None, 255, 190)), k * TICK_US)
    return []


def by_link(g: GroundServices, outgoing) -> dict:
    got: dict = {link: [] for link in LINKS}
    for o in outgoing:
        got[o.link_id].append(g.encode(o))
    return got


def test_tick_streams_encoded_link_by_link_are_tick_s_frames(tmp_path):
    plain, split = services(tmp_path, "plain"), services(tmp_path, "split")
    for k in range(240):                                   # 4 s of 60 Hz ticks
        t = k * TICK_US
        a, b = by_link(plain, events(plain, k)), by_link(split, events(split, k))
        assert a == b
        a = by_link(plain, plain.tick(t, snap(k)))
        out, streams = split.tick_streams(t, snap(k))
        b = by_link(split, out)
        for link, frames in split.encode_streams(streams).items():
            b[link] += frames
        assert a == b, k
    assert {lk: plain.links[lk].stats.sent for lk in LINKS} == {lk: split.links[lk].stats.sent for lk in LINKS}
    assert plain.links["extra"].stats.sent != plain.links["gcs"].stats.sent


def test_skipping_the_idle_ticks_changes_no_frame(tmp_path):
    every, skip = services(tmp_path, "every", False), services(tmp_path, "skip", False)
    sent: dict = {"every": [], "skip": []}
    skipped = ticked = 0
    for k in range(480):                     # 8 s: the override lapses at 5 s, its failsafe is done at 7 s
        t = k * TICK_US
        for name, g in (("every", every), ("skip", skip)):
            sent[name] += [(k, o.link_id, g.encode(o)) for o in events(g, k)]
        idle = skip.idle(t)
        out = every.tick(t, snap(k))
        if idle:
            assert out == []                               # an idle tick has nothing to send
            skipped += 1
            continue
        ticked += 1
        sent["every"] += [(k, o.link_id, every.encode(o)) for o in out]
        sent["skip"] += [(k, o.link_id, skip.encode(o)) for o in skip.tick(t, snap(k))]
    assert sent["every"] == sent["skip"]
    assert every.port.inputs == skip.port.inputs and every.port.calls == skip.port.calls   # the sticks' ticks
    assert [c[0] for c in skip.port.calls] == ["rtl"]                                        # the RC failsafe
    assert skipped > 80 and ticked > 80                   # (none idle during the upload and the override)
    types = {M.MAVLink(None).decode(bytearray(d)).get_type() for _, _, d in sent["skip"]}
    assert {"MISSION_REQUEST_INT", "MISSION_REQUEST", "PARAM_VALUE", "VFR_HUD", "STATUSTEXT"} <= types


def test_idle_is_false_while_anything_waits(tmp_path):
    g = services(tmp_path, "g")
    g.tick(0, snap(0))
    assert g.idle(1)
    g.params.set(next(iter(g.params.values())), 2.0)              # a PARAM_VALUE to send
    assert not g.idle(1)
    g.tick(1, snap(0))
    assert g.idle(2)
    g.queue([(ALL, statustext("queued for the next tick"))])      # a message queued for every link
    assert not g.idle(2)
    g.tick(2, dataclasses.replace(snap(0), custom_mode=int(Mode.AUTO_MISSION)))
    assert g.idle(3)
    g.commands.guided = True                                      # GUIDED, but the vehicle flies a mission:
    assert not g.idle(3)                                          # the next tick clears the flag
    g.tick(3)
    assert not g.commands.guided and g.idle(3)
    count = M.MAVLink_mission_count_message(1, 1, 2, M.MAV_MISSION_TYPE_MISSION)
    g.receive("gcs", count.pack(M.MAVLink(None, 255, 190)), 4)     # an upload: its request is re-sent
    assert not g.idle(5)
