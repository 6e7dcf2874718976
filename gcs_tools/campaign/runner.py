"""One run of a campaign, start to row: a Dask task calls :func:`run_one` and gets the ``runs.csv`` row.

A run starts its own vehicle (``processes``: the real ``minirotor sitl`` pair on
free ports; ``inprocess``: link/inprocess.py), held by the script lockstep from
the first sample, sets the SIM_STATE stream to the plant's truth rate and the
varied parameters at t = 0, flies the mission, and ends held at a defined
simulated time.  Its folder ``runs/NNNN/`` gets ``flight.tlog`` (the ground
station's record), the vehicle's work directory (its own tlog and logs) and,
for a run that did not finish, ``traceback.txt``.

``status``: ``ok``; ``failed`` (the mission did not succeed: a wait ran out, a
command was refused); ``error`` (the autopilot or plant crashed, or the script
raised something that is not a ground-station error).
"""
from __future__ import annotations

import hashlib
import math
import os
import resource
import runpy
import shutil
import time
import traceback
from pathlib import Path

REPORT_METRICS = ("hover_p95_m", "alt_min_m", "alt_max_m", "att_rms_deg", "max_tilt_deg", "landed")


def sitl_argv(seed: int, values: dict, fixed: dict) -> list[str]:
    """The ``minirotor sitl`` options of one run."""
    v = {**fixed, **values}
    argv = ["--seed", str(seed), "--gcs-lockstep"]
    if "sensors" in v:
        argv += ["--sensors", v["sensors"]]
    wind = v.get("wind")
    if any(k in v for k in ("wind_m_s", "wind_from_deg", "gust_m_s")):
        base = [float(x) for x in (wind or "0,0,0").split(",")] + [0.0, 0.0, 0.0]
        parts = [v.get("wind_m_s", base[0]), v.get("wind_from_deg", base[1]), v.get("gust_m_s", base[2])]
        wind = ",".join(repr(float(x)) for x in parts)
    if wind:
        argv += ["--wind", wind]
    if "home" in v:
        argv += ["--home", v["home"]]
    if "rate" in v:
        argv += ["--rate", repr(float(v["rate"]))]
    return argv


def params_of(values: dict, fixed: dict) -> dict[str, float]:
    v = {**fixed, **values}
    return {k[7:]: float(x) for k, x in v.items() if k.startswith("params.")}


def truth_sha256(tlog: Path) -> tuple[str, int]:
    """SHA-256 over the payloads of every SIM_STATE (plant ground truth) in ``tlog``, in order; and their count."""
    from gcs_tools import tlog as tlogs
    h = hashlib.sha256()
    n = 0
    for m in tlogs.messages(tlog, ["SIM_STATE"]):
        h.update(bytes(m.get_payload()))
        n += 1
    return h.hexdigest(), n


def _cpu_s() -> float:
    """CPU seconds of this process (every thread) and of its finished children (a processes-mode pair)."""
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + c.ru_utime + c.ru_stime


def _vehicle(mode: str, argv: list[str], workdir: Path, tlog: Path):
    if mode == "inprocess":
        from link.inprocess import inprocess_sitl
        return inprocess_sitl(argv, workdir, tlog=tlog)
    if mode == "processes":
        from gcs_tools.testing import sitl
        return sitl(speedup=0, extra_args=argv, workdir=workdir, keep_workdir=True, tlog=tlog, start_timeout_s=60.0)
    raise ValueError(f"mode must be inprocess or processes, not {mode!r}")


def _crash_text(v) -> str | None:
    """The simulator's traceback / last output if it is no longer running, else None."""
    sim = getattr(v, "processes", None)
    if sim is None or sim.alive():
        return None
    if getattr(sim, "traceback", None):
        return sim.traceback
    return "the simulator exited:\n" + (sim.log_tail(60) if hasattr(sim, "log_tail") else "")


def run_one(job: dict) -> dict:
    """Fly ``job`` (run_id, seed, values, fixed, mission, script, hover_s, step_s, mode, out); return its row."""
    from gcs_tools.errors import GcsError
    from link.hil import DEFAULT_TRUTH_RATE_HZ
    from link.mavlink import mavlink
    run_dir = Path(job["out"]) / "runs" / f"{job['run_id']:04d}"
    if run_dir.exists():
        shutil.rmtree(run_dir)                     # a retried or resumed run starts clean
    run_dir.mkdir(parents=True)
    (run_dir / "attempt").write_text(str(job.get("attempt", 0)))     # the driver tells a death from a wait
    tlog = run_dir / "flight.tlog"
    row = {"run_id": job["run_id"], "seed": job["seed"], **job["values"], "status": "ok", "error": ""}
    metrics: dict = {}
    phases: dict = {}
    wall0, cpu0 = time.monotonic(), _cpu_s()
    sim_s = math.nan
    tb = None
    try:
        with _vehicle(job["mode"], sitl_argv(job["seed"], job["values"], job["fixed"]), run_dir / "vehicle", tlog) as v:
            try:
                v.lockstep(job["step_s"])
                v.set_message_interval(mavlink.MAVLINK_MSG_ID_SIM_STATE, DEFAULT_TRUTH_RATE_HZ)
                for name, value in params_of(job["values"], job["fixed"]).items():
                    v.param_set(name, value)
                metrics = _fly(v, job, phases)
            except GcsError as e:
                crash = _crash_text(v)
                if crash:
                    row.update(status="error", error=f"simulator crashed: {crash.strip().splitlines()[-1]}")
                    tb = crash
                else:
                    row.update(status="failed", error=str(e).splitlines()[0])
                    tb = traceback.format_exc()
            except Exception as e:
                row.update(status="error", error=f"{type(e).__name__}: {e}".splitlines()[0])
                tb = traceback.format_exc() + ("\n" + (_crash_text(v) or ""))
            sim_s = v.lockstep_time_s
            v.stop_recording()
    except Exception as e:                          # the vehicle never started
        row.update(status="error", error=f"{type(e).__name__}: {e}".splitlines()[0])
        tb = traceback.format_exc()
    if job["mission"] == "report-flight" and tlog.is_file():
        metrics = {**_report_metrics(tlog, phases), **({"landed": metrics.get("landed", False)} if metrics else
                                                      {"landed": False})}
    if tb:
        (run_dir / "traceback.txt").write_text(tb)
    row["sim_s"] = sim_s
    row["wall_s"] = round(time.monotonic() - wall0, 3)
    row["cpu_s"] = round(_cpu_s() - cpu0, 3)
    row.update({(k if k not in row else f"metric_{k}"): x for k, x in metrics.items()})
    row["truth_sha256"], _ = truth_sha256(tlog) if tlog.is_file() else ("", 0)
    row["pid"] = os.getpid()
    return row


def _fly(v, job: dict, phases: dict) -> dict:
    if job["mission"] == "report-flight":
        from gcs_tools.demo import fly_report_flight
        fly_report_flight(v, job["hover_s"], log=lambda *a: None, phases=phases, control_telemetry=False)
        return {"landed": True}
    from link.mavlink import mavlink
    from gcs_tools.mission import MissionItem
    g = runpy.run_path(job["script"], run_name="__main__",
                       init_globals={"vehicle": v, "mavlink": mavlink, "MissionItem": MissionItem,
                                     "run_dir": str(Path(job["out"]) / "runs" / f"{job['run_id']:04d}")})
    out = g.get("metrics", {})
    if not isinstance(out, dict):
        raise TypeError(f"the script's `metrics` must be a dict, not {type(out).__name__}")
    return {str(k): (float(x) if not isinstance(x, (bool, str)) else x) for k, x in out.items()}


def _report_metrics(tlog: Path, phases: dict) -> dict:
    """report-flight's metrics from the ground station's record: truth over the hover window."""
    import numpy as np
    from gcs_tools import plots
    from gcs_tools.demo import ALT_FT, target_from_home
    from gcs_tools.mission import Home
    from link.units import FT_M
    nan = math.nan
    out = {"hover_p95_m": nan, "alt_min_m": nan, "alt_max_m": nan, "att_rms_deg": nan, "max_tilt_deg": nan}
    try:
        flight = plots.read_tlog(tlog)
    except Exception:
        return out
    window = tuple(phases["hover_window_s"]) if phases.get("hover_window_s") else None
    if window is None or flight.home is None:
        return out
    target = Home(*phases["target"], phases["home"][2]) if "target" in phases else target_from_home(flight.home)
    s = plots.summarize(flight, target=target, window=window, alt_desired_m=ALT_FT * FT_M)
    out["hover_p95_m"] = s.get("horizontal_error_p95_m", nan)
    out["alt_min_m"] = s.get("altitude_min_ft", nan) * FT_M
    out["alt_max_m"] = s.get("altitude_max_ft", nan) * FT_M
    out["att_rms_deg"] = s.get("attitude_rms_error_max_deg", nan)
    if len(flight.truth):
        roll, pitch = flight.truth.v[:, 0], flight.truth.v[:, 1]
        out["max_tilt_deg"] = float(np.degrees(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1, 1))).max())
    return out
