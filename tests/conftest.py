"""The suite's skip policy (issue 9 item 11): under CI=true a skipped test fails the run.

A missing client (MAVProxy, MAVSDK), a module that does not import, a
``skipif`` that holds: locally each is a skip with its reason (``-ra`` lists
them); in CI each becomes a failure with the same reason, so the run cannot
pass by testing less.  Expected failures (xfail) are not skips and are left
as they are.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("autopilot", "plant", "link", "gcs_tools", "benchmarks")


def ci() -> bool:
    """True when the environment says this is a CI run (CI=true / 1 / yes, as CI services set it)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def _fail_skip(report) -> None:
    reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
    report.outcome = "failed"
    report.longrepr = f"skipped under CI=true (a skip fails a CI run): {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if ci() and report.skipped and not hasattr(report, "wasxfail"):
        _fail_skip(report)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    report = outcome.get_result()
    if ci() and report.skipped:
        _fail_skip(report)


# The longest files first.  `make test` runs pytest-xdist with --dist loadfile, which hands out whole files in
# collection order: a long file collected last (tests/missions sorts late) would run alone at the end while the
# other worker idles.  Measured with --durations; the rest keep their order.
LONGEST_FIRST = (
    "missions/test_report_flight.py",
    "missions/test_report_flight_calm.py",
    "campaign/test_campaign_runs.py",
    "clients/test_robustness.py",
    "gui/test_page.py",
    "missions/test_missions.py",
    "missions/test_box_headings.py",
    "clients/test_ardupilot_style.py",
    "gui/test_flight.py",
    "vehicle/test_flight_figures.py",
)


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}

    def key(item):
        path = item.nodeid.split("::", 1)[0]
        return rank.get(path.removeprefix("tests/"), len(rank))
    items.sort(key=key)          # stable: within a rank, collection order


def pytest_sessionstart(session):
    """The project's bytecode, written once for the run when PYTHONDONTWRITEBYTECODE is set.

    Python only stops writing ``.pyc`` files under that variable; it still reads them.  Without them every
    process the tests start (each ``minirotor sitl`` is three) compiles each module it imports from source:
    about 0.1 s of CPU for the autopilot's, a quarter of its start.  ``compileall`` skips what is up to
    date (the ``.pyc`` records its source's mtime and size); the files go to ``__pycache__`` (ignored by git).
    The xdist workers find them written: the controller's session starts first."""
    if not sys.dont_write_bytecode or hasattr(session.config, "workerinput"):
        return
    import compileall
    for pkg in PACKAGES:
        compileall.compile_dir(ROOT / pkg, quiet=2)     # a read-only tree: no .pyc, no noise
