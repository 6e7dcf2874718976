"""The link panel's figures: frames lost from MAVLink sequence gaps counted over every frame, not only the tapped ones."""
from __future__ import annotations

import math
import time

from gcs_tools.gui.bridge import TAPPED
from gcs_tools.gui.frames import FrameBuilder, LinkMonitor
from gcs_tools.linkstats import LinkCounter
from gcs_tools.vehicle import Vehicle
from link.inprocess import MemoryConnection
from link.mavlink import mavlink, new_codec


def test_monitor_waits_then_says_ok_then_lost_and_counts_the_losses():
    lm, c = LinkMonitor(), LinkCounter()
    assert lm.state(0.0, c)["status"] == "waiting"
    for i in range(5):
        c.feed((1, 1), i)
        lm.feed(100.0 + 0.1 * i)
    assert lm.state(100.5, c)["status"] == "ok"
    s = lm.state(104.5, c)
    assert s["status"] == "lost" and s["losses"] == 1 and s["age_s"] == 4.1


def _vehicle_stream(n: int, drop: set[int]):
    """A Vehicle (the GUI's tap on it) over memory; the vehicle sends ``n`` frames, alternating a tapped
    type with one the GUI does not tap (SYSTEM_TIME), numbered 0, 1, 2, ... by one codec as the autopilot
    does; the frames whose number is in ``drop`` are lost on the way."""
    assert "SYSTEM_TIME" not in TAPPED
    conn = MemoryConnection()
    v = Vehicle.over(conn)
    codec = new_codec(1, 1)
    sent = 0
    with v.listen(*TAPPED) as tap:
        for seq in range(n):
            t_ms = 1000 + 10 * seq
            if seq == 0:
                m = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC,
                                                      0, 0, mavlink.MAV_STATE_STANDBY, 3)
            elif seq % 2:
                m = mavlink.MAVLink_system_time_message(0, t_ms)
            else:
                m = mavlink.MAVLink_attitude_message(t_ms, 0.01, 0.02, 0.03, 0.0, 0.0, 0.0)
            codec.seq = seq % 256
            data = m.pack(codec)
            if seq not in drop:
                conn.deliver([data])
                sent += 1
        deadline = time.monotonic() + 5.0
        while v.link_stats.received < sent and time.monotonic() < deadline:
            v.wait_for_update(0.1)
        fb = FrameBuilder()
        wall = time.time()
        for m in v.drain(tap):
            fb.feed(m, wall, v)
        link = fb.frame(v, wall)["state"]["link"]
    v.close()
    return link, sent


def test_the_panel_shows_no_loss_on_a_loss_free_link_with_untapped_types():
    link, sent = _vehicle_stream(60, drop=set())
    assert link["status"] == "ok" and link["loss_pct"] == 0.0 and link["lost"] == 0
    # (the panel once counted gaps among the tapped frames only: 50 % "loss" here)


def test_the_panel_shows_the_frames_really_lost():
    link, sent = _vehicle_stream(60, drop={10, 11, 31})        # a tapped frame and untapped ones
    assert link["lost"] == 3 and math.isclose(link["loss_pct"], round(100 * 3 / 60, 2))
