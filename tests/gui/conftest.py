"""Browser tests of ``minirotor gui``: Playwright drives the system Chromium against real processes.

One real ``minirotor sitl`` (lockstep at 1x: the page's speed is measured
against real time) with three ground links: the harness's gcs_tools Vehicle,
the GUI (a real ``minirotor gui`` process), and an independent raw-pymavlink
client (:mod:`tests.gui.mavclient`) that checks what the page did.

Chromium: ``/usr/bin/chromium`` (Debian's package; ``make test`` installs it
when missing) or ``$MINIROTOR_CHROMIUM``.  Without it, or without Playwright,
the browser tests skip, except under ``CI=true``, where they fail.
Screenshots go to ``out/gui-tests/``; the figures measured here are printed
in the terminal summary.
"""
from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest

from gcs_tools.gui.testing import CHROMIUM_ARGS, gui_process
from gcs_tools.testing import free_udp_port, sitl

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "out" / "gui-tests"
REPORT: list[str] = []          # lines for the terminal summary


def report(line: str) -> None:
    REPORT.append(line)
    print(line)


def pytest_terminal_summary(terminalreporter):
    if REPORT:
        terminalreporter.section("minirotor gui: measured in the browser")
        for line in REPORT:
            terminalreporter.write_line(line)


def _need(what: str):
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{what} (CI=true: the browser tests never skip; `make test` installs Chromium)")
    pytest.skip(what)


@pytest.fixture(scope="session")
def chromium_path() -> str:
    path = os.environ.get("MINIROTOR_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not os.path.exists(path):
        _need(f"no Chromium at {path} (apt-get install chromium)")
    return path


@pytest.fixture(scope="module")
def browser(chromium_path):
    """One Chromium per test module: Playwright's sync API keeps an event loop running in this thread while
    it lives, which would break a later test's asyncio.run() on the same pytest worker (tests/clients)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _need("playwright is not installed (pip install -e '.[test]')")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=chromium_path, headless=True,
                               args=list(CHROMIUM_ARGS))
        yield b
        b.close()


class Rig:
    """The vehicle (harness link), the GUI process and its URL, the independent client."""

    def __init__(self, v, url, client):
        self.v, self.url, self.client = v, url, client
        self.base = url.split("?")[0]


@pytest.fixture(scope="module")
def rig(browser):
    from .mavclient import MavClient

    gui_port, client_port = free_udp_port(), free_udp_port()
    client = MavClient(client_port)
    try:
        with sitl(speedup=1.0, seed=3, extra_args=["--gcs", f"udpout:127.0.0.1:{gui_port}",
                                                   "--gcs", f"udpout:127.0.0.1:{client_port}"]) as v:
            with gui_process(f"udpin:127.0.0.1:{gui_port}") as url:
                client.wait_connected()
                yield Rig(v, url, client)
    finally:
        client.close()


def open_page(browser, url: str, viewport=(1400, 1000), enforce_csp: bool = False):
    """A page in a fresh browser context that collects its console errors; ``ready_s`` = navigation to usable."""
    # bypass_csp: Playwright's wait_for_function evaluates strings, which the page's CSP (no eval) forbids
    ctx = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]},
                              bypass_csp=not enforce_csp)
    page = ctx.new_page()
    page.errors = []
    page.on("console", lambda m: page.errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    t0 = time.monotonic()
    page.goto(url)
    page.wait_for_selector('body[data-ready="1"]', timeout=15000)
    page.ready_s = time.monotonic() - t0
    return ctx, page


@pytest.fixture(scope="module")
def page(rig, browser):
    """One page for the module's tests that need only one (each test opening its own costs seconds)."""
    ctx, page = open_page(browser, rig.url)
    yield page
    ctx.close()


@pytest.fixture
def page_of(browser):
    """Open more pages; every one is closed afterwards."""
    contexts = []

    def opener(url: str, viewport=(1400, 1000)):
        ctx, page = open_page(browser, url, viewport)
        contexts.append(ctx)
        return page

    yield opener
    for ctx in contexts:
        ctx.close()


def shot(page, name: str) -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / name
    page.screenshot(path=str(path), full_page=True)
    report(f"screenshot: {path}")
    return path
