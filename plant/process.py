"""``minirotor plant``: the helicopter as a MAVLink 2 HIL server on UDP (interfaces.md 1-3, 6).

The process binds 127.0.0.1:4560+N (or takes the socket ``minirotor sitl``
bound for it, ``--inherit-fd``) before it builds the helicopter, so that an
autopilot's first datagrams wait in the socket while numba loads the kernels;
it prints "listening" when the model is ready and waits for an autopilot (any
HIL_ACTUATOR_CONTROLS or HEARTBEAT datagram names it).  Lockstep (default):
the pipelined protocol of link/hil.py run by :class:`plant.lockstep.HilServer`;
``--speedup X`` paces it to X times real time, 0 = as fast as both sides go.
``--free-running``: the plant runs on the wall clock x speed-up with the newest
command it has.  In lockstep the samples go ``--batch`` to a datagram (default
``latency // 2``: half the pipeline, so that one datagram is with the autopilot
while the plant fills the next; link/hil.py, "Datagrams").

A silent autopilot never hangs the plant: waits are bounded (the unanswered
samples are re-sent every ``RESEND_S`` of wall time, one warning line after
``WARN_S``), the helicopter's state is kept, and the run resumes when replies
come back.  A HEARTBEAT to the plant port makes its sender the autopilot.
"""
from __future__ import annotations

import argparse
import errno
import os
import select
import signal
import socket
import struct
import sys
import time
from typing import TYPE_CHECKING

from link import geo, hil
from link.defaults import udp_port

if TYPE_CHECKING:
    from plant.lockstep import HilServer

RESEND_S = 0.25        # wall seconds without the needed reply before re-sending the unanswered samples
WARN_S = 2.0           # wall seconds before the one warning line
POLL_S = 0.1           # longest blocking wait (keeps SIGINT/SIGTERM responsive)
BASE_PORT = 4560


def _wind(text: str):
    parts = [float(p) for p in text.split(",")]
    if len(parts) not in (2, 3) or parts[0] < 0:
        raise argparse.ArgumentTypeError(f"--wind wants SPEED_M_S,FROM_DEG[,GUST_M_S], got {text!r}")
    return tuple(parts + [0.0] * (3 - len(parts)))


def _home(text: str):
    try:
        return geo.parse_home(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser(prog: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description="T-Rex 600 class helicopter simulator: MAVLink HIL server on UDP.")
    ap.add_argument("--instance", type=int, default=0, help="port block N: HIL port 4560+N, system id 1+N")
    ap.add_argument("--plant-port", type=udp_port, default=None, help="UDP port to bind on 127.0.0.1 (default 4560+N)")
    ap.add_argument("--seed", type=int, default=0, help="every random source derives from it")
    ap.add_argument("--sensors", choices=("ideal", "typical", "report"), default="typical")
    ap.add_argument("--wind", type=_wind, default=(0.0, 0.0, 0.0), metavar="SPEED,FROM_DEG[,GUST]")
    ap.add_argument("--home", type=_home, default=geo.DEFAULT_HOME, metavar="LAT,LON,ALT_M,HEADING_DEG")
    ap.add_argument("--speedup", type=float, default=1.0, help="lockstep paced to X times real time; 0 = as fast as possible")
    ap.add_argument("--free-running", action="store_true", help="no lockstep: run on the wall clock x speedup")
    ap.add_argument("--rate", type=float, default=hil.DEFAULT_RATE_HZ, help="HIL_SENSOR rate, Hz")
    ap.add_argument("--latency", type=int, default=hil.DEFAULT_LATENCY_SAMPLES,
                    help="modelled actuator latency in samples (the lockstep pipeline depth)")
    ap.add_argument("--batch", type=int, default=None,
                    help="lockstep: samples per datagram, 1 .. latency + 1 (default latency // 2, at least 1)")
    ap.add_argument("--truth-rate", type=float, default=hil.DEFAULT_TRUTH_RATE_HZ, help="SIM_STATE rate, Hz")
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many simulated seconds (0 = run until stopped)")
    ap.add_argument("--warn-after", type=float, default=WARN_S, metavar="S",
                    help="wall seconds without the needed reply before the one warning line")
    ap.add_argument("--inherit-fd", type=int, default=None, metavar="FD",
                    help="use this inherited socket, already bound to the HIL port (minirotor sitl binds it, "
                         "so that the autopilot may start at once)")
    return ap


def default_batch(latency: int) -> int:
    """Samples per datagram: half the pipeline, so two datagrams are in flight and both processes stay busy."""
    return max(1, latency // 2)


class _Stop:
    flag = False


def main(argv=None, prog: str = "minirotor plant") -> int:
    args = build_parser(prog).parse_args(argv)
    port = args.plant_port if args.plant_port is not None else BASE_PORT + args.instance
    if args.batch is None:
        args.batch = default_batch(args.latency)
    if args.rate <= 0 or args.latency < 1 or not 1 <= args.batch <= args.latency + 1:
        print(f"{prog}: --rate must be > 0, --latency >= 1 and --batch 1 .. latency + 1", file=sys.stderr)
        return 2
    sock = _open(port, args.inherit_fd, prog)
    if sock is None:
        return 2
    # blocking reads bounded by the kernel (SO_RCVTIMEO): waiting for a reply is one recvfrom, no poll
    sock.setblocking(True)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", 0, int(POLL_S * 1e6)))
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    stop = _Stop()

    def on_signal(signum, frame):
        stop.flag = True

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        # the port is bound before the helicopter is built (numba's import and the kernels' load, docs/plant.md):
        # an autopilot's first datagrams wait in the socket meanwhile, and nothing reads them before the model
        # exists; "listening" then says the plant is ready
        from link.mavlink import new_codec
        from plant.lockstep import HilServer
        import_numba_without_blas()
        from plant.model import Helicopter

        heli = Helicopter(sensors=args.sensors, seed=args.seed, home=args.home, wind=args.wind, rate_hz=args.rate)
        server = HilServer(heli, new_codec(1 + args.instance, 25), latency=args.latency,
                           truth_rate_hz=args.truth_rate, lockstep=not args.free_running, batch=args.batch)
        mode = "free-running" if args.free_running else \
            f"lockstep (latency {args.latency} samples, {server.batch} a datagram)"
        speed = "as fast as possible" if args.speedup <= 0 and not args.free_running else f"x{args.speedup or 1.0:g}"
        print(f"plant: listening on udp 127.0.0.1:{port}, {mode}, {args.rate:g} Hz, {speed}, "
              f"seed {args.seed}, sensors {args.sensors}, home {args.home[0]:.6f},{args.home[1]:.6f},"
              f"{args.home[2]:g} m hdg {args.home[3]:g}; on the ground, rotor stopped, disarmed", flush=True)
        _run(sock, server, args, stop)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        sock.close()
    c = server.count
    print(f"plant: stopped at t={heli.t_us / 1e6:.3f} s after {c.samples} samples; {c.replies} replies, "
          f"{c.duplicates} duplicates, {c.resent} re-sent, {c.malformed} malformed, "
          f"{c.unexpected} unexpected, {c.stale} stale datagrams", flush=True)
    return 0


def import_numba_without_blas() -> None:
    """Import numba's array-math registry with no BLAS, so that the plant's start does not import scipy.linalg.

    numba loads its typing registries on the first kernel it compiles or loads from its cache, and
    ``numba.np.arraymath`` asks at import whether a BLAS is there (``import scipy.linalg.cython_blas``):
    scipy.linalg and what it pulls in (scipy's array-API layer, numpy.f2py) are about 0.3 s of CPU
    on every plant start.  The answer (``_HAVE_BLAS``) only chooses BLAS or a loop for the inner products
    of numba's ``np.correlate``/``np.convolve``, which the plant's kernels (plant/dynamics, plant/imu) do
    not call; ``np.dot`` and ``np.linalg`` ask for BLAS again when a kernel using them is compiled.  The
    blocking entry is gone afterwards: a later ``import scipy.linalg`` (the hover trim's scipy.optimize)
    works as before.  The same seed gives the same trajectory either way (tests/plant/test_process.py)."""
    name = "scipy.linalg.cython_blas"
    if name in sys.modules or "numba.np.arraymath" in sys.modules:
        return                               # already imported: nothing left to save
    sys.modules[name] = None                 # an ImportError for numba's check, before scipy.linalg is imported
    try:
        import numba.np.arraymath  # noqa: F401
    except ImportError:
        pass                                 # another numba layout: its kernels load as they would anyway
    finally:
        del sys.modules[name]


def exit_now(code: int) -> None:
    """End the process with ``code`` once stdout and stderr are flushed, without the interpreter's
    finalisation: with numba and the compiled kernels loaded that takes about 0.4 s of CPU, on the path
    of every SITL's shutdown.  The plant has nothing else to write or close (its socket is closed)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _open(port: int, inherit_fd: int | None, prog: str):
    """The HIL socket: the inherited one, or a new one bound to 127.0.0.1:``port`` (None, with the reason
    on stderr, when the port is taken)."""
    if inherit_fd is not None:
        return socket.socket(fileno=inherit_fd)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("127.0.0.1", port))
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            print(f"{prog}: UDP 127.0.0.1:{port} is already in use (another plant?); "
                  f"use --instance N (port 4560+N) or --plant-port PORT", file=sys.stderr)
        else:
            print(f"{prog}: cannot bind UDP 127.0.0.1:{port}: {exc.strerror}", file=sys.stderr)
        return None
    return sock


def _run(sock, server: HilServer, args, stop: _Stop) -> None:
    """The loop.  Per datagram in lockstep (``batch`` samples): one sendto, and one blocking recvfrom while
    the reply is not in."""
    heli = server.heli
    peer = None
    recvfrom = sock.recvfrom
    sendto = sock.sendto
    dontwait = socket.MSG_DONTWAIT
    speed = args.speedup if args.speedup > 0 else (1.0 if args.free_running else 0.0)
    end_us = int(args.duration * 1e6) if args.duration > 0 else None
    wall0 = sim0 = None
    waiting_since = None
    last_resend = 0.0
    warned = False

    def handle(data, addr):
        nonlocal peer
        seen = server.on_datagram(data)
        if seen == "heartbeat" or (seen and peer is None):
            peer = addr                      # a (new) autopilot: give it the samples in flight
            for buf in server.unanswered():
                _send(buf, addr)
                server.count.resent += 1

    def receive(flags: int = 0) -> bool:
        """One datagram handled: blocking for at most POLL_S (flags 0), or only if one is waiting."""
        while True:
            try:
                data, addr = recvfrom(65535, flags)
            except (BlockingIOError, InterruptedError, TimeoutError):
                return False
            except OSError:          # e.g. ICMP port unreachable reported on Linux
                continue
            handle(data, addr)
            return True

    def drain():
        while receive(dontwait):
            pass

    def _send(buf, addr):
        try:
            sendto(buf, dontwait, addr)      # never blocks (a full buffer drops, as UDP may)
        except OSError:
            pass

    while not stop.flag:
        if peer is None:
            if receive():
                drain()
            continue
        if end_us is not None and heli.t_us >= end_us:
            buf = server.flush()             # the samples of a part-filled datagram
            if buf is not None:
                _send(buf, peer)
            break
        if not server.lockstep:
            drain()                  # free-running: take the newest commands before each step
        elif not server.can_step():
            got = receive()
            if got and server.can_step():    # the needed reply, most of the time
                continue
            now = time.monotonic()
            if waiting_since is None:        # silent since the read began (POLL_S ago) or since now
                waiting_since = last_resend = now if got else now - POLL_S
            elif now - last_resend >= RESEND_S:
                last_resend = now
                for buf in server.unanswered():
                    _send(buf, peer)
                    server.count.resent += 1
                if not warned and now - waiting_since >= args.warn_after:
                    warned = True
                    print(f"plant: no HIL_ACTUATOR_CONTROLS for sample {server.needed()} "
                          f"(t={heli.t_us / 1e6:.3f} s) from {peer[0]}:{peer[1]} for {args.warn_after:g} s; "
                          f"holding the state and re-sending", flush=True)
            continue
        if waiting_since is not None:
            if warned:
                print(f"plant: autopilot answering again at t={heli.t_us / 1e6:.3f} s", flush=True)
                wall0 = None           # do not rush to catch up after a stall
            waiting_since = None
            warned = False
        if speed > 0:
            now = time.monotonic()
            if wall0 is None:
                wall0, sim0 = now, heli.t_us
            due = wall0 + (heli.t_us - sim0) / 1e6 / speed
            if due - now > 2e-4:
                if select.select([sock], [], [], min(POLL_S, due - now))[0]:   # sub-millisecond pacing
                    drain()
                continue
            if now - due > 0.5:        # far behind (machine too slow): re-anchor instead of bursting
                wall0, sim0 = now, heli.t_us
        buf = server.step()
        if buf is not None:
            _send(buf, peer)
        for line in server.events:
            print(line, flush=True)
        server.events.clear()
