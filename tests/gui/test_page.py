"""The page against a real vehicle at 1x: it loads clean, its values move, edits, uploads and arming work,
a foreign Origin is refused, two pages work at once, link loss is shown and recovered.  Speed is measured
and printed (telemetry to screen, plot frames per second, time to interactive), not asserted."""
from __future__ import annotations

import math
import os
import signal
import statistics
import time

from gcs_tools.testing import descendants
from link import geo
from link.mavlink import mavlink

from .conftest import open_page, report, shot

FIELDS = ("roll_deg", "pitch_deg", "yaw_deg", "alt_m", "mode", "armed", "gps", "est_err_deg")
ACTIONS = ("arm", "disarm", "takeoff", "land", "rtl", "calibrate-gyro", "calibrate-mag", "calibrate-level",
           "upload-mission")


ECHO_IS = "Math.abs(document.querySelector('[data-param=%s] [data-echo]').textContent - %r) < 1e-6"


def _text(page, sel):
    return page.locator(sel).first.inner_text().strip()


def test_page_loads_clean_and_is_interactive(rig, page, browser):
    m = page.evaluate("window.__gui")
    report(f"time to interactive: {page.ready_s * 1000:.0f} ms from navigation to usable (wall); on the page's "
           f"clock: scripts run {m['t_module_ms']:.0f} ms, WebSocket open {m['t_ws_open_ms']:.0f} ms, "
           f"hello {m['t_hello_ms']:.0f} ms, first frame drawn {m['t_ready_ms']:.0f} ms (target 2 s)")
    for name in FIELDS:
        assert page.locator(f'[data-field="{name}"]').count() == 1, name
    for action in ACTIONS:
        assert page.locator(f'[data-action="{action}"]').count() == 1, action
    page.wait_for_function("document.querySelectorAll('[data-param]').length > 20", timeout=15000)
    rig.v.wait_sim_s(1.0)
    assert page.errors == [], page.errors
    shot(page, "page-on-ground.png")
    ctx, strict = open_page(browser, rig.url, enforce_csp=True)       # the page as a person gets it, CSP and all
    try:
        strict.locator("[data-param]").nth(20).wait_for(timeout=15000)
        strict.locator("#s-gyro").filter(has_text=".").wait_for(timeout=10000)
        assert strict.errors == [], strict.errors
    finally:
        ctx.close()


def test_live_values_move(rig, page):
    page.wait_for_function("document.querySelector('[data-field=gps]').textContent.includes('fix')", timeout=10000)
    att_t, gyro, t_sim = set(), set(), []
    for _ in range(8):
        rig.v.wait_sim_s(0.25)
        att_t.add(page.evaluate("window.__gui.shown.at(-1)[0]"))     # time_boot_ms of the ATTITUDE on screen
        gyro.add(_text(page, "#s-gyro"))
        t_sim.append(float(_text(page, "#tsim")))
    # a new ATTITUDE on screen at (nearly) every look: standing still, its text may not change at 0.1 deg
    assert len(att_t) >= 6, f"the attitude on the page was not refreshed: {sorted(att_t)}"
    assert len(gyro) >= 4, f"the raw gyro on the page did not change: {gyro}"
    assert t_sim[-1] > t_sim[0], t_sim
    err = _text(page, '[data-field="est_err_deg"]')
    assert math.isfinite(float(err)), err               # SIM_STATE truth is streamed: a number, not "no truth"
    assert _text(page, '[data-field="mode"]') == rig.v.mode
    assert "3D fix" in _text(page, '[data-field="gps"]')
    assert page.evaluate("window.__gui.plot_frames") > 10
    assert page.errors == []


def test_latency_and_frame_rate_measured(rig, page):
    """Telemetry to screen: the wall time an ATTITUDE reached the independent client against the wall time
    the page showed the same message (same machine, same clock).  Plot redraws per second."""
    rig.client.stream(mavlink.MAVLINK_MSG_ID_ATTITUDE, 120.0)    # every tick: whatever the page shows, it has it
    rig.v.wait_sim_s(1.0)
    m0 = page.evaluate("({p: window.__gui.plot_frames, r: window.__gui.renders, n: window.__gui.shown.length, "
                       "f: window.__gui.frames_rx, ms: window.__gui.render_ms})")
    w0 = time.monotonic()
    rig.v.wait_sim_s(5.0)
    m1 = page.evaluate("({p: window.__gui.plot_frames, r: window.__gui.renders, shown: window.__gui.shown, "
                       "f: window.__gui.frames_rx, ms: window.__gui.render_ms})")
    wall = time.monotonic() - w0
    fps = (m1["p"] - m0["p"]) / wall
    arrivals = rig.client.attitude_wall
    lat_ms = [shown_ms - arrivals[t_ms] * 1000.0 for t_ms, shown_ms in m1["shown"][m0["n"]:] if t_ms in arrivals]
    assert len(lat_ms) > 5, "too few ATTITUDE messages matched between the page and the client"
    lat_ms.sort()
    p95 = lat_ms[int(0.95 * (len(lat_ms) - 1))]
    report(f"telemetry to screen (ATTITUDE at the client -> shown on the page): median "
           f"{statistics.median(lat_ms):.0f} ms, 95 % {p95:.0f} ms, max {lat_ms[-1]:.0f} ms over {len(lat_ms)} "
           f"messages (target 200 ms)")
    report(f"plots: {fps:.1f} frames/s with the SITL at 1x over {wall:.1f} s (target 20); frames received "
           f"{(m1['f'] - m0['f']) / wall:.1f}/s, page renders {(m1['r'] - m0['r']) / wall:.1f}/s taking "
           f"{(m1['ms'] - m0['ms']) / max(1, m1['r'] - m0['r']):.1f} ms each; "
           f"{os.getloadavg()[0]:.1f} load average on {os.cpu_count()} cores")
    report(f"link panel: {_text(page, '#link-detail')}")


def test_gain_edit_round_trips(rig, page):
    row = page.locator('[data-param="ATT_KP"]')
    row.wait_for(timeout=15000)
    old = rig.client.param("ATT_KP")
    new = 2.25 if abs(old - 2.25) > 1e-6 else 2.5
    row.locator("input").fill(str(new))
    t0 = time.monotonic()
    row.locator("button").click()
    # the round trip is measured and printed here and in benchmarks/gui.py (target 1 s), not asserted on wall
    # time: a loaded CI machine stalls a process for longer than that; the bound only ends a broken round trip
    page.wait_for_function(ECHO_IS % ("ATT_KP", new), timeout=10000)
    rt = time.monotonic() - t0
    page_ms = _text(page, '[data-param="ATT_KP"] .row-msg')
    report(f"gain edit ATT_KP {old:g} -> {new:g}: request to echo shown, on the page's clock: {page_ms}; "
           f"Playwright click to echo {rt * 1000:.0f} ms (target 1 s)")
    assert page_ms.startswith("echoed in")
    assert rig.client.param("ATT_KP") == new              # the vehicle holds it: asked independently
    assert _text(page, '[data-param="ATT_KP"] [data-echo]') == f"{new:g}"
    row.locator("input").fill(str(old))
    row.locator("button").click()
    page.wait_for_function(ECHO_IS % ("ATT_KP", old), timeout=10000)


def test_bad_values_send_nothing_and_say_why(rig, page):
    sent = []

    def note(r):
        if "/api/" in r.url and r.method != "GET":
            sent.append(r.url)
    page.on("request", note)
    row = page.locator('[data-param="ATT_KD"]')
    row.wait_for(timeout=15000)
    before = rig.client.param("ATT_KD")
    row.locator("input").fill("abc")
    row.locator("button").click()
    assert "not a number" in _text(page, "#param-error")
    page.fill('#takeoff-form input[name="alt_ft"]', "5000")
    page.click('[data-action="takeoff"]')
    assert "outside" in _text(page, "#flight-error")
    page.click("#mission-add")
    page.locator("#mission tbody tr .a").last.fill("12abc")
    page.click('[data-action="upload-mission"]')
    assert "not a number" in _text(page, "#mission-error")
    page.locator("#mission tbody tr .a").last.fill("10")
    page.locator("#mission tbody tr .alt").last.fill("-3")
    page.click('[data-action="upload-mission"]')
    assert "outside" in _text(page, "#mission-error")
    page.remove_listener("request", note)
    assert sent == [], sent
    assert rig.client.param("ATT_KD") == before


def test_waypoint_upload_changes_the_vehicles_mission(rig, page):
    page.locator("#mission tbody tr .del").evaluate_all("els => els.forEach(e => e.click())")
    for n_ft, e_ft, hold in ((50, 20, 5), (-30, 40, 0)):
        page.click("#mission-add")
        tr = page.locator("#mission tbody tr").last
        tr.locator(".a").fill(str(n_ft))
        tr.locator(".b").fill(str(e_ft))
        tr.locator(".alt").fill("30")
        tr.locator(".hold").fill(str(hold))
    page.click('[data-action="upload-mission"]')
    page.wait_for_function("document.querySelector('#mission-result').textContent.startsWith('uploaded')",
                           timeout=10000)
    items = rig.client.mission()
    assert len(items) == 2
    home = rig.v.home_or_request()
    for it, (n_ft, e_ft, hold) in zip(items, ((50, 20, 5), (-30, 40, 0))):
        assert it.command == 16 and it.param1 == hold
        n, e, _ = geo.geodetic_to_ned(it.x / 1e7, it.y / 1e7, home.alt_m, home.lat_deg, home.lon_deg, home.alt_m)
        assert abs(n - n_ft * 0.3048) < 0.05 and abs(e - e_ft * 0.3048) < 0.05, (n, e)
        assert abs(it.z - 9.144) < 1e-3
    assert page.locator("#mission tbody tr").count() == 2      # the table shows what was read back


def test_arm_and_disarm_from_the_page(rig, page):
    rig.v.wait_armable(60)
    page.click('[data-action="arm"]')
    page.wait_for_function("document.querySelector('[data-field=armed]').textContent == 'ARMED'", timeout=10000)
    assert rig.client.wait(lambda m: m.get_type() == "HEARTBEAT" and m.base_mode & 128, 3.0) is not None
    page.click('[data-action="disarm"]')
    page.wait_for_function("document.querySelector('[data-field=armed]').textContent == 'disarmed'", timeout=10000)
    assert rig.client.wait(lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & 128, 3.0) is not None


def test_mode_from_the_page(rig, page):
    start = rig.v.mode
    want = "ALTCTL" if start != "ALTCTL" else "POSCTL"
    page.select_option("#mode-select", want)
    page.click('[data-action="mode"]')
    page.wait_for_function(f"document.querySelector('[data-field=mode]').textContent == '{want}'", timeout=10000)
    assert rig.v.mode == want
    page.select_option("#mode-select", start)
    page.click('[data-action="mode"]')
    page.wait_for_function(f"document.querySelector('[data-field=mode]').textContent == '{start}'", timeout=10000)


def test_gyro_and_level_calibration_from_the_page(rig, page):
    page.click('[data-action="calibrate-gyro"]')
    page.wait_for_function("document.querySelector('#cal-state').dataset.state == 'done'", timeout=15000)
    assert "gyro calibrated" in _text(page, "#cal-state")
    assert page.evaluate("document.querySelector('#cal-progress').value") == 1
    page.click('[data-action="calibrate-level"]')
    page.wait_for_function("document.querySelector('#cal-state').textContent.startsWith('level: done')",
                           timeout=15000)


def test_a_foreign_origin_is_refused(rig, page_of):
    """A page from another origin (http://localhost:PORT is not http://127.0.0.1:PORT) can neither arm
    nor open the telemetry WebSocket; the server's own page can."""
    import httpx2 as httpx
    import websockets.sync.client as wsc

    base = rig.base
    evil = page_of(base.replace("127.0.0.1", "localhost"))      # the same server, another origin
    status = evil.evaluate("""async (u) => {
        try { const r = await fetch(u + 'api/command/arm', {method: 'POST', headers: {'Content-Type': 'application/json'},
                                                          body: '{}', mode: 'no-cors'}); return r.type; }
        catch (e) { return 'error ' + e.message; } }""", base)
    assert status in ("opaque", "error Failed to fetch"), status
    opened = evil.evaluate("""(u) => new Promise(res => { const w = new WebSocket(u.replace('http', 'ws') + 'ws');
        w.onopen = () => res('open'); w.onerror = () => res('refused'); setTimeout(() => res('timeout'), 3000); })""",
                           base)
    assert opened == "refused"
    r = httpx.post(base + "api/command/arm", json={}, headers={"Origin": "http://evil.example"})
    assert r.status_code == 403 and "origin" in r.json()["error"]
    r = httpx.post(base + "api/params/ATT_KP", json={"value": 0.1})                     # no Origin at all
    assert r.status_code == 403
    try:
        wsc.connect(base.replace("http", "ws") + "ws", origin="http://evil.example", open_timeout=5).close()
        raise AssertionError("a WebSocket from a foreign origin was accepted")
    except wsc.InvalidStatus as e:
        assert e.response.status_code == 403
    r = httpx.get(base + "api/params", headers={"Host": "evil.example"})                 # DNS rebinding
    assert r.status_code == 400
    rig.v.wait_sim_s(0.5)
    assert rig.client.armed is False
    with wsc.connect(base.replace("http", "ws") + "ws", origin=base.rstrip("/"), open_timeout=5) as ws:
        assert '"type":"hello"' in ws.recv(timeout=5)


def test_two_pages_at_once(rig, page_of):
    a, b = page_of(rig.url), page_of(rig.url)
    t_a, t_b = float(_text(a, "#tsim")), float(_text(b, "#tsim"))
    rig.v.wait_sim_s(1.0)
    assert float(_text(a, "#tsim")) > t_a and float(_text(b, "#tsim")) > t_b
    a.locator('[data-param="HDG_KD"]').wait_for(timeout=15000)
    old = rig.client.param("HDG_KD")
    new = 0.15 if abs(old - 0.15) > 1e-6 else 0.12
    a.locator('[data-param="HDG_KD"] input').fill(str(new))
    a.locator('[data-param="HDG_KD"] button').click()
    b.wait_for_function(ECHO_IS % ("HDG_KD", new), timeout=5000)                        # page B sees page A's edit
    b.locator('[data-param="HDG_KD"] input').fill(str(old))
    b.locator('[data-param="HDG_KD"] button').click()
    a.wait_for_function(ECHO_IS % ("HDG_KD", old), timeout=5000)
    assert abs(rig.client.param("HDG_KD") - old) < 1e-6
    assert a.errors == [] and b.errors == []


def test_link_loss_is_shown_and_recovered(rig, page):
    """Pause the simulator's processes (SIGSTOP, by PID): the page says the link is lost; resume: it is back."""
    procs = rig.v.processes.procs
    pids = [p.pid for p in procs] + [pid for p in procs for pid, _ in descendants(p.pid)]
    for pid in pids:
        os.kill(pid, signal.SIGSTOP)
    try:
        page.wait_for_function("document.querySelector('#link-status').textContent == 'LOST'", timeout=10000)
        assert "reconnecting" in _text(page, "#link-detail")
        shot(page, "page-link-lost.png")
    finally:
        for pid in pids:
            os.kill(pid, signal.SIGCONT)
    page.wait_for_function("document.querySelector('#link-status').textContent == 'ok'", timeout=15000)
    t0 = float(_text(page, "#tsim"))
    rig.v.wait_sim_s(1.0)
    assert float(_text(page, "#tsim")) > t0
