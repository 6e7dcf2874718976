"""A flight flown from the page (lockstep as fast as the machine allows): arm, take off, calibrate the
magnetometer in the hover (the helicopter spins itself), upload a mission in flight, start it, and see
the current item on the page."""
from __future__ import annotations

from gcs_tools.gui.testing import gui_process
from gcs_tools.testing import free_udp_port, sitl

from .conftest import report, shot

ALT_M = 9.144       # 30 ft, the report's hover height


def _text(page, sel):
    return page.locator(sel).first.inner_text().strip()


def _wait_text(page, sel, needle, v, timeout_ms=15000):
    try:
        page.wait_for_function("([sel, needle]) => document.querySelector(sel).textContent.includes(needle)",
                               arg=[sel, needle], timeout=timeout_ms)
    except Exception:
        raise AssertionError(f"{sel} never said {needle!r} in {timeout_ms} ms: {_text(page, sel)!r}; "
                             f"the vehicle: {v.mode}, {v.landed_state}") from None


def test_a_flight_from_the_page(browser, page_of):
    port = free_udp_port()
    with sitl(speedup=0, seed=5, extra_args=["--gcs", f"udpout:127.0.0.1:{port}"]) as v, \
            gui_process(f"udpin:127.0.0.1:{port}") as url:
        page = page_of(url)
        v.wait_armable(60)
        page.click('[data-action="arm"]')
        page.wait_for_function("document.querySelector('[data-field=armed]').textContent == 'ARMED'", timeout=15000)
        page.fill('#takeoff-form input[name="alt_ft"]', "30")
        page.click('[data-action="takeoff"]')
        try:
            v.wait_altitude(ALT_M, tol_m=1.0, timeout_sim_s=90)
        except Exception as e:
            raise AssertionError(f"{e}; the vehicle said: {[s.text for s in v.statustexts]}") from None
        # the guidance knows it is hovering. The page draws 30 frames a wall second while the simulator runs
        # as fast as it can, so its state comes some frames after the vehicle's: wait for it, bounded.
        _wait_text(page, "#cal-guide", "spins 400", v)
        page.click('[data-action="calibrate-mag"]')
        page.wait_for_function("['done', 'failed'].includes(document.querySelector('#cal-state').dataset.state)",
                               timeout=120000)
        state = _text(page, "#cal-state")
        assert state.startswith("mag: done"), state
        assert "mag calibration done" in state
        assert page.evaluate("document.querySelector('#cal-progress').value") > 0.9    # the heading did turn

        page.click("#mission-add")                     # in flight: 40 ft north of home, 30 ft, hold 3 s; then land
        tr = page.locator("#mission tbody tr").last
        tr.locator(".a").fill("40")
        tr.locator(".b").fill("0")
        tr.locator(".alt").fill("30")
        tr.locator(".hold").fill("3")
        page.click("#mission-add")
        page.locator("#mission tbody tr .kind").last.select_option("land")
        page.locator("#mission tbody tr .a").last.fill("")
        page.locator("#mission tbody tr .b").last.fill("")
        page.click('[data-action="upload-mission"]')
        page.wait_for_function("document.querySelector('#mission-result').textContent.startsWith('uploaded')",
                               timeout=15000)
        items = v.mission_download()
        assert [it.command for it in items] == [16, 21]
        assert v.armed                                 # uploaded while flying
        page.click('[data-action="mission-start"]')
        v.wait_item_reached(0, timeout_sim_s=90)
        page.wait_for_function("document.querySelector('#mission-current').textContent.startsWith('current item 1')",
                               timeout=15000)
        assert page.locator("#mission tbody tr.current").get_attribute("data-seq") == "1"
        shot(page, "page-in-mission.png")
        report(f"flight from the page: mag calibration '{state}'")
        assert page.errors == [], page.errors
