"""Run the real plant and autopilot for a test, and hand back a connected :class:`Vehicle`.

::

    from gcs_tools.testing import sitl

    def test_hover():
        with sitl(speedup=20, seed=3) as v:
            v.wait_armable(60)
            v.arm()
            v.takeoff(9.144)
            v.wait_altitude(9.144, tol_m=0.6, timeout_sim_s=60)

:func:`sitl` starts ``minirotor sitl`` (or, with ``launcher="split"``, the
plant and the autopilot as two processes) on free 127.0.0.1 ports, in
lockstep at ``speedup``, with a fresh work directory, no default ground
links (``--no-default-links``, ``--tcp 0``) and one ``--gcs udpout`` link to a
port this process listens on.  On leaving the ``with`` block, normally or by an
exception, every process it started is ended by PID: SIGTERM, a bounded wait,
then SIGKILL; descendants that outlive their parent are ended the same way.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

from .errors import NoVehicle
from .vehicle import Vehicle

STOP_WAIT_S = 5.0
KILL_WAIT_S = 3.0


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _proc_info(pid: int) -> tuple[int, str] | None:
    """(ppid, start time) of a live process from /proc, or None."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
    except OSError:
        return None
    rest = stat[stat.rindex(")") + 2:].split()
    return int(rest[1]), rest[19]


def descendants(pid: int) -> list[tuple[int, str]]:
    """Every live descendant of ``pid`` as (pid, start time), from /proc (Linux); [] elsewhere."""
    if not os.path.isdir("/proc"):
        return []
    children: dict[int, list[int]] = {}
    starts: dict[int, str] = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            info = _proc_info(int(name))
            if info is not None:
                children.setdefault(info[0], []).append(int(name))
                starts[int(name)] = info[1]
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append((c, starts[c]))
            todo.append(c)
    return out


def _is_running(pid: int) -> bool:
    """Alive and not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _kill_if_same(pid: int, start: str, sig: int) -> bool:
    info = _proc_info(pid)
    if info is None or info[1] != start:
        return False
    try:
        os.kill(pid, sig)
        return True
    except ProcessLookupError:
        return False


@dataclass
class SitlProcesses:
    """The processes of one simulated vehicle, and how to end them."""

    procs: list[subprocess.Popen] = field(default_factory=list)
    workdir: Path | None = None
    log_paths: list[Path] = field(default_factory=list)
    commands: list[list[str]] = field(default_factory=list)

    def alive(self) -> bool:
        return all(p.poll() is None for p in self.procs)

    def exited(self) -> list[tuple[int, int]]:
        return [(p.pid, p.returncode) for p in self.procs if p.poll() is not None]

    def log_tail(self, lines: int = 15) -> str:
        out = []
        for path in self.log_paths:
            try:
                text = path.read_text(errors="replace").splitlines()[-lines:]
            except OSError:
                continue
            out += [f"[{path.name}] {ln}" for ln in text]
        return "\n".join(out)

    def stop(self, term_wait_s: float = STOP_WAIT_S, kill_wait_s: float = KILL_WAIT_S) -> None:
        """End every process by PID: SIGTERM, bounded wait, SIGKILL; then any leftover descendant."""
        end_processes(self.procs, term_wait_s, kill_wait_s)


def end_processes(procs, term_wait_s: float = STOP_WAIT_S, kill_wait_s: float = KILL_WAIT_S) -> None:
    """End ``procs`` (``subprocess.Popen``) by PID: SIGTERM, a bounded wait, SIGKILL; then any descendant
    that outlived its parent, the same way.  Never by name."""
    procs = list(procs)
    family = []
    for p in procs:
        family += descendants(p.pid)
    for p in reversed(procs):
        if p.poll() is None:
            try:
                p.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                pass
    for p in reversed(procs):
        try:
            p.wait(term_wait_s)
        except subprocess.TimeoutExpired:
            p.kill()
            try:
                p.wait(kill_wait_s)
            except subprocess.TimeoutExpired:
                pass
    for pid, start in family:                      # grandchildren that outlived their parent
        if _kill_if_same(pid, start, signal.SIGTERM):
            deadline = time.monotonic() + term_wait_s
            while time.monotonic() < deadline and _is_running(pid):
                try:
                    os.waitpid(pid, os.WNOHANG)      # only reaps if it is ours; harmless otherwise
                except ChildProcessError:
                    pass
                time.sleep(0.02)                    # bounded poll on a process we are ending
            if _kill_if_same(pid, start, signal.SIGKILL):
                deadline = time.monotonic() + kill_wait_s
                while time.monotonic() < deadline and _is_running(pid):
                    time.sleep(0.02)


def _python() -> list[str]:
    return [sys.executable, "-u", "-m"]


def sitl_supports(flag: str) -> bool:
    """Whether ``minirotor sitl`` knows ``flag`` (read from its argument parser, without starting it)."""
    try:
        from link import sitl as sitl_mod
        parser = sitl_mod.build_parser("minirotor sitl")
    except Exception:
        return False
    return any(flag in a.option_strings for a in parser._actions)


def build_commands(gcs_url: str, plant_port: int, speedup: float, workdir: Path, *, seed: int = 1,
                   sensors: str = "typical", wind: str | None = None, home: str | None = None,
                   free_running: bool = False, instance: int = 0, launcher: str = "auto",
                   extra_args: Sequence[str] = ()) -> list[list[str]]:
    """The command line(s) for one simulated vehicle (one ``sitl``, or ``plant`` + ``autopilot``)."""
    if launcher == "auto":
        launcher = "sitl" if importlib.util.find_spec("link.sitl") is not None else "split"
    pace = ["--speedup", f"{speedup:g}"] + (["--free-running"] if free_running else [])
    world = ["--seed", str(seed), "--sensors", sensors] + (["--wind", wind] if wind else []) \
        + (["--home", home] if home else [])
    links = ["--gcs", gcs_url, "--tcp", "0"]
    if launcher == "sitl":
        if sitl_supports("--no-default-links"):
            links.append("--no-default-links")
        if sitl_supports("--quiet"):
            links.append("--quiet")
        return [_python() + ["link.cli", "sitl", "--instance", str(instance), "--plant-port", str(plant_port),
                             *pace, *world, *links, "--workdir", str(workdir), *extra_args]]
    if launcher == "split":
        plant = _python() + ["plant", "--instance", str(instance), "--plant-port", str(plant_port), *pace, *world]
        ap = _python() + ["autopilot", "--instance", str(instance), "--plant-port", str(plant_port), *links,
                          "--no-default-links", "--workdir", str(workdir), *extra_args]
        return [plant, ap]
    raise ValueError(f"launcher must be 'auto', 'sitl' or 'split', not {launcher!r}")


@contextmanager
def sitl(speedup: float = 20.0, *, seed: int = 1, sensors: str = "typical", wind: str | None = None,
         home: str | Sequence[float] | None = None, workdir: str | Path | None = None,
         extra_args: Sequence[str] = (), start_timeout_s: float = 30.0, tlog: str | Path | None = None,
         free_running: bool = False, launcher: str = "auto", keep_workdir: bool = False,
         lockstep_s: float | None = None) -> Iterator[Vehicle]:
    """Start one simulated vehicle; yield a connected :class:`Vehicle`; always end the processes.

    Parameters
    ----------
    speedup : float
        Lockstep pace, times real time (0 = as fast as the machine allows).
    seed, sensors, wind, home :
        Passed through as ``--seed``, ``--sensors``, ``--wind``, ``--home``
        (``home`` may be a (lat, lon, alt_m, heading_deg) tuple).
    workdir : path, optional
        The autopilot's work directory (default: a fresh temporary one, deleted
        afterwards unless ``keep_workdir``).  Process output goes to
        ``WORKDIR/*.log``.
    tlog : path, optional
        Record every message of the run to this tlog.
    launcher : "auto" | "sitl" | "split"
        ``minirotor sitl``, or the plant and autopilot as two processes.
    lockstep_s : float, optional
        Pace the simulator with the script (``--gcs-lockstep`` and
        :meth:`Vehicle.lockstep`): time is held while the script decides and
        runs in steps of ``lockstep_s`` inside its waits.  At ``speedup=0``
        this keeps a loaded machine's reader from falling behind the
        telemetry (a command's ACK never queues behind it), and the same seed
        flies the same flight at any load.

    The yielded vehicle has a ``processes`` attribute (:class:`SitlProcesses`).
    Raises :class:`NoVehicle` (with the processes' last output) when no
    HEARTBEAT arrives within ``start_timeout_s`` or a process exits during start-up.
    """
    own_dir = workdir is None
    wd = Path(tempfile.mkdtemp(prefix="minirotor-sitl-")) if own_dir else Path(workdir)
    wd.mkdir(parents=True, exist_ok=True)
    if home is not None and not isinstance(home, str):
        home = ",".join(f"{float(x):.9g}" for x in home)
    port = free_udp_port()
    v = Vehicle.open(f"udpin:127.0.0.1:{port}", tlog=tlog)      # bound before anything sends to it
    run = SitlProcesses(workdir=wd)
    try:
        if lockstep_s is not None:
            extra_args = [*extra_args, "--gcs-lockstep"]
        run.commands = build_commands(f"udpout:127.0.0.1:{port}", free_udp_port(), speedup, wd, seed=seed,
                                      sensors=sensors, wind=wind, home=home, free_running=free_running,
                                      launcher=launcher, extra_args=extra_args)
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        for i, cmd in enumerate(run.commands):
            name = "sitl" if len(run.commands) == 1 else ("plant", "autopilot")[i]
            log_path = wd / f"{name}.log"
            run.log_paths.append(log_path)
            with open(log_path, "wb") as log:
                run.procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                                  stdin=subprocess.DEVNULL, env=env, cwd=str(wd)))
        deadline = time.monotonic() + start_timeout_s
        while not v.connected:
            if not run.alive():
                raise NoVehicle("the simulator exited during start-up "
                                f"({', '.join(f'pid {p} code {c}' for p, c in run.exited())}):\n{run.log_tail()}")
            if time.monotonic() > deadline:
                raise NoVehicle(f"no HEARTBEAT from the simulated vehicle within {start_timeout_s:g} s:\n"
                                f"{run.log_tail()}")
            v.wait_for_update(0.2)
        v.processes = run
        if lockstep_s is not None:
            v.lockstep(lockstep_s)
        yield v
    finally:
        v.close()
        run.stop()
        if own_dir and not keep_workdir:
            shutil.rmtree(wd, ignore_errors=True)


def restart_plant(v: Vehicle, log_name: str = "plant2.log"):
    """Kill the plant of a ``sitl(launcher="split")`` run by PID and start a new one on the same port.

    Returns ``(autopilot process, the new plant's log path)``; the new plant joins ``v.processes.procs``
    so that the run's exit ends it.
    """
    run = v.processes
    plant, autopilot = run.procs[:2]
    plant.send_signal(signal.SIGKILL)
    plant.wait(5)
    log = run.workdir / log_name
    with open(log, "wb") as out:
        run.procs.append(subprocess.Popen(run.commands[0], stdout=out, stderr=subprocess.STDOUT,
                                          stdin=subprocess.DEVNULL, cwd=str(run.workdir)))
    return autopilot, log
