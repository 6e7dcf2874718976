"""The parameter table: names, ranges, checks, the generated documentation."""
import math
import pathlib
import subprocess
import sys

import pytest

from autopilot import params as P

REQUIRED = ["EST_TYPE", "EST_ALPHA", "EST_W_GRAV", "EST_W_MAG", "EST_W_PSEUDO", "EST_GYRO_TAU",
            "POS_MAG_MAX", "POS_DEADBAND", "POS_INT_SCALE", "POS_V_MAX", "POS_FORGET", "POS_INT_MAX",
            "POS_KP", "POS_KD", "POS_KI", "ROLL_TRIM", "ATT_KP", "ATT_KD", "ALT_KP", "ALT_KI", "ALT_KD",
            "ALT_ERR_MAX", "ALT_INT_MAX", "HDG_KP", "HDG_KI", "HDG_KD", "HDG_ERR_MAX", "TAIL_MAX",
            "TAIL_SWITCH", "THR_GOV", "THR_SPOOL_S", "MIS_TAKEOFF_ALT", "LAND_SPEED", "RTL_ALT", "NAV_ACC_RAD",
            "FS_PLANT_TO", "FS_GPS_TO", "FS_GCS_TO", "FS_GCS_HOVER", "TLM_NVF_SEL",
            *[f"SERVO{c}_{k}" for c in (1, 2, 4, 6) for k in ("TRIM", "MIN", "MAX", "REV")]]


def test_names_unique_short_and_upper():
    names = [p.name for p in P.PARAMS]
    assert len(names) == len(set(names))
    for n in names:
        assert 0 < len(n) <= 16 and n == n.upper() and n.replace("_", "").isalnum(), n


def test_required_present():
    missing = [n for n in REQUIRED if n not in P.BY_NAME]
    assert not missing


def test_defaults_in_range_and_pass_check():
    for p in P.PARAMS:
        assert p.min <= p.default <= p.max, p.name
        assert p.check(p.default) is None, p.name
        if p.integer:
            assert p.default == int(p.default), p.name


def test_report_values_converted():
    assert P.BY_NAME["MIS_TAKEOFF_ALT"].default == pytest.approx(9.144)
    assert P.BY_NAME["POS_MAG_MAX"].default == pytest.approx(38.1)
    assert P.BY_NAME["POS_V_MAX"].default == pytest.approx(8.2296)
    assert P.BY_NAME["ALT_ERR_MAX"].default == pytest.approx(9.144)
    # retuned for the plant (the report's 0.125 cannot hold the heading in 3 m/s wind); the report's
    # value stays in the table and in autopilot.control.heading.TAIL_MAX / TAIL_SWITCH
    assert P.BY_NAME["TAIL_MAX"].report == "0.125"
    assert P.BY_NAME["TAIL_SWITCH"].default == pytest.approx(1.75 * P.BY_NAME["TAIL_MAX"].default)
    from autopilot.control import heading
    assert heading.TAIL_MAX == 0.125 and heading.TAIL_SWITCH == pytest.approx(0.21875)
    assert P.BY_NAME["EST_TYPE"].default == P.GYRO_TILT_COMPASS == 5
    assert P.EST_TYPES[P.MEKF] == "MEKF" and len(P.EST_TYPES) == 7


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_check_rejects_non_finite(bad):
    assert "finite" in P.BY_NAME["ALT_KP"].check(bad)


def test_check_rejects_out_of_range_and_non_integer_enum():
    assert "outside" in P.BY_NAME["EST_TYPE"].check(7)
    assert "outside" in P.BY_NAME["ALT_KP"].check(-0.1)
    assert "integer" in P.BY_NAME["EST_TYPE"].check(2.5)
    assert P.BY_NAME["EST_TYPE"].check(3.0) is None
    assert "no such" in P.check("NOT_A_PARAM", 1.0)
    assert P.check("HDG_KP", 0.3) is None


def test_paramdef_refuses_bad_definitions():
    with pytest.raises(ValueError):
        P.ParamDef("A_NAME_THAT_IS_TOO_LONG", 0, 0, 1, "", "")
    with pytest.raises(ValueError):
        P.ParamDef("X", 2, 0, 1, "", "")


def test_markdown_table_generated_and_docs_current():
    md = P.markdown_table()
    lines = md.strip().splitlines()
    assert len(lines) == 2 + len(P.PARAMS)
    assert "| 0 | `EST_TYPE` |" in md
    out = subprocess.run([sys.executable, "-m", "autopilot.params"], capture_output=True, text=True,
                         check=True).stdout
    assert out == md
    doc = pathlib.Path(__file__).resolve().parents[1] / "docs" / "parameters.md"
    assert md in doc.read_text(), "docs/parameters.md is stale: regenerate with python -m autopilot.params"
