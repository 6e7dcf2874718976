"""Mission protocol: upload/download (INT and legacy), timeouts, retries, every reject code, atomic replace, loss."""
from __future__ import annotations

import math

import pytest

from link.mavlink import mavlink as M
from autopilot.services.mission import MissionService, check_item
from autopilot.services.mission_items import MissionItem

from conftest import Net

REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
LAT, LON = 34.7251, -86.6453


def item_int(seq, cmd=M.MAV_CMD_NAV_WAYPOINT, frame=REL, p=(0.0, 0.0, 0.0, math.nan), lat=LAT, lon=LON, alt=9.0,
             mtype=M.MAV_MISSION_TYPE_MISSION):
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, *p, int(round(lat * 1e7)),
                                              int(round(lon * 1e7)), alt, mtype)


def item_legacy(seq, cmd=M.MAV_CMD_NAV_WAYPOINT, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT, lat=LAT, lon=LON, alt=9.0):
    return M.MAVLink_mission_item_message(1, 1, seq, frame, cmd, 0, 1, 5.0, 0.0, 0.0, 90.0, lat, lon, alt, 0)


def plan(n):
    return [item_int(i, lat=LAT + i * 1e-4, lon=LON - i * 1e-4, alt=9.0 + i, p=(float(i), 0.0, 0.0, math.nan))
            for i in range(n)]


def upload(net, c, items, max_steps=2000, resend_count_after=40):
    """A ground station's side of the upload: answer every request; return the final MISSION_ACK."""
    c.send(M.MAVLink_mission_count_message(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION))
    idle = 0
    for _ in range(max_steps):
        progressed = False
        for m in c.take("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"):
            if m.get_type() == "MISSION_ACK":
                return m
            c.send(items[m.seq])
            progressed = True
        if not progressed:
            idle += 1
            net.tick(50_000)
            if idle % resend_count_after == 0:
                c.send(M.MAVLink_mission_count_message(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION))
    raise AssertionError("upload did not finish")


def download(net, c, use_int=True, max_steps=2000):
    c.send(M.MAVLink_mission_request_list_message(1, 1, M.MAV_MISSION_TYPE_MISSION))
    count, got, idle = None, {}, 0
    req = M.MAVLink_mission_request_int_message if use_int else M.MAVLink_mission_request_message
    for _ in range(max_steps):
        for m in c.take("MISSION_COUNT"):
            count = m.count
        for m in c.take("MISSION_ITEM_INT", "MISSION_ITEM"):
            got[m.seq] = m
        if count is not None:
            missing = [i for i in range(count) if i not in got]
            if not missing:
                c.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, 0))
                return [got[i] for i in range(count)]
            c.send(req(1, 1, missing[0], 0))
        else:
            idle += 1
            net.tick(50_000)
            if idle % 40 == 0:
                c.send(M.MAVLink_mission_request_list_message(1, 1, M.MAV_MISSION_TYPE_MISSION))
        if count is not None and not got.get(missing[0]):
            net.tick(10_000)
    raise AssertionError("download did not finish")


def test_upload_download_int_round_trip(net, gs, gcs):
    items = plan(10)
    ack = upload(net, gcs, items)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert gcs.sent == 11                             # COUNT + one item per request: no wasted round trips
    assert len(gs.mission.items) == 10 and gs.mission.items[0].seq == 0
    it = gs.mission.items[3]
    assert it.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT and it.command == M.MAV_CMD_NAV_WAYPOINT
    assert it.param1 == 3.0 and math.isnan(it.param4) and it.alt_m == 12.0   # NaN yaw kept = "default"
    assert it.lat_deg == pytest.approx(LAT + 3e-4, abs=1e-7)
    back = download(net, gcs)
    for a, b in zip(items, back):
        assert (a.x, a.y, a.seq, a.command) == (b.x, b.y, b.seq, b.command) and a.z == b.z
        assert b.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT and math.isnan(b.param4)
    assert back[0].current == 1 and back[1].current == 0


def test_legacy_upload_and_download(net, gs, gcs):
    items = [item_legacy(i, lat=LAT + i * 1e-4) for i in range(4)]
    assert upload(net, gcs, items).type == M.MAV_MISSION_ACCEPTED
    back = download(net, gcs, use_int=False)
    assert all(m.get_type() == "MISSION_ITEM" for m in back)
    assert back[2].x == pytest.approx(LAT + 2e-4, abs=1e-6) and back[2].param4 == 90.0


def test_all_supported_commands(net, gs, gcs):
    MIS = M.MAV_FRAME_MISSION
    items = [item_int(0, M.MAV_CMD_NAV_TAKEOFF, lat=0, lon=0, alt=10.0),
             item_int(1, p=(2.0, 1.0, 0.0, 45.0)),
             item_int(2, M.MAV_CMD_DO_CHANGE_SPEED, MIS, (1.0, 3.0, -1.0, 0.0), 0, 0, 0),
             item_int(3, M.MAV_CMD_NAV_LOITER_TIME, p=(10.0, 0.0, 0.0, math.nan)),
             item_int(4, M.MAV_CMD_DO_JUMP, MIS, (1.0, 2.0, 0.0, 0.0), 0, 0, 0),
             item_int(5, M.MAV_CMD_NAV_LOITER_UNLIM, frame=M.MAV_FRAME_GLOBAL_INT, alt=200.0),
             item_int(6, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, MIS, lat=0, lon=0, alt=0),
             item_int(7, M.MAV_CMD_NAV_LAND, lat=0, lon=0, alt=0)]
    assert upload(net, gcs, items).type == M.MAV_MISSION_ACCEPTED
    got = gs.mission.items
    assert math.isnan(got[0].lat_deg) and got[0].alt_m == 10.0           # takeoff "here"
    assert got[5].frame == M.MAV_FRAME_GLOBAL and not got[5].relative_alt
    assert got[2].frame == M.MAV_FRAME_MISSION and got[4].param1 == 1.0


@pytest.mark.parametrize("bad,code", [
    (item_int(1, cmd=M.MAV_CMD_NAV_SPLINE_WAYPOINT), M.MAV_MISSION_UNSUPPORTED),
    (item_int(1, cmd=M.MAV_CMD_DO_SET_SERVO, frame=M.MAV_FRAME_MISSION), M.MAV_MISSION_UNSUPPORTED),
    (item_int(1, frame=M.MAV_FRAME_LOCAL_NED), M.MAV_MISSION_UNSUPPORTED_FRAME),
    (item_int(1, frame=M.MAV_FRAME_GLOBAL_TERRAIN_ALT), M.MAV_MISSION_UNSUPPORTED_FRAME),
    (item_int(1, lat=91.0), M.MAV_MISSION_INVALID_PARAM5_X),
    (item_int(1, lon=-181.0), M.MAV_MISSION_INVALID_PARAM6_Y),
    (item_int(1, alt=math.inf), M.MAV_MISSION_INVALID_PARAM7),
    (item_int(1, alt=1e6), M.MAV_MISSION_INVALID_PARAM7),
    (item_int(1, p=(-3.0, 0.0, 0.0, 0.0)), M.MAV_MISSION_INVALID_PARAM1),
    (item_int(1, lat=0, lon=0), M.MAV_MISSION_ACCEPTED),                 # 0,0 is a real (odd) waypoint
    (item_int(1, cmd=M.MAV_CMD_DO_JUMP, frame=M.MAV_FRAME_MISSION, p=(7.0, 1.0, 0.0, 0.0)),
     M.MAV_MISSION_INVALID_PARAM1),
    (item_int(1, cmd=M.MAV_CMD_DO_JUMP, frame=M.MAV_FRAME_MISSION, p=(0.0, -5.0, 0.0, 0.0)),
     M.MAV_MISSION_INVALID_PARAM2),
    (item_int(1, cmd=M.MAV_CMD_DO_CHANGE_SPEED, frame=M.MAV_FRAME_MISSION, p=(1.0, -7.0, 0.0, 0.0)),
     M.MAV_MISSION_INVALID_PARAM2),
    (item_int(5), M.MAV_MISSION_INVALID_SEQUENCE),
])
def test_rejects_with_the_right_code_and_keeps_old_mission(net, gs, gcs, bad, code):
    assert upload(net, gcs, plan(2)).type == M.MAV_MISSION_ACCEPTED
    old = gs.mission.items
    items = [plan(3)[0], bad, plan(3)[2]]
    ack = upload(net, gcs, items)
    assert ack.type == code
    if code != M.MAV_MISSION_ACCEPTED:
        assert gs.mission.items == old
        assert gcs.take("STATUSTEXT") or code == M.MAV_MISSION_INVALID_SEQUENCE


def test_no_space_fence_rally_and_denied(net, gs, gcs):
    gcs.send(M.MAVLink_mission_count_message(1, 1, 10_000, M.MAV_MISSION_TYPE_MISSION))
    assert gcs.take("MISSION_ACK")[0].type == M.MAV_MISSION_NO_SPACE
    for t in (M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY):
        gcs.send(M.MAVLink_mission_count_message(1, 1, 3, t))
        gcs.send(M.MAVLink_mission_request_list_message(1, 1, t))
        gcs.send(M.MAVLink_mission_clear_all_message(1, 1, t))
        acks = gcs.take("MISSION_ACK")
        assert [a.type for a in acks] == [M.MAV_MISSION_UNSUPPORTED] * 3 and all(a.mission_type == t for a in acks)
    gcs.send(M.MAVLink_mission_count_message(1, 1, 3, 0))
    assert gcs.take("MISSION_REQUEST_INT")[0].seq == 0
    other = net.client("api", system_id=245)
    other.send(M.MAVLink_mission_count_message(1, 1, 2, 0))
    assert other.take("MISSION_ACK")[0].type == M.MAV_MISSION_DENIED
    other.send(item_int(0))
    assert other.take("MISSION_ACK")[0].type == M.MAV_MISSION_DENIED


def test_vehicle_retries_then_times_out_cleanly(net, gs, gcs):
    other = net.client("api", system_id=245)
    assert upload(net, gcs, plan(2)).type == M.MAV_MISSION_ACCEPTED
    old = gs.mission.items
    gcs.send(M.MAVLink_mission_count_message(1, 1, 5, 0))
    gcs.send(plan(5)[0])                     # then the ground station vanishes
    reqs = gcs.take("MISSION_REQUEST_INT")
    assert [r.seq for r in reqs] == [0, 1]
    for _ in range(40):
        net.tick(50_000)                     # 2 s of vehicle time; retry every 0.2 s, 5 times
    reqs = gcs.take("MISSION_REQUEST_INT")
    assert [r.seq for r in reqs] == [1] * 5
    ack = gcs.take("MISSION_ACK")
    assert len(ack) == 1 and ack[0].type == M.MAV_MISSION_OPERATION_CANCELLED
    assert gs.mission.items == old and not gs.mission.busy
    # the timeout's STATUSTEXT reaches every ground station, not only the one that vanished
    assert any("timed out" in m.text for m in gcs.take("STATUSTEXT"))
    assert any("timed out" in m.text for m in other.take("STATUSTEXT"))
    # the next upload works at once
    assert upload(net, gcs, plan(3)).type == M.MAV_MISSION_ACCEPTED and len(gs.mission.items) == 3


def test_retry_after_a_lost_item_and_duplicates_ignored(net, gs, gcs):
    items = plan(3)
    gcs.send(M.MAVLink_mission_count_message(1, 1, 3, 0))
    gcs.take("MISSION_REQUEST_INT")
    gcs.send(items[0])
    gcs.send(items[0])                       # a duplicate: ignored, nothing appended twice
    assert [r.seq for r in gcs.take("MISSION_REQUEST_INT")] == [1]
    net.tick(250_000)                        # item 1 "lost": the vehicle asks again
    assert [r.seq for r in gcs.take("MISSION_REQUEST_INT")] == [1]
    gcs.send(items[1])
    gcs.send(items[2])
    assert gcs.take("MISSION_ACK")[0].type == M.MAV_MISSION_ACCEPTED
    gcs.send(items[2])                       # our ACK was lost: the repeated last item is ACKed again
    assert gcs.take("MISSION_ACK")[0].type == M.MAV_MISSION_ACCEPTED
    assert len(gs.mission.items) == 3


def test_in_flight_replace_is_atomic(net, gs, gcs):
    seen = []
    gs.mission.subscribe(lambda items: seen.append(items))
    assert upload(net, gcs, plan(4)).type == M.MAV_MISSION_ACCEPTED
    gs.mission_set_current(2)
    new = [item_int(i, lat=LAT - 0.001 * i) for i in range(6)]
    gcs.send(M.MAVLink_mission_count_message(1, 1, 6, 0))
    for k in range(5):
        req = gcs.take("MISSION_REQUEST_INT")
        gcs.send(new[req[-1].seq])
        assert len(gs.mission.items) == 4 and gs.mission.current == 2     # old list until complete
    req = gcs.take("MISSION_REQUEST_INT")
    gcs.send(new[req[-1].seq])
    assert gcs.take("MISSION_ACK")[0].type == M.MAV_MISSION_ACCEPTED
    assert [len(s) for s in seen] == [4, 6] and gs.mission.current == 0
    assert gs.mission.items[5].lat_deg == pytest.approx(LAT - 0.005, abs=1e-7)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_upload_and_download_through_20_percent_loss(gs, seed):
    net = Net(gs, loss=0.2, seed=seed)
    c = net.client("lossy")
    items = plan(40)
    for attempt in range(5):                 # a lost final ACK: the ground station's timeout asks again
        ack = upload(net, c, items)
        if ack.type == M.MAV_MISSION_ACCEPTED:
            break
    assert ack.type == M.MAV_MISSION_ACCEPTED and len(gs.mission.items) == 40
    back = download(net, c)
    assert [(b.x, b.y) for b in back] == [(a.x, a.y) for a in items]


def test_set_current_clear_reached_and_persistence(net, gs, gcs, tmp_path):
    assert upload(net, gcs, plan(5)).type == M.MAV_MISSION_ACCEPTED
    gcs.take("MISSION_CURRENT")
    jumps = []
    gs.mission.subscribe_current(jumps.append)
    gcs.send(M.MAVLink_mission_set_current_message(1, 1, 3))
    assert gcs.take("MISSION_CURRENT")[0].seq == 3 and jumps == [3]
    gcs.send(M.MAVLink_mission_set_current_message(1, 1, 9))
    assert gcs.take("MISSION_CURRENT")[0].seq == 3 and gcs.take("STATUSTEXT")
    reached = gs.mission_item_reached(4)
    assert [o.msg.get_type() for o in reached] == ["MISSION_ITEM_REACHED"] and reached[0].msg.seq == 4
    again = MissionService(tmp_path / "mission.json")
    assert repr(again.items) == repr(gs.mission.items)
    gcs.send(M.MAVLink_mission_clear_all_message(1, 1, 0))
    assert gcs.take("MISSION_ACK")[0].type == M.MAV_MISSION_ACCEPTED and gs.mission.items == ()
    assert MissionService(tmp_path / "mission.json").items == ()
    gcs.send(M.MAVLink_mission_request_list_message(1, 1, 0))
    assert gcs.take("MISSION_COUNT")[0].count == 0
    gcs.send(M.MAVLink_mission_request_int_message(1, 1, 0, 0))
    assert gcs.take("MISSION_ACK")[0].type == M.MAV_MISSION_INVALID_SEQUENCE


def test_count_resent_until_first_request(net, gs, gcs):
    assert upload(net, gcs, plan(2)).type == M.MAV_MISSION_ACCEPTED
    gcs.send(M.MAVLink_mission_request_list_message(1, 1, 0))
    assert len(gcs.take("MISSION_COUNT")) == 1
    for _ in range(10):
        net.tick(100_000)
    assert len(gcs.take("MISSION_COUNT")) == 5             # every 0.2 s, 5 times, then given up


def test_check_item_direct():
    ok = MissionItem(0, M.MAV_CMD_NAV_WAYPOINT, M.MAV_FRAME_GLOBAL, lat_deg=1.0, lon_deg=2.0, alt_m=3.0)
    assert check_item(ok) == M.MAV_MISSION_ACCEPTED
    assert MissionItem.from_dict(ok.to_dict()) == ok


def test_transfer_timeouts_can_run_on_a_separate_clock(net, gs, gcs):
    data = M.MAVLink_mission_count_message(1, 1, 3, 0).pack(gcs.codec)
    gs.receive("gcs", data, t_us=0, transfer_us=10_000_000)
    for k in range(1, 50):                               # simulated time races ahead (a 100x speed-up) ...
        outs = gs.tick(k * 1_000_000, transfer_us=10_000_000 + k * 10_000)
        assert not [o for o in outs if o.msg.get_type() == "MISSION_ACK"]
    assert gs.mission.busy                              # ... but only 0.49 s of the transfer clock passed


def test_mavproxy_style_client_answering_only_legacy_requests(net, gs, gcs):
    """MAVProxy's wp module ignores MISSION_REQUEST_INT and answers MISSION_REQUEST with MISSION_ITEM_INT."""
    items = plan(5)

    def run():
        gcs.send(M.MAVLink_mission_count_message(1, 1, len(items), 0))
        for _ in range(200):
            got = gcs.take("MISSION_REQUEST", "MISSION_ACK", "MISSION_REQUEST_INT")
            for m in got:
                if m.get_type() == "MISSION_ACK":
                    return m
                if m.get_type() == "MISSION_REQUEST":
                    gcs.send(items[m.seq])
            if not got:
                net.tick(50_000)

    t0 = net.t_us
    assert run().type == M.MAV_MISSION_ACCEPTED and len(gs.mission.items) == 5
    assert net.t_us - t0 <= 2 * gs.mission.retry_us + 200_000        # one retry lost to the INT request
    t0 = net.t_us
    assert run().type == M.MAV_MISSION_ACCEPTED
    assert net.t_us == t0                                            # remembered: legacy from the start


def test_mavsdk_style_client_nacking_legacy_requests(gs):
    """MAVSDK answers a legacy MISSION_REQUEST with MISSION_ACK UNSUPPORTED: back to INT, transfer goes on."""
    for seed in range(5):
        net = Net(gs, loss=0.3, seed=seed)
        c = net.client("sdk")
        items = plan(8)
        c.send(M.MAVLink_mission_count_message(1, 1, len(items), 0))
        ack = None
        for _ in range(2000):
            for m in c.take("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"):
                if m.get_type() == "MISSION_ACK":
                    ack = m
                elif m.get_type() == "MISSION_REQUEST":
                    c.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_UNSUPPORTED, 0))
                else:
                    c.send(items[m.seq])
            if ack is not None:
                break
            net.tick(50_000)
            if not gs.mission.busy and ack is None:
                c.send(M.MAVLink_mission_count_message(1, 1, len(items), 0))   # the client's own retry
        assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED, seed


def test_repeated_count_mid_transfer_continues(net, gs, gcs):
    items = plan(4)
    gcs.send(M.MAVLink_mission_count_message(1, 1, 4, 0))
    gcs.send(items[0])
    gcs.send(items[1])
    gcs.take("MISSION_REQUEST_INT")
    gcs.send(M.MAVLink_mission_count_message(1, 1, 4, 0))          # the client's own retry
    assert [r.seq for r in gcs.take("MISSION_REQUEST_INT")] == [2]
    gcs.send(M.MAVLink_mission_count_message(1, 1, 3, 0))          # a different count: a new upload
    assert [r.seq for r in gcs.take("MISSION_REQUEST_INT")] == [0]


def test_int32_max_coordinates_mean_here_for_takeoff_and_land():
    from autopilot.services.mission import INT32_MAX, item_from_msg
    from link.mavlink import mavlink
    m = mavlink.MAVLink_mission_item_int_message(1, 1, 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                                 mavlink.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0, float("nan"),
                                                 INT32_MAX, INT32_MAX, 9.1, 0)
    item = item_from_msg(m)
    assert math.isnan(item.lat_deg) and math.isnan(item.lon_deg) and item.alt_m == pytest.approx(9.1)
