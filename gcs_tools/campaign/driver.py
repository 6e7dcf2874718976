"""The Dask side: one task per run on a LocalCluster or any scheduler, rows streamed into runs.csv.

With no scheduler address an embedded ``dask.distributed.LocalCluster`` of
``workers`` processes (one thread each) runs the tasks; with an address, the
same code runs on that cluster.  Results are taken with ``as_completed`` and
appended to ``runs.csv`` as they finish, so Ctrl-C loses no finished run and
``--resume`` skips them.  A task whose worker dies is retried once by the
driver once and then recorded as ``error``: the scheduler is told to give up at
the first death (``allowed_failures = 0``), and the driver resubmits, counting
only deaths of an attempt that had started (``runs/NNNN/attempt``), so a task
that merely waited on a dying worker is not blamed.
"""
from __future__ import annotations

import importlib.util
import json
import logging
import os
import shutil
import signal
import sys
import threading
import time
import uuid
from collections import Counter
from pathlib import Path

from . import spec as spec_mod
from . import table
from .runner import REPORT_METRICS, run_one

RESOURCE = "flight"           # one flight per worker at a time: nothing waits behind a run on its worker
ALLOWED_FAILURES = 0          # the scheduler's; the driver retries a killed run once itself
RETRIES_AFTER_DEATH = 1
MAX_ATTEMPTS = 6              # deaths of tasks that had not started yet do not count, up to this bound
# A LocalCluster shares the cores with the flights: its event loops check themselves every 200 ms, not 20,
# and its workers do not sample their own stacks every 10 ms for the dashboard's Profile page.  Measured
# idle: the driver's scheduler 4.5 -> 2.6 % of a core, each worker 3.5 -> 1 %.
LOCAL_CLUSTER_QUIET = {"distributed.admin.tick.interval": "200ms", "distributed.worker.profile.enabled": False}


class CampaignError(RuntimeError):
    """A campaign that cannot start or continue (the message says why)."""


def jobs(spec: spec_mod.Spec, out: Path, mode: str) -> list[dict]:
    return [{"run_id": r.run_id, "seed": r.seed, "values": r.values, "fixed": spec.fixed, "mission": spec.mission,
             "script": str(spec.script) if spec.script else None, "hover_s": spec.hover_s, "step_s": spec.step_s,
             "mode": mode, "out": str(out.resolve())} for r in spec.draw()]


def error_row(job: dict, text: str) -> dict:
    return {"run_id": job["run_id"], "seed": job["seed"], **job["values"], "status": "error", "error": text,
            "sim_s": float("nan"), "wall_s": float("nan"), "cpu_s": float("nan"), "truth_sha256": ""}


def _allow_failures(dask_scheduler=None, n: int = ALLOWED_FAILURES) -> None:
    """On the scheduler: a task whose worker dies fails at once (KilledWorker); the driver decides."""
    dask_scheduler.allowed_failures = n


def connect(workers: int | None, scheduler: str | None):
    """A Client: to ``scheduler`` if given, else to a new LocalCluster.  Returns (client, cluster or None)."""
    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        client = Client(scheduler, timeout="30s")
        cluster = None
    else:
        with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
                              "distributed.worker.daemon": False, **LOCAL_CLUSTER_QUIET}):
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                                   resources={RESOURCE: 1},
                                   dashboard_address="127.0.0.1:0", host="127.0.0.1",
                                   silence_logs=logging.ERROR)
        client = Client(cluster)
    client.run_on_scheduler(_allow_failures)
    return client, cluster


def dashboard_link(client) -> str:
    """The Dask dashboard's address (a LocalCluster's binds 127.0.0.1 only), or why there is none."""
    if importlib.util.find_spec("bokeh") is None:
        return "off (bokeh is not installed: pip install bokeh)"
    return client.dashboard_link


def prepare(spec_path: str | Path, out: Path, mode: str, resume: bool) -> tuple[spec_mod.Spec, list[dict]]:
    """Check the spec (before anything flies) and the output folder; return the spec and the runs still to fly."""
    spec = spec_mod.load(spec_path)
    csv_path = out / "runs.csv"
    meta_path = out / "campaign.json"
    if resume:
        if not meta_path.is_file():
            raise CampaignError(f"{out}: nothing to resume (no campaign.json)")
        meta = json.loads(meta_path.read_text())
        if meta["spec_sha256"] != spec.sha256:
            raise CampaignError(f"{out}: the spec changed since the campaign started; resume with the same spec")
        mode = meta["mode"]
    elif csv_path.exists():
        raise CampaignError(f"{out} already holds a campaign (runs.csv): --resume it, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    if not resume:
        (out / "spec.toml").write_text(spec.text)
        if spec.script:
            shutil.copyfile(spec.script, out / "script.py")
        meta_path.write_text(json.dumps({"spec_sha256": spec.sha256, "mode": mode, "runs": spec.runs,
                                         "mission": spec.mission, "script": str(spec.script) if spec.script else None,
                                         "vary": list(spec.vary)}, indent=1))
    done = {int(r["run_id"]) for r in table.read(csv_path)}
    return spec, [j for j in jobs(spec, out, mode) if j["run_id"] not in done]


def run(spec_path, out, workers: int | None = None, scheduler: str | None = None, mode: str = "inprocess",
        resume: bool = False, log=print, progress: bool = True) -> int:
    """``minirotor campaign run``: returns the exit code (0 done, 130 interrupted)."""
    out = Path(out)
    spec, todo = prepare(spec_path, out, mode, resume)
    metric_names = list(REPORT_METRICS) if spec.mission == "report-flight" else None
    rows = table.RunsTable(out / "runs.csv", list(spec.vary), metric_names)
    log(f"campaign: {spec.runs} runs of {spec.mission_name}, {spec.runs - len(todo)} already done, "
        f"{len(todo)} to fly in {todo[0]['mode'] if todo else mode} mode -> {out}")
    counts: Counter = Counter()
    wall0 = time.monotonic()
    old_term = signal.signal(signal.SIGTERM, _interrupt) if threading.current_thread() is threading.main_thread() else None
    try:
        return _run(spec_path, out, spec, todo, rows, counts, wall0, workers, scheduler, log, progress)
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)


def _interrupt(*_):
    raise KeyboardInterrupt          # SIGTERM ends a campaign like Ctrl-C: the finished rows stay


def _run(spec_path, out, spec, todo, rows, counts, wall0, workers, scheduler, log, progress) -> int:
    from distributed import as_completed
    from tqdm import tqdm
    if todo:
        client, cluster = connect(workers, scheduler)
        futures = {}
        try:
            winfo = client.scheduler_info().get("workers", {})
            nworkers = len(winfo)
            slots = {RESOURCE: 1} if winfo and all(RESOURCE in w.get("resources", {}) for w in winfo.values()) else None
            log(f"campaign: scheduler {client.scheduler.address}, {nworkers} workers")
            log(f"campaign: dashboard {dashboard_link(client)}")
            token = uuid.uuid4().hex[:8]

            def submit(j):
                f = client.submit(run_one, j, key=f"minirotor-run-{j['run_id']:05d}-{token}-{j['attempt']}", pure=False,
                                  resources=slots)
                futures[f] = j
                return f
            deaths: Counter = Counter()
            batch = [submit({**j, "attempt": 0}) for j in todo]
            bar = tqdm(total=len(todo), unit="run", disable=not progress, file=sys.stderr, smoothing=0.1)
            while batch:
              again = []
              for fut in as_completed(batch):
                j = futures.pop(fut)
                try:
                    row = fut.result()
                except Exception as e:          # the worker died, or the task could not run at all
                    name = type(e).__name__
                    if name == "KilledWorker":
                        deaths[j["run_id"]] += _started(out, j)
                        if deaths[j["run_id"]] <= RETRIES_AFTER_DEATH and j["attempt"] + 1 < MAX_ATTEMPTS:
                            again.append(submit({**j, "attempt": j["attempt"] + 1}))
                            continue
                    text = (f"the worker flying it died {deaths[j['run_id']]} times (KilledWorker)"
                            if name == "KilledWorker" else f"{name}: {e}".splitlines()[0])
                    row = error_row(j, text)
                rows.append(row)
                counts[row["status"]] += 1
                bar.set_postfix({k: counts[k] for k in ("ok", "failed", "error") if counts[k]}, refresh=False)
                bar.update(1)
              batch = again
            bar.close()
        except KeyboardInterrupt:
            for f in futures:
                f.cancel()
            rows.close()
            log(f"\ncampaign: interrupted; {sum(counts.values())} runs recorded in {out / 'runs.csv'}; "
                f"`minirotor campaign run {spec_path} --out {out} --resume` flies the rest")
            return 130
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    rows.close()
    from .summary import write_summary
    paths = write_summary(out)
    log(f"campaign: done in {time.monotonic() - wall0:.1f} s wall: "
        + ", ".join(f"{counts[k]} {k}" for k in ("ok", "failed", "error") if counts[k]) + f"; {paths[0]}")
    return 0


def _started(out: Path, job: dict) -> bool:
    """Had this attempt of the run begun flying (its folder says so), rather than waited on the dead worker?"""
    try:
        return int((out / "runs" / f"{job['run_id']:04d}" / "attempt").read_text()) == job["attempt"]
    except (OSError, ValueError):
        return False


def replay(out, run_id: int, mode: str | None = None, log=print) -> int:
    """Fly one run of a campaign again, alone; 0 only if its metrics and truth hash equal its row."""
    out = Path(out)
    meta = json.loads((out / "campaign.json").read_text())
    spec = spec_mod.parse((out / "spec.toml").read_text(), base=out,
                          script_file=out / "script.py" if meta.get("script") else None)
    recorded = {int(r["run_id"]): r for r in table.read(out / "runs.csv")}
    if run_id not in recorded:
        raise CampaignError(f"run {run_id} is not in {out / 'runs.csv'}")
    job = next(j for j in jobs(spec, out / "replay", mode or meta["mode"]) if j["run_id"] == run_id)
    log(f"replay: run {run_id} (seed {job['seed']}, {job['values']}) in {job['mode']} mode")
    row = run_one(job)
    want = recorded[run_id]
    diff = [(k, want[k], table.fmt(row.get(k))) for k in want
            if k not in table.NOT_COMPARED and want[k] != table.fmt(row.get(k))]
    for k, a, b in diff:
        log(f"  {k}: table {a!r}, replay {b!r}")
    log(f"replay: {'identical' if not diff else 'DIFFERENT'}: truth_sha256 {row['truth_sha256'][:16]}..., "
        f"status {row['status']}, {len(want) - len(table.NOT_COMPARED)} cells compared")
    return 0 if not diff else 1
