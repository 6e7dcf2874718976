"""Campaigns on a real LocalCluster: 4 runs on 2 workers; the same rows on 1 worker in the other mode; replay;
a worker killed mid-run; a crashing autopilot.  The mission is short, the world is the real one."""
import csv
from pathlib import Path
from urllib.parse import urlsplit

import pytest

from gcs_tools.campaign import driver, runner, table

HERE = Path(__file__).parent
SPEC = """
[campaign]
script = "{script}"
runs = {runs}
seed = 2008
[vary]
sensors = ["typical", "report"]
wind_m_s = {{uniform = [0.0, 5.0]}}
"params.POS_KP" = [0.10, 0.18]
"""


def _spec(tmp, script="short_flight.py", runs=4) -> Path:
    p = tmp / "spec.toml"
    p.write_text(SPEC.format(script=HERE / script, runs=runs))
    return p


def _rows(out: Path) -> dict:
    with open(out / "runs.csv", newline="") as f:
        return {int(r["run_id"]): {k: v for k, v in r.items() if k not in table.NOT_COMPARED} for r in csv.DictReader(f)}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("campaign")
    spec = _spec(tmp)
    out = tmp / "two-workers"
    lines = []
    assert driver.run(spec, out, workers=2, mode="inprocess", progress=False, log=lines.append) == 0
    return spec, out, lines


def test_four_runs_on_two_workers(campaign):
    spec, out, _ = campaign
    rows = _rows(out)
    assert sorted(rows) == [0, 1, 2, 3]
    assert all(r["status"] == "ok" for r in rows.values()), rows
    assert len({r["truth_sha256"] for r in rows.values()}) == 4          # four different flights
    with open(out / "runs.csv", newline="") as f:
        raw = list(csv.DictReader(f))
    assert len({r["pid"] for r in raw}) == 2                              # flown by both workers
    assert all(0.0 < float(r["cpu_s"]) for r in raw)                      # the run's own CPU seconds
    for r in rows.values():
        assert float(r["alt_true_m"]) > 0 and float(r["t_end_s"]) > 2.0
        assert (out / "runs" / f"{int(r['run_id']):04d}" / "flight.tlog").stat().st_size > 10_000
    text = (out / "summary.md").read_text()
    assert "4 ok" in text and "minirotor campaign replay" in text
    assert (out / "figures" / "dist_alt_true_m.png").is_file()
    assert (out / "figures" / "alt_true_m_vs_params_POS_KP.png").is_file()


def test_the_dashboard_address_is_printed_and_on_loopback(campaign):
    lines = [x for x in campaign[2] if x.startswith("campaign: dashboard ")]
    assert len(lines) == 1, campaign[2]
    url = urlsplit(lines[0].split()[-1])
    assert (url.scheme, url.hostname) == ("http", "127.0.0.1") and url.port, lines[0]


def test_same_rows_on_one_worker_in_processes_mode(campaign, tmp_path):
    spec, out, _ = campaign
    other = tmp_path / "one-worker"
    assert driver.run(spec, other, workers=1, mode="processes", progress=False, log=lambda *a: None) == 0
    assert _rows(other) == _rows(out)


def test_replay_equals_the_row(campaign, capsys):
    spec, out, _ = campaign
    assert driver.replay(out, 2) == 0
    assert "identical" in capsys.readouterr().out
    rows = list(csv.DictReader(open(out / "runs.csv", newline="")))
    header = list(rows[0])
    bad = [dict(r, alt_est_m="1.0") if r["run_id"] == "1" else r for r in rows]   # a table that lies
    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, header)
        w.writeheader()
        w.writerows(bad)
    assert driver.replay(out, 1, mode="inprocess") == 1


def test_resume_skips_finished_rows(tmp_path):
    spec = _spec(tmp_path, runs=3)
    out = tmp_path / "c"
    out.mkdir()
    _, todo = driver.prepare(spec, out, "inprocess", resume=False)
    assert [j["run_id"] for j in todo] == [0, 1, 2]
    t = table.RunsTable(out / "runs.csv", ["sensors", "wind_m_s", "params.POS_KP"])
    t.append({**driver.error_row(todo[1], "x"), "alt_est_m": 1.0})
    _, todo = driver.prepare(spec, out, "inprocess", resume=True)
    assert [j["run_id"] for j in todo] == [0, 2]
    with pytest.raises(driver.CampaignError, match="--resume"):
        driver.prepare(spec, out, "inprocess", resume=False)


@pytest.mark.timeout(900)          # three worker restarts: seconds on a quiet machine, minutes on a crowded one
def test_worker_killed_mid_run_is_retried_once_then_an_error(tmp_path):
    spec = _spec(tmp_path, script="kill_worker.py", runs=2)
    out = tmp_path / "killed"
    assert driver.run(spec, out, workers=2, mode="inprocess", progress=False, log=lambda *a: None) == 0
    rows = _rows(out)
    assert rows[0]["status"] == "ok" and float(rows[0]["t_s"]) == pytest.approx(2.0, abs=0.01)   # the retry flew
    assert rows[1]["status"] == "error" and "died 2 times" in rows[1]["error"]
    assert (out / "killed-0000").exists() and (out / "killed-0001").exists()


def test_a_crashing_autopilot_is_an_error_row_with_its_traceback(tmp_path, monkeypatch):
    from autopilot.vehicle import Vehicle
    real = Vehicle.on_sensor

    def crash(self, s, timer=None):
        if s.t_us > 3_000_000:
            raise ZeroDivisionError("injected autopilot bug")
        return real(self, s, timer)
    monkeypatch.setattr(Vehicle, "on_sensor", crash)
    job = {"run_id": 0, "seed": 1, "values": {}, "fixed": {}, "mission": None,
           "script": str(HERE / "short_flight.py"), "hover_s": 60.0, "step_s": 0.1, "mode": "inprocess",
           "out": str(tmp_path)}
    row = runner.run_one(job)
    assert row["status"] == "error" and "ZeroDivisionError" in row["error"]
    assert "injected autopilot bug" in (tmp_path / "runs" / "0000" / "traceback.txt").read_text()
    assert 2.9 < row["sim_s"] < 3.1
