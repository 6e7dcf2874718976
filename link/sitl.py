"""``minirotor sitl``: one plant and one autopilot as two supervised OS processes.

Ctrl-C (or SIGTERM) stops both; if either child dies the other is stopped and
the exit is reported, except an autopilot that exits with REBOOT_EXIT_CODE
(PREFLIGHT_REBOOT_SHUTDOWN, as PX4 SITL reboots): a new autopilot process is
started on the running plant, on the same ports, and reads its parameters
again (exit 0 after a shutdown request stops both); on Linux each child also gets ``PR_SET_PDEATHSIG`` so it
dies with the supervisor even if the supervisor is killed with ``-9``: no
orphans.  The autopilot prints ``STATUS ...`` lines; the supervisor shows the
latest one in place on a terminal (mode, armed, altitude, position error,
achieved speed-up), or every few seconds when the output is not a terminal.
"""
from __future__ import annotations

import argparse
import ctypes
import queue
import signal
import socket
import subprocess
import sys
import threading
import time

from link.defaults import DEFAULT_HOME, DEFAULT_RATE_HZ, udp_port

REBOOT_EXIT_CODE = 75          # the autopilot's exit code for PREFLIGHT_REBOOT_SHUTDOWN param1 = 1: start it again


def ports(instance: int) -> dict:
    """The port block of interfaces.md section 2."""
    return {"plant": 4560 + instance, "gcs_remote": 14550, "gcs_local": 18570 + instance,
            "api_remote": 14540 + instance, "api_local": 14580 + instance, "tcp": 5760 + 10 * instance}


def add_common_options(p: argparse.ArgumentParser) -> None:
    """Options shared by sitl and its children (interfaces.md section 6)."""
    p.add_argument("--instance", type=int, default=0, help="port block and system id 1+N (default 0)")
    p.add_argument("--plant-port", type=udp_port, default=None, help="plant HIL UDP port (default 4560+N)")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="lockstep paced to X times real time; 0 = as fast as the machine allows (default 1)")
    p.add_argument("--free-running", action="store_true", help="no lockstep: the plant runs on the wall clock x speed-up")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE_HZ, help=f"sensor rate in Hz (default {DEFAULT_RATE_HZ})")


def add_link_options(p: argparse.ArgumentParser) -> None:
    """The autopilot's ground-station links (interfaces.md sections 2 and 6), for sitl and autopilot."""
    p.add_argument("--gcs", action="append", default=[], metavar="URL",
                   help="extra ground-station link, pymavlink style (udpout:127.0.0.1:14550, udpin:HOST:PORT, "
                        "tcpin:HOST:PORT); repeatable")
    p.add_argument("--no-default-links", action="store_true",
                   help="only the --gcs links (no UDP 14550 / 14540+N): with --gcs they are replacements")
    p.add_argument("--tcp", type=int, default=None, help="TCP server port (default 5760+10N), 0 = none")
    p.add_argument("--workdir", default=None, help="parameters, mission and logs (default ./sitl-work/instanceN)")
    p.add_argument("--exit-after", type=float, default=None, metavar="SIM_S",
                   help="stop after this many simulated seconds (benchmarks)")


def build_parser(prog: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    add_common_options(p)
    add_link_options(p)
    p.add_argument("--home", default=",".join(str(v) for v in DEFAULT_HOME),
                   help="LAT,LON,ALT_M,HEADING_DEG where the helicopter starts (default: Dublin Park, Madison AL, -142 deg)")
    p.add_argument("--seed", type=int, default=1, help="seed of every random source (default 1)")
    p.add_argument("--wind", default="0,0,0", help="SPEED_M_S,FROM_DEG[,GUST_M_S] (default calm)")
    p.add_argument("--sensors", default="typical", choices=["ideal", "typical", "report"], help="noise profile")
    p.add_argument("--quiet", action="store_true", help="no live status line")
    p.add_argument("--gcs-lockstep", action="store_true",
                   help="simulated time waits for a ground-station script (gcs_tools Vehicle.lockstep())")
    return p


def _die_with_parent() -> None:   # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)     # PR_SET_PDEATHSIG
    except OSError:
        pass


def plant_port(a) -> int:
    return a.plant_port if a.plant_port is not None else ports(a.instance)["plant"]


def child_commands(a) -> tuple[list[str], list[str]]:
    py = [sys.executable, "-u", "-m"]
    common = ["--instance", str(a.instance), "--plant-port", str(plant_port(a)), "--rate", str(a.rate)]
    pace = ["--speedup", str(a.speedup)] + (["--free-running"] if a.free_running else [])
    plant = py + ["plant", *common, *pace, "--seed", str(a.seed), "--sensors", a.sensors,
                  "--wind", a.wind, "--home", a.home]
    ap = py + ["autopilot", *common, "--status"]
    for url in a.gcs:
        ap += ["--gcs", url]
    if a.no_default_links:
        ap.append("--no-default-links")
    if a.tcp is not None:
        ap += ["--tcp", str(a.tcp)]
    if a.workdir:
        ap += ["--workdir", a.workdir]
    if a.exit_after is not None:
        ap += ["--exit-after", str(a.exit_after)]
    if a.gcs_lockstep:
        ap.append("--gcs-lockstep")
    return plant, ap


def bind_plant_socket(port: int) -> socket.socket:
    """The plant's HIL socket on 127.0.0.1:``port``, for the plant to inherit (``--inherit-fd``)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        sock.bind(("127.0.0.1", port))
    except OSError:
        sock.close()
        raise
    return sock


def hold_link_sockets(a) -> dict[str, socket.socket]:
    """The default links' sockets, bound here so that they outlive an autopilot reboot.

    UDP ``gcs`` (from 18570+N) and ``api`` (from 14580+N), and the TCP
    listener: datagrams and connections that arrive while the autopilot
    restarts wait in them.  Raises OSError when a port is taken.
    """
    p = ports(a.instance)
    held: dict[str, socket.socket] = {}
    try:
        if not a.no_default_links:
            for name, port in (("gcs", p["gcs_local"]), ("api", p["api_local"])):
                u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                held[name] = u
                u.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
                u.bind(("127.0.0.1", port))
        tcp = p["tcp"] if a.tcp is None else a.tcp
        if tcp:
            t = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            held["tcp"] = t
            t.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            t.bind(("127.0.0.1", tcp))
            t.listen(8)
    except OSError:
        for sock in held.values():
            sock.close()
        raise
    return held


class Child:
    def __init__(self, name: str, cmd: list[str], out: queue.Queue, pass_fds: tuple[int, ...] = ()):
        self.name = name
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     text=True, bufsize=1, preexec_fn=_die_with_parent, pass_fds=pass_fds)
        self.thread = threading.Thread(target=self._pump, args=(out,), daemon=True)
        self.thread.start()

    def _pump(self, out: queue.Queue) -> None:
        for line in self.proc.stdout:
            out.put((self.name, line.rstrip("\n")))
        out.put((self.name, None))

    def terminate(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)

    def stop(self, timeout_s: float = 5.0) -> int | None:
        if self.proc.poll() is None:
            self.terminate()
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        return self.proc.returncode


def endpoints_text(a) -> str:
    p = ports(a.instance)
    tcp = a.tcp if a.tcp is not None else p["tcp"]
    lines = [f"minirotor SITL instance {a.instance} (system id {1 + a.instance}), "
             f"{'free-running' if a.free_running else 'lockstep'} at "
             f"{'max' if a.speedup == 0 else f'{a.speedup:g}x'} speed",
             f"  plant HIL        udp 127.0.0.1:{a.plant_port or p['plant']}"]
    if not a.no_default_links:
        lines += [f"  QGroundControl   listens on udp 14550 (vehicle sends from 127.0.0.1:{p['gcs_local']})",
                  f"  MAVSDK apps      udpin://0.0.0.0:{p['api_remote']} (vehicle sends from {p['api_local']})"]
    if tcp:
        lines.append(f"  MAVProxy         mavproxy.py --master tcp:127.0.0.1:{tcp}")
    for url in a.gcs:
        lines.append(f"  extra link       {url}")
    lines.append("  Ctrl-C stops both processes.")
    return "\n".join(lines)


def main(argv=None, prog="minirotor sitl") -> int:
    a = build_parser(prog).parse_args(argv)
    plant_cmd, ap_cmd = child_commands(a)
    out: queue.Queue = queue.Queue()
    tty = sys.stdout.isatty() and not a.quiet
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    children: list[Child] = []
    held: dict[str, socket.socket] = {}
    code = 0
    try:
        try:
            plant_sock = bind_plant_socket(plant_port(a))
        except OSError as exc:
            print(f"minirotor sitl: the plant port is in use ({exc}); another plant? try --instance N "
                  "or --plant-port PORT", file=sys.stderr)
            return 1
        try:
            held = hold_link_sockets(a)
        except OSError as exc:
            plant_sock.close()
            print(f"minirotor sitl: a link port is in use ({exc}); another instance? try --instance N",
                  file=sys.stderr)
            return 1
        # the plant's port is bound here and handed over: the autopilot's first datagrams wait in it, so both
        # children start at once (the plant's numba start-up, docs/plant.md, overlaps the autopilot's)
        try:
            children.append(Child("plant", plant_cmd + ["--inherit-fd", str(plant_sock.fileno())], out,
                                  (plant_sock.fileno(),)))
        finally:
            plant_sock.close()          # the plant has its copy: the port stays bound while it lives
        fds = tuple(sock.fileno() for sock in held.values())
        ap_cmd += [arg for name, sock in held.items() for arg in ("--inherit-fd", f"{name}={sock.fileno()}")]
        children.append(Child("autopilot", ap_cmd, out, fds))
        print(endpoints_text(a), flush=True)
        last_status_print = 0.0
        alive = {c.name: True for c in children}
        while not stop.is_set():
            try:
                name, line = out.get(timeout=0.2)
            except queue.Empty:
                name, line = None, ""
            if line is None:
                alive[name] = False
            elif line.startswith("STATUS "):
                status = line[7:]
                if tty:
                    print(f"\r\033[K{status}", end="", flush=True)
                elif not a.quiet and time.monotonic() - last_status_print > 5.0:
                    last_status_print = time.monotonic()
                    print(status, flush=True)
            elif line:
                print(("\r\033[K" if tty else "") + f"[{name}] {line}", flush=True)
            for c in list(children):
                rc = c.proc.poll()
                if rc is not None and not alive.get(c.name + "_reported"):
                    alive[c.name + "_reported"] = True
                    _drain(out, tty)
                    if rc == REBOOT_EXIT_CODE and c.name == "autopilot":
                        # PREFLIGHT_REBOOT_SHUTDOWN: a new autopilot process on the running plant, the same
                        # ports (UDP links keep their addresses, TCP clients reconnect), parameters re-read
                        print(("\n" if tty else "") + "minirotor sitl: autopilot rebooting", flush=True)
                        children[children.index(c)] = Child("autopilot", ap_cmd, out, fds)
                        alive["autopilot_reported"] = False
                    elif rc == 0 and c.name == "autopilot" and a.exit_after is not None:
                        print(("\n" if tty else "") + "minirotor sitl: run complete", flush=True)
                        stop.set()
                    elif rc == 0 and c.name == "autopilot":
                        print(("\n" if tty else "") + "minirotor sitl: autopilot shut down; stopping", flush=True)
                        stop.set()
                    else:
                        print(("\n" if tty else "") + f"minirotor sitl: the {c.name} exited (code {rc}); stopping",
                              file=sys.stderr, flush=True)
                        code = 1
                        stop.set()
    except KeyboardInterrupt:
        print("\nminirotor sitl: stopping", flush=True)
    finally:
        for c in reversed(children):      # both told at once, then waited for: their exits overlap
            c.terminate()
        for c in reversed(children):
            c.stop()
        for sock in held.values():
            sock.close()
        _drain(out, tty)
    return code


def _drain(out: queue.Queue, tty: bool = False) -> None:
    while True:
        try:
            name, line = out.get_nowait()
        except queue.Empty:
            return
        if line and not line.startswith("STATUS "):
            print(f"[{name}] {line}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
