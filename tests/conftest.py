"""The suite's skip policy (issue 9 item 11): under CI=true a skipped test fails the run.

A missing client (MAVProxy, MAVSDK), a module that does not import, a
``skipif`` that holds: locally each is a skip with its reason (``-ra`` lists
them); in CI each becomes a failure with the same reason, so the run cannot
pass by testing less.  Expected failures (xfail) are not skips and are left
as they are.
"""
from __future__ import annotations

import os

import pytest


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
