"""Parameter protocol: list, read, set, reject, persistence, .parm defaults, loss."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from link.mavlink import mavlink as M
from autopilot.services.base import f32
from autopilot.services.params import ParamStore, SetResult, decode_wire_value, parse_parm
from autopilot.services.router import GroundServices

from conftest import Net, make_defs


def _set(c, name, value, ptype=M.MAV_PARAM_TYPE_REAL32):
    c.send(M.MAVLink_param_set_message(1, 1, name.encode(), value, ptype))


def test_full_list_in_one_round_trip(net, gcs, defs):
    gcs.send(M.MAVLink_param_request_list_message(1, 1))
    vals = gcs.take("PARAM_VALUE")
    assert gcs.sent == 1
    assert len(vals) == len(defs) == 200
    assert [v.param_index for v in vals] == list(range(len(defs)))
    assert all(v.param_count == len(defs) and v.param_type == M.MAV_PARAM_TYPE_REAL32 for v in vals)
    assert [v.param_id for v in vals] == [d.name for d in defs]
    assert vals[0].param_value == 0.0 and vals[1].param_value == f32(0.05)


def test_read_by_name_and_index_and_unknown(net, gcs):
    gcs.send(M.MAVLink_param_request_read_message(1, 1, b"HDG_KP", -1))
    v = gcs.take("PARAM_VALUE")
    assert len(v) == 1 and v[0].param_id == "HDG_KP" and v[0].param_index == 2 and v[0].param_value == 1.5
    gcs.send(M.MAVLink_param_request_read_message(1, 1, b"", 3))
    assert gcs.take("PARAM_VALUE")[0].param_id == "MIS_TKO_ALT"
    gcs.send(M.MAVLink_param_request_read_message(1, 1, b"NOPE", -1))
    assert not gcs.take("PARAM_VALUE") and gcs.take("STATUSTEXT")
    gcs.send(M.MAVLink_param_request_read_message(1, 1, b"", 9999))
    assert not gcs.take("PARAM_VALUE")


def test_set_echoed_identically_everywhere_persisted_and_notified(net, gs, gcs, tmp_path, defs):
    other = net.client("api", system_id=245)
    seen = []
    gs.params.subscribe(lambda n, v: seen.append((n, v)))
    _set(gcs, "HDG_KP", 2.7)
    echo = gcs.take("PARAM_VALUE")
    assert len(echo) == 1 and echo[0].param_id == "HDG_KP" and echo[0].param_value == f32(2.7)
    assert echo[0].param_type == M.MAV_PARAM_TYPE_REAL32 and echo[0].param_index == 2
    assert other.take("PARAM_VALUE")[0].param_value == f32(2.7)       # other ground stations see it
    assert seen == [("HDG_KP", f32(2.7))] and gs.params["HDG_KP"] == f32(2.7)
    assert json.loads((tmp_path / "params.json").read_text())["params"]["HDG_KP"] == f32(2.7)
    assert ParamStore.in_work_dir(tmp_path, defs)["HDG_KP"] == f32(2.7)
    net.tick()                                                       # no duplicate echo on the next tick
    assert not gcs.take("PARAM_VALUE")


@pytest.mark.parametrize("name,value", [("HDG_KP", 11.0), ("HDG_KP", -0.5), ("HDG_KP", math.nan),
                                        ("HDG_KP", math.inf), ("EST_TYPE", 1.5), ("EST_TYPE", 4.0)])
def test_invalid_set_echoes_unchanged_value_and_statustext(net, gs, gcs, name, value):
    before = gs.params[name]
    _set(gcs, name, value)
    echo = gcs.take("PARAM_VALUE")
    assert len(echo) == 1 and echo[0].param_value == f32(before) and echo[0].param_id == name
    st = gcs.take("STATUSTEXT")
    assert st and st[0].severity == M.MAV_SEVERITY_WARNING and name in st[0].text
    assert gs.params[name] == before


def test_unknown_name_gets_statustext_only(net, gcs):
    _set(gcs, "NO_SUCH_PARAM", 1.0)
    assert not gcs.take("PARAM_VALUE")
    assert "no such parameter" in gcs.take("STATUSTEXT")[0].text


def test_float32_bound_and_bytewise_integer(net, gs, gcs):
    _set(gcs, "ALT_KP", f32(0.1))                  # max 0.1: float32(0.1) > 0.1 as a double
    assert gcs.take("PARAM_VALUE")[0].param_value == f32(0.1) and gs.params["ALT_KP"] == 0.1
    assert not gcs.take("STATUSTEXT")
    import struct
    as_float = struct.unpack("<f", struct.pack("<i", 2))[0]
    assert decode_wire_value(as_float, M.MAV_PARAM_TYPE_INT32) == 2.0
    _set(gcs, "EST_TYPE", as_float, M.MAV_PARAM_TYPE_INT32)
    assert gs.params["EST_TYPE"] == 2.0
    assert gcs.take("PARAM_VALUE")[0].param_value == 2.0       # echoed as REAL32, integer-valued


def test_store_api_results(defs):
    s = ParamStore(defs)
    assert s.set("A" * 17, 1.0)[0] is SetResult.NAME_TOO_LONG
    assert s.set("NOPE", 1.0)[0] is SetResult.UNKNOWN_NAME
    assert s.set("HDG_KP", math.nan)[0] is SetResult.INVALID_VALUE
    assert s.set("HDG_KP", 3.0) == (SetResult.OK, None) and s["HDG_KP"] == 3.0
    assert len(s) == len(defs) and s.index_of["EST_TYPE"] == 0


def test_vehicle_side_change_and_storage_reset_broadcast(net, gs, gcs):
    gs.params.set("HDG_KP", 4.0)
    net.tick()
    v = gcs.take("PARAM_VALUE")
    assert [(m.param_id, m.param_value) for m in v] == [("HDG_KP", 4.0)]
    gcs.command_long(M.MAV_CMD_PREFLIGHT_STORAGE, 2, -1)
    assert gcs.ack(M.MAV_CMD_PREFLIGHT_STORAGE).result == M.MAV_RESULT_ACCEPTED
    net.tick()
    assert [(m.param_id, m.param_value) for m in gcs.take("PARAM_VALUE")] == [("HDG_KP", 1.5)]


def test_parm_file_defaults(tmp_path, defs):
    p = tmp_path / "x.parm"
    p.write_text("# MAVProxy\nHDG_KP   2.5\nALT_KP,0.07\nEST_TYPE\t2  # tab\nUNKNOWN 1\nHDG_KP_BAD x\n\n")
    pairs, warn = parse_parm(p.read_text())
    assert ("ALT_KP", 0.07) in pairs and len(warn) == 1
    s = ParamStore.in_work_dir(tmp_path / "wd", defs, parm_file=p)
    assert s["HDG_KP"] == 2.5 and s["ALT_KP"] == 0.07 and s["EST_TYPE"] == 2
    assert any("UNKNOWN" in w for w in s.load_warnings)
    s.set("HDG_KP", 9.0)
    s.reset_to_defaults()
    assert s["HDG_KP"] == 2.5                       # the .parm values are the defaults
    assert "HDG_KP           2.5\n" in s.to_parm()


def test_list_completes_through_20_percent_loss(gs):
    net = Net(gs, loss=0.2, seed=7)
    c = net.client("lossy")
    n = len(gs.params)
    have: dict[int, float] = {}
    for _ in range(50):
        if not have:
            c.send(M.MAVLink_param_request_list_message(1, 1))
        else:
            for i in sorted(set(range(n)) - set(have))[:20]:
                c.send(M.MAVLink_param_request_read_message(1, 1, b"", i))
        for v in c.take("PARAM_VALUE"):
            have[v.param_index] = v.param_value
        if len(have) == n:
            break
    assert len(have) == n
    # and a set, repeated until the identical echo arrives (as MAVSDK does)
    for tries in range(1, 30):
        _set(c, "HDG_KP", 3.25)
        if any(v.param_id == "HDG_KP" and v.param_value == 3.25 for v in c.take("PARAM_VALUE")):
            break
    assert gs.params["HDG_KP"] == 3.25 and tries < 30


WRITER = textwrap.dedent("""
    import sys, itertools
    sys.path.insert(0, {root!r}); sys.path.insert(0, {tests!r})
    from conftest import make_defs
    from autopilot.services.params import ParamStore
    from autopilot.services.mission import MissionService
    from autopilot.services.mission_items import MissionItem
    s = ParamStore.in_work_dir({wd!r}, make_defs(40))
    m = MissionService({wd!r} + "/mission.json")
    print("ready", flush=True)
    for i in itertools.count():
        v = float(i % 1000)
        for d in s.defs[5:]:
            s._values[d.name] = v        # every value from the same write is the same number
        s.save()
        m.replace(tuple(MissionItem(k, 16, 3, lat_deg=1.0, lon_deg=2.0, alt_m=v) for k in range(1 + i % 30)))
""")


def test_kill_9_during_writes_never_corrupts(tmp_path):
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    code = WRITER.format(root=root, tests=os.path.dirname(os.path.abspath(__file__)), wd=str(tmp_path))
    defs = make_defs(40)
    from autopilot.services.mission import MissionService
    seen_values = set()
    for k in range(8):
        proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)
        assert proc.stdout.readline().strip() == b"ready"
        time.sleep(0.05 + 0.013 * k)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        s = ParamStore(defs, tmp_path / "params.json")
        assert s.load() == []
        vals = {s[d.name] for d in defs[5:]}
        assert len(vals) == 1                      # one complete write, never a mix or a torn file
        seen_values |= vals
        m = MissionService(tmp_path / "mission.json")
        assert m.load_warnings == [] and m.items
        assert len({i.alt_m for i in m.items}) == 1
    assert len(seen_values) > 1
    assert not list(tmp_path.glob(".*.tmp"))          # killed writers' temp files are cleaned on load


def test_the_real_parameter_table_lists(tmp_path, vehicle):
    from autopilot.params import PARAMS
    from autopilot.services.router import GroundServices
    gs = GroundServices(vehicle, work_dir=tmp_path)
    net = Net(gs)
    c = net.client("gcs")
    c.send(M.MAVLink_param_request_list_message(1, 1))
    vals = c.take("PARAM_VALUE")
    assert [v.param_id for v in vals] == [p.name for p in PARAMS]
    for p, v in zip(PARAMS, vals):
        assert v.param_value == f32(p.default) and (not p.integer or v.param_value == int(v.param_value))


@pytest.mark.parametrize("saved", [
    {"params": {"ALT_KP": "inf", "HDG_KP": 1e9, "EST_TYPE": "abc", "NAV_ALT_MAX": None, "POS_KP": [1, 2]}},
    {"params": ["ALT_KP", 1.0]},
    ["not", "a", "table"],
])
def test_bad_persisted_values_refused_on_load_defaults_used(tmp_path, saved):
    """Issue 9 item 5: a bad params.json never stops the start; each bad value is refused with a
    STATUSTEXT and its default kept."""
    import json
    from autopilot.params import PARAMS
    from autopilot.services.vehicle_edge import VehicleEdge
    (tmp_path / "params.json").write_text(json.dumps(saved))
    v = VehicleEdge.in_work_dir(tmp_path)             # what `minirotor autopilot` builds first
    for d in PARAMS:
        assert v.params[d.name] == d.default
    gs = GroundServices(v, system_id=1, work_dir=tmp_path, params=v.params)
    gs.add_link("gcs")
    texts = "".join(o.msg.text for o in gs.tick(0) if o.msg.get_type() == "STATUSTEXT")
    assert texts and "params.json" in texts
    if isinstance(saved, dict) and isinstance(saved["params"], dict):
        for name in saved["params"]:
            assert name in texts
