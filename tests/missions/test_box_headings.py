"""Issue 10, item 5: with the realistic uncalibrated hard iron (the `typical` compass, 28 % of the field) the
box mission of ``make sitl`` completes from every home heading and nothing limit-cycles.

Real processes, paced by the script (every message seen, whatever the machine's load):
``benchmarks/box_headings.py`` flies each heading; heading k of the eight takes seed k + 1 (a fixed list of
consecutive seeds).  The heading error of an uncalibrated hard iron depends on the heading (-25..+32 deg
around the circle); with the compass check off (EST_MAG_CHECK 0, the report's tilt/compass as the compass
reads) five of these headings limit-cycle (docs/estimators.md).  The bounds are the benchmark's: a limit
cycle shows as a hover tilt above 20 deg and metres of wander, a steady hover stays near 7 deg and 1-2 m.
"""
import pytest

from benchmarks.box_headings import CYCLING_TILT_DEG, HEADINGS_DEG, fly
from .conftest import LOCKSTEP_S

HOVER_P95_MAX_M = 3.0          # the hover after the mission, 95 % true distance from the last corner
HEADING_ERR_MAX_DEG = 10.0     # the position loop's own tolerance of a steady heading error (docs/control.md)


@pytest.mark.parametrize("k", range(len(HEADINGS_DEG)), ids=[f"hdg{h}" for h in HEADINGS_DEG])
def test_box_mission_with_the_uncalibrated_compass_completes_without_a_limit_cycle(k):
    f = fly(HEADINGS_DEG[k], seed=k + 1, wind=None, params={}, lockstep_s=LOCKSTEP_S)
    assert f["result"] == "ok", f
    assert f["estimator"] == "MEKF (compass check)", f          # the check at arming found the hard iron
    assert f["hover_tilt_max"] < CYCLING_TILT_DEG, f
    assert f["hover_p95_m"] < HOVER_P95_MAX_M, f
    assert abs(f["hover_heading_err"]) < HEADING_ERR_MAX_DEG, f
