"""The GUI's server without a browser or a vehicle: what the forms accept, and who the guard lets in."""
from __future__ import annotations

import math

import pytest
from starlette.testclient import TestClient

from gcs_tools.gui import forms
from gcs_tools.gui.frames import named_setpoints, target_ne_m
from gcs_tools.gui.security import is_loopback, loopback_hosts
from gcs_tools.gui.server import create_app
from gcs_tools.mission import Home
from gcs_tools.telemetry import NamedValue
from link import geo

HOME = Home(34.7107, -86.7505, 210.0)


@pytest.mark.parametrize("raw, why", [("abc", "not a number"), ("", "not a number"), (None, "a number is needed"),
                                      ("nan", "finite"), ("inf", "finite"), (True, "a number is needed"),
                                      (500, "outside"), ("-1", "outside")])
def test_a_bad_altitude_is_refused_with_the_reason(raw, why):
    with pytest.raises(forms.FormError, match=why) as e:
        forms.number("alt_ft", raw)
    assert "altitude above home (ft)" in str(e.value)


def test_offsets_in_feet_become_lat_lon_about_home():
    items = forms.mission_items([{"kind": "waypoint", "north_ft": "100", "east_ft": -50, "alt_ft": 30, "hold_s": 4},
                                 {"kind": "rtl"}], HOME)
    wp = items[0]
    n, e, _ = geo.geodetic_to_ned(wp.x, wp.y, HOME.alt_m, HOME.lat_deg, HOME.lon_deg, HOME.alt_m)
    assert abs(n - 30.48) < 1e-3 and abs(e + 15.24) < 1e-3
    assert abs(wp.z - 9.144) < 1e-9 and wp.param1 == 4
    rows = forms.mission_rows(items, HOME)
    assert rows[0]["north_ft"] == 100.0 and rows[0]["east_ft"] == -50.0 and rows[1]["kind"] == "rtl"


@pytest.mark.parametrize("row, why", [({"kind": "waypoint", "lat_deg": 91, "lon_deg": 0, "alt_ft": 30, "hold_s": 0},
                                       "item 1: latitude"),
                                      ({"kind": "waypoint", "alt_ft": 30, "hold_s": 0}, "needs lat/lon"),
                                      ({"kind": "jump"}, "kind 'jump'"),
                                      ({"kind": "waypoint", "north_ft": 1, "east_ft": 1, "alt_ft": 30,
                                        "hold_s": -2}, "hold time")])
def test_a_bad_mission_row_is_refused(row, why):
    with pytest.raises(forms.FormError, match=why):
        forms.mission_items([row], HOME)


def test_offsets_need_a_home():
    with pytest.raises(forms.FormError, match="home"):
        forms.mission_items([{"kind": "waypoint", "north_ft": 1, "east_ft": 1, "alt_ft": 30, "hold_s": 0}], None)


def test_parameter_values_by_type():
    assert forms.param_value("ATT_KP", "2.5") == 2.5
    with pytest.raises(forms.FormError, match="not an integer"):
        forms.param_value("EST_TYPE", "2.5", 6)               # MAV_PARAM_TYPE_INT32
    with pytest.raises(forms.FormError, match="outside"):
        forms.param_value("SOME_U8", 300, 1)
    with pytest.raises(forms.FormError, match="outside"):
        forms.param_value("ATT_KP", "1e39")                    # beyond REAL32
    with pytest.raises(forms.FormError, match="characters"):
        forms.param_value("A" * 17, 1)


def test_setpoints_and_target_from_the_control_variables():
    nv = {n: NamedValue(0.0, n, v) for n, v in
          (("phi_true", 0.1), ("theta_true", -0.05), ("psi_err", 0.2), ("alt_err", 1.5),
           ("d_lat", 3.0), ("d_lon", -4.0), ("dist", 10.0))}
    sp = named_setpoints(nv, 0.0, 0.0, 1.0, 8.0)
    assert sp["roll"] == 0.1 and sp["pitch"] == -0.05
    assert math.isclose(sp["yaw"], 1.2) and sp["alt"] == 9.5 and sp["approx"] == ["yaw", "alt"]
    (n, e), how = target_ne_m(nv, (1.0, 1.0), "POSCTL", [], None)
    assert math.isclose(n, 1.0 + 6.0) and math.isclose(e, 1.0 - 8.0) and how == "position error"
    rows = [{"north_ft": 100.0, "east_ft": 0.0}]
    (n, e), how = target_ne_m({}, (0.0, 0.0), "AUTO.MISSION", rows, 0)
    assert math.isclose(n, 30.48) and how == "mission item 0"
    assert target_ne_m({}, (0.0, 0.0), "POSCTL", rows, 0) == (None, None)


class FakeBridge:
    url = "udpin:127.0.0.1:1"

    def __init__(self):
        self.commands = []

    def poll(self):
        return []

    def snapshot(self):
        return {"params": {"ATT_KP": 2.5}, "types": {}, "params_state": "complete", "mission": [],
                "mission_state": "", "statustexts": []}

    def command(self, action, body):
        self.commands.append(action)
        return {"ok": True}


def _client(token=None, hosts=loopback_hosts(8080)):
    bridge = FakeBridge()
    return TestClient(create_app(bridge, token=token, allowed_hosts=hosts), base_url="http://127.0.0.1:8080"), bridge


def test_guard_on_loopback():
    c, bridge = _client()
    own = {"Origin": "http://127.0.0.1:8080"}
    r = c.get("/")
    assert r.status_code == 200 and r.headers["x-frame-options"] == "DENY"
    assert "frame-ancestors 'none'" in r.headers["content-security-policy"]
    assert c.get("/static/vendor/uPlot.iife.min.js").status_code == 200      # shipped, no CDN
    assert c.get("/static/../server.py").status_code == 404
    assert c.post("/api/command/arm", json={}, headers=own).json() == {"ok": True}
    assert c.post("/api/command/arm", json={}, headers={"Origin": "http://evil.example"}).status_code == 403
    assert c.post("/api/command/arm", json={}).status_code == 403                         # no Origin
    assert c.post("/api/command/arm", content="{}", headers={**own, "Content-Type": "text/plain"}).status_code == 415
    assert c.get("/api/params", headers={"Host": "attacker.example:8080"}).status_code == 400
    assert bridge.commands == ["arm"]
    with c.websocket_connect("ws://127.0.0.1:8080/ws", headers=own) as ws:
        assert ws.receive_json()["type"] == "hello"
    with pytest.raises(Exception):
        with c.websocket_connect("ws://127.0.0.1:8080/ws", headers={"Origin": "http://evil.example"}):
            pass


def test_guard_with_a_token():
    c, bridge = _client(token="s3cret", hosts=None)
    own = {"Origin": "http://127.0.0.1:8080"}
    assert c.get("/").status_code == 401
    assert c.get("/static/js/app.js").status_code == 401
    r = c.get("/?token=s3cret")
    assert r.status_code == 200 and 'content="s3cret"' in r.text
    assert c.get("/static/js/app.js").status_code == 200                                  # the cookie it set
    c.cookies.clear()
    assert c.post("/api/command/arm", json={}, headers={**own, "X-Minirotor-Token": "wrong"}).status_code == 401
    assert c.post("/api/command/arm", json={}, headers={**own, "X-Minirotor-Token": "s3cret"}).status_code == 200
    with pytest.raises(Exception):
        with c.websocket_connect("ws://127.0.0.1:8080/ws", headers=own):
            pass
    with c.websocket_connect("ws://127.0.0.1:8080/ws?token=s3cret", headers=own) as ws:
        assert ws.receive_json()["type"] == "hello"


def test_loopback_names():
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5") and not is_loopback("example.org")


def test_calibration_tracker_takes_the_words_after_the_ack():
    from gcs_tools.gui.calibration import CalibrationTracker
    c = CalibrationTracker()
    c.start("mag", 10.0, 0.0, in_air=True)
    for i in range(1, 41):                       # 400 deg in 10 deg steps
        c.on_attitude(10.0 + i * 0.33, math.radians((10.0 * i + 180.0) % 360.0 - 180.0))
    assert c.as_dict()["progress"] == 1.0 and c.state == "running"
    c.command_result(True, "accepted")
    assert c.state == "done"
    c.on_statustext("mag calibration done: offset +0.010 -0.020 +0.000 G")
    assert c.text.startswith("mag calibration done")
    c.on_statustext("gyro calibrated: bias 0 0 0 deg/s")          # another calibration's words: not ours
    assert c.text.startswith("mag calibration done")
    c.start("gyro", 20.0, 0.0, in_air=False)
    c.on_attitude(21.0, 0.0)
    assert c.as_dict()["progress"] == 0.5
    c.on_statustext("gyro calibration failed: the vehicle moved (3.00 deg/s)")
    assert c.state == "failed"


def test_a_non_loopback_http_gets_a_token():
    from gcs_tools.gui.cli import parse_http, token_for
    assert token_for("127.0.0.1", None) is None and token_for("localhost", None) is None
    t1, t2 = token_for("0.0.0.0", None), token_for("192.168.1.5", None)
    assert t1 and t2 and t1 != t2 and len(t1) >= 20
    assert token_for("127.0.0.1", "mine") == "mine"
    assert parse_http("127.0.0.1:0") == ("127.0.0.1", 0) and parse_http("[::1]:8080") == ("::1", 8080)
    for bad in ("8080", "host:x", "h:70000"):
        with pytest.raises(Exception):
            parse_http(bad)


def test_the_command_refuses_a_port_in_use(capsys):
    import socket
    from gcs_tools.gui.cli import main
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["--http", f"127.0.0.1:{port}", "--connect", "udpin:127.0.0.1:0"]) == 2
    assert f"cannot listen on 127.0.0.1:{port}" in capsys.readouterr().err
