"""summary.md and the figures from a runs.csv (no flights): every metric's distribution, every metric against
every varied value, the worst runs with their replay commands."""
import json

from gcs_tools.campaign import summary, table

PNG = b"\x89PNG\r\n\x1a\n"
VARY = ["sensors", "wind_m_s"]
METRICS = ["hover_p95_m", "alt_min_m", "landed"]


def test_summary_and_figures(tmp_path):
    (tmp_path / "campaign.json").write_text(json.dumps({"mission": "report-flight", "runs": 7, "mode": "inprocess",
                                                        "vary": VARY}))
    t = table.RunsTable(tmp_path / "runs.csv", VARY, METRICS)
    for i in range(6):
        t.append({"run_id": i, "seed": 100 + i, "sensors": ["typical", "report"][i % 2], "wind_m_s": 0.5 * i,
                  "status": "ok", "error": "", "sim_s": 116.0, "wall_s": 8.0, "cpu_s": 7.0,
                  "hover_p95_m": 1.0 + i, "alt_min_m": 9.0 - 0.1 * i, "landed": i != 2,
                  "truth_sha256": f"{i:064x}", "pid": 1})
    t.append({"run_id": 6, "seed": 106, "sensors": "typical", "wind_m_s": 1.0, "status": "error",
              "error": "ZeroDivisionError: x", "sim_s": 3.0, "wall_s": 1.0, "cpu_s": 1.0, "truth_sha256": "", "pid": 1})
    paths = summary.write_summary(tmp_path)
    names = {p.name for p in paths[1:]}
    assert names == {f"dist_{m}.png" for m in METRICS} | {f"{m}_vs_{k}.png" for m in METRICS for k in VARY}
    for p in paths[1:]:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 5_000
    text = (tmp_path / "summary.md").read_text()
    assert "7 of 7 runs recorded" in text and "6 ok" in text and "1 error" in text
    assert "cpu_s" not in text.split("## Figures")[0]                 # not taken for a metric
    worst = text.split("**hover_p95_m**")[1].split("**")[0]
    assert worst.index("run 5:") < worst.index("run 4:")               # highest first, the error row left out
    assert f"`minirotor campaign replay {tmp_path} 5`" in worst and "run 6:" not in worst
    landed = text.split("**landed**")[1].split("##")[0]
    assert landed.count("\n- run ") == 1 and "\n- run 2: landed = false" in landed      # only the one that did not
    assert "hover_p95_m = 6 (sensors=report, wind_m_s=2.5)" in worst
    assert "run 6 error: ZeroDivisionError" in text
