"""SPEC.toml checking: a bad spec is refused before any flight, with the key named."""
import pytest

from gcs_tools.campaign import spec as S
from gcs_tools.campaign.cli import main

GOOD = """
[campaign]
mission = "report-flight"
runs = 6
seed = 2008
[vary]
sensors = ["typical", "report"]
wind_m_s = {uniform = [0.0, 6.0]}
"params.POS_KP" = [0.10, 0.14, 0.18]
"""


@pytest.mark.parametrize("text, key", [
    (GOOD.replace("seed = 2008", "seed = 2008\nspeed = 3"), "campaign.speed"),
    (GOOD + "windy = [1.0]\n", "vary.windy"),
    (GOOD + '"params.NO_SUCH" = [1.0]\n', "NO_SUCH"),
    (GOOD.replace("[0.0, 6.0]", "[6.0, 6.0]"), "vary.wind_m_s.uniform"),
    (GOOD + "wind_from_deg = []\n", "vary.wind_from_deg"),
    (GOOD.replace("runs = 6", 'runs = "6"'), "campaign.runs"),
    (GOOD.replace('"report"]', '"noisy"]'), "vary.sensors[1]"),
    (GOOD.replace("0.18]", "7.5]"), "vary.params.POS_KP[2]"),
    (GOOD + "speedup = [5]\n", "vary.speedup"),
    (GOOD.replace('mission = "report-flight"', 'mission = "loop"'), "campaign.mission"),
    (GOOD + '[extra]\nx = 1\n', "[extra]"),
])
def test_bad_spec_names_the_key(text, key):
    with pytest.raises(S.SpecError, match=key.replace("[", r"\[").replace(".", r"\.")):
        S.parse(text)


def test_cli_refuses_a_bad_spec_before_any_flight(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text(GOOD.replace("[0.0, 6.0]", "[3.0, 1.0]"))
    out = tmp_path / "out"
    assert main(["run", str(spec), "--out", str(out)]) == 2
    assert "vary.wind_m_s.uniform: empty range" in capsys.readouterr().err
    assert not out.exists()                       # nothing started, nothing written


def test_draws_are_per_run_and_reproducible():
    a = S.parse(GOOD).draw()
    b = S.parse(GOOD.replace("runs = 6", "runs = 9")).draw()
    assert a == b[:6]                             # run i's seed and values do not depend on the run count
    assert len({r.seed for r in b}) == 9
    assert [r.values["sensors"] for r in a] == ["typical", "report"] * 3     # a list cycles
    assert [r.values["params.POS_KP"] for r in a] == [0.10, 0.14, 0.18] * 2
    w = [r.values["wind_m_s"] for r in b]
    assert all(0.0 <= x <= 6.0 for x in w) and len(set(w)) == 9            # a table is a distribution
    c = S.parse(GOOD.replace("seed = 2008", "seed = 2009")).draw()
    assert [r.seed for r in c] != [r.seed for r in a]


def test_runner_options_from_values():
    from gcs_tools.campaign.runner import params_of, sitl_argv
    argv = sitl_argv(7, {"wind_m_s": 2.5, "sensors": "report", "params.POS_KP": 0.1}, {"wind_from_deg": 90.0})
    assert argv[:3] == ["--seed", "7", "--gcs-lockstep"]
    assert argv[argv.index("--wind") + 1] == "2.5,90.0,0.0"
    assert argv[argv.index("--sensors") + 1] == "report"
    assert params_of({"params.POS_KP": 0.1, "sensors": "x"}, {}) == {"POS_KP": 0.1}
