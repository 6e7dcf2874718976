"""The browser ground station's speed, with the SITL at 1x: on the ground, in a hover, in a mission.

Real processes (``minirotor sitl`` at 1x, ``minirotor gui``), headless system
Chromium driven by Playwright.  Printed: time to interactive (navigation to
the first frame drawn, median of 3 loads), telemetry to screen (the wall time
an ATTITUDE reached an independent pymavlink client against the wall time the
page showed the same message: median, 95 %, max), plot frames per second (and
frames received), the render cost (CPU milliseconds of Chromium's renderer and
GPU processes per plot frame, less sensitive to the machine's load than
frames/s, and the page's own JavaScript time per render), the gain-edit round
trip (the click to the vehicle's echo shown in the row, median of 5), and the
load average.  Targets (issue 13): interactive within 2 s, telemetry to screen
within 200 ms, plots at 20 frames/s or more, a gain edit round trip within
1 s.  Screenshots in the hover and in the mission go to ``--out`` (default
out/gui-bench); ``--docs`` also writes small copies to docs/img/.

    python benchmarks/gui.py [--out DIR] [--docs] [--window-s 8]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, ".")
from gcs_tools.gui.testing import CHROMIUM_ARGS, gui_process  # noqa: E402
from gcs_tools.testing import descendants, free_udp_port, sitl  # noqa: E402
from link.mavlink import mavlink  # noqa: E402
from tests.gui.mavclient import MavClient  # noqa: E402

CHROMIUM = os.environ.get("MINIROTOR_CHROMIUM", "/usr/bin/chromium")


def chromium_cpu_s() -> float:
    """CPU seconds (user + system) of this process's Chromium renderers and GPU process, from /proc (Linux)."""
    total = 0.0
    for pid, _ in descendants(os.getpid()):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read()
            with open(f"/proc/{pid}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        if b"--type=renderer" in cmd or b"--type=gpu-process" in cmd:
            fields = stat[stat.rindex(")") + 2:].split()
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


PAGE_COUNTERS = "({p: __gui.plot_frames, f: __gui.frames_rx, r: __gui.renders, ms: __gui.render_ms, shown: __gui.shown})"


def measure(page, client, v, window_s: float) -> dict:
    m0 = page.evaluate(PAGE_COUNTERS)
    c0, w0 = chromium_cpu_s(), time.monotonic()
    v.wait_sim_s(window_s)
    m1 = page.evaluate(PAGE_COUNTERS)
    c1, wall = chromium_cpu_s(), time.monotonic() - w0
    lat = sorted(shown - client.attitude_wall[t] * 1000.0 for t, shown in m1["shown"][len(m0["shown"]):]
                 if t in client.attitude_wall)
    plots = max(m1["p"] - m0["p"], 1)
    out = {"fps": (m1["p"] - m0["p"]) / wall, "rx": (m1["f"] - m0["f"]) / wall, "n": len(lat),
           "cpu_ms": 1000.0 * (c1 - c0) / plots, "js_ms": (m1["ms"] - m0["ms"]) / max(m1["r"] - m0["r"], 1),
           "load": os.getloadavg()[0]}
    if lat:
        out.update(median=statistics.median(lat), p95=lat[int(0.95 * (len(lat) - 1))], max=lat[-1])
    return out


ECHO_IS = "Math.abs(document.querySelector('[data-param=%s] [data-echo]').textContent - %r) < 1e-6"


def gain_round_trip_ms(page, name: str = "ATT_KP", n: int = 5) -> list[float]:
    """Click-to-echo times of ``n`` edits of one gain, alternating two values; the old value is put back."""
    row = page.locator(f'[data-param="{name}"]')
    row.wait_for(timeout=15000)
    old = float(row.locator("[data-echo]").inner_text())
    out = []
    for k in range(n + 1):
        value = old if k == n else round(old * (1.1 if k % 2 == 0 else 0.9), 4)
        row.locator("input").fill(repr(value))
        t0 = time.monotonic()
        row.locator("button").click()
        page.wait_for_function(ECHO_IS % (name, value), timeout=10000)
        if k < n:
            out.append((time.monotonic() - t0) * 1000)
    return out


def line(what: str, m: dict) -> str:
    lat = (f"telemetry to screen median {m['median']:4.0f} ms, 95 % {m['p95']:4.0f} ms, max {m['max']:4.0f} ms "
           f"({m['n']} msgs)") if m["n"] else "telemetry to screen: no ATTITUDE matched"
    return (f"{what:<9} {lat}; plots {m['fps']:4.1f} frames/s (frames received {m['rx']:4.1f}/s), render cost "
            f"{m['cpu_ms']:4.1f} ms CPU per plot frame (JS {m['js_ms']:3.1f} ms); load {m['load']:.1f}")


def small_png(src: Path, dst: Path) -> None:
    from PIL import Image
    im = Image.open(src).convert("RGB")
    im = im.resize((im.width * 3 // 4, im.height * 3 // 4), Image.LANCZOS)
    im.quantize(colors=256).save(dst, optimize=True)
    print(f"wrote {dst} ({dst.stat().st_size // 1024} KiB)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/gui-bench")
    ap.add_argument("--docs", action="store_true", help="also write small PNGs to docs/img/")
    ap.add_argument("--window-s", type=float, default=8.0, help="simulated seconds per measurement")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    gui_port, client_port = free_udp_port(), free_udp_port()
    client = MavClient(client_port)
    try:
        with sitl(speedup=1.0, seed=3, extra_args=["--gcs", f"udpout:127.0.0.1:{gui_port}", "--gcs",
                                                   f"udpout:127.0.0.1:{client_port}"]) as v, \
                gui_process(f"udpin:127.0.0.1:{gui_port}") as url, sync_playwright() as pw:
            client.wait_connected()
            client.stream(mavlink.MAVLINK_MSG_ID_ATTITUDE, 120.0)     # every tick, so every shown one matches
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_ARGS))
            page = browser.new_page(viewport={"width": 1400, "height": 1000}, bypass_csp=True)   # string waits
            v.wait_sim_s(2.0)
            ready = []
            for _ in range(3):
                t0 = time.monotonic()
                page.goto(url)
                page.wait_for_selector('body[data-ready="1"]', timeout=30000)
                ready.append((time.monotonic() - t0) * 1000)
            print(f"time to interactive: median {statistics.median(ready):.0f} ms of {len(ready)} loads "
                  f"({', '.join(f'{r:.0f}' for r in ready)}); load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
            rt = gain_round_trip_ms(page)
            print(f"gain edit round trip (click -> echo shown): median {statistics.median(rt):.0f} ms, max "
                  f"{max(rt):.0f} ms of {len(rt)} edits (target 1 s); load {os.getloadavg()[0]:.1f}")
            v.wait_armable(60)
            print(line("ground", measure(page, client, v, args.window_s)))
            page.click('[data-action="arm"]')
            v.wait_until(lambda v: v.armed, 10)
            page.fill('#takeoff-form input[name="alt_ft"]', "30")
            page.click('[data-action="takeoff"]')
            v.wait_altitude(9.144, tol_m=0.6, timeout_sim_s=90)
            v.wait_sim_s(10.0)
            print(line("hover", measure(page, client, v, args.window_s)))
            page.evaluate("window.scrollTo(0, 0)")              # the gain edit scrolled to its row
            page.screenshot(path=str(out / "gui-hover.png"))
            page.locator("#mission tbody tr .del").evaluate_all("els => els.forEach(e => e.click())")
            for n_ft, e_ft in ((40, 0), (40, 40), (0, 40)):
                page.click("#mission-add")
                tr = page.locator("#mission tbody tr").last
                for sel, val in ((".a", n_ft), (".b", e_ft), (".alt", 30), (".hold", 3)):
                    tr.locator(sel).fill(str(val))
            page.click('[data-action="upload-mission"]')
            page.wait_for_function("document.querySelector('#mission-result').textContent.startsWith('uploaded')",
                                   timeout=15000)
            page.click('[data-action="mission-start"]')
            v.wait_item_reached(0, timeout_sim_s=60)
            print(line("mission", measure(page, client, v, args.window_s)))
            page.screenshot(path=str(out / "gui-mission.png"), full_page=True)
            print(f"screenshots: {out / 'gui-hover.png'}, {out / 'gui-mission.png'}")
            if args.docs:
                Path("docs/img").mkdir(parents=True, exist_ok=True)
                small_png(out / "gui-hover.png", Path("docs/img/gui-hover.png"))
                small_png(out / "gui-mission.png", Path("docs/img/gui-mission.png"))
            page.click('[data-action="land"]')
            browser.close()
    finally:
        client.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
