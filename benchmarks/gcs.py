"""Ground-station figures against the real plant + autopilot processes (issue 5, "Figures").

    python benchmarks/gcs.py [--quick]

One ``minirotor sitl`` in lockstep at ``--speedup 1`` (real time), with three
extra ground links: a bench client (a bare pymavlink connection, no reader
thread), a monitor (records every ATTITUDE's ``time_boot_ms``), and a ``udpin``
endpoint that the flooders hit.  Measured, in wall time on this machine:

1. the parameter table listed by a pymavlink client (PARAM_REQUEST_LIST, then
   re-reads by index of anything missing), and 200 parameters' worth: the table
   has fewer than 200, so the client lists it ``ceil(200 / n)`` times back to
   back and that total is quoted, with the per-parameter time;
2. a 100-item mission uploaded (MISSION_COUNT ... MISSION_ACK) and downloaded;
3. COMMAND_ACK round trip for COMMAND_LONG (REQUEST_MESSAGE AUTOPILOT_VERSION and
   an unsupported command), median / p99 / max;
4. a client flooding 2 kHz of requests (PARAM_REQUEST_READ, REQUEST_MESSAGE,
   PING, TIMESYNC, MISSION_REQUEST_LIST) for a while: simulated time per wall
   second (lockstep keeps 1.0 only if the loops keep up: the figure that can
   fail; the ATTITUDE stream's gaps in simulated time cannot, since lockstep
   stretches simulated time instead of dropping loops, so they are shown as
   information without a verdict), the COMMAND_ACK latency meanwhile, and, after the
   processes end, the autopilot's own scheduler summary (slips, overruns), which
   it prints on exit; SYS_STATUS errors_count1 / errors_count2 carry the same
   counts once the vehicle fills ``VehicleSnapshot.sched_slips / sched_overruns``;
5. 100 000 malformed datagrams at the GCS endpoints: send time, SYS_STATUS
   ``errors_comm`` (the autopilot's count of malformed input), and whether it
   still answers and streams afterwards.

Targets (issue 5): 200 parameters < 1 s; 100-item mission up and down < 1 s;
COMMAND_ACK p99 < 20 ms at 1x; real time kept (>= 0.98 sim s per wall s) under a 2 kHz flood.
"""
from __future__ import annotations

import argparse
import math
import os
import random
import re
import shutil
import socket
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gcs_tools.testing import free_udp_port, sitl  # noqa: E402
from link.mavlink import mavlink as M, new_codec  # noqa: E402
from tests.clients.clientutil import RawGcs, mission_items_int  # noqa: E402
from tests.clients.test_robustness import garbage  # noqa: E402


def pct(xs, q):
    xs = sorted(xs)
    if not xs:
        return math.nan
    k = (len(xs) - 1) * q
    lo, hi = math.floor(k), math.ceil(k)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def udp_drops(ports) -> int:
    """Kernel receive-buffer drops of the UDP sockets bound to ``ports`` on 127.0.0.1 (Linux /proc/net/udp)."""
    total = 0
    try:
        lines = Path("/proc/net/udp").read_text().splitlines()[1:]
    except OSError:
        return 0
    for ln in lines:
        f = ln.split()
        if int(f[1].split(":")[1], 16) in ports:
            total += int(f[-1])
    return total


class Monitor:
    """Every ATTITUDE's simulated timestamp, from a link of its own."""

    def __init__(self, port: int):
        self.g = RawGcs(f"udpin:127.0.0.1:{port}", system_id=249)
        self.att_ms: list[tuple[float, int]] = []      # (wall, time_boot_ms)
        self.sys_status = None
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while not self._stop.is_set():
            m = self.g.conn.recv_match(blocking=True, timeout=0.05)
            if m is None or m.get_srcSystem() != 1:
                continue
            t = m.get_type()
            if t == "ATTITUDE":
                self.att_ms.append((time.monotonic(), m.time_boot_ms))
            elif t == "SYS_STATUS":
                self.sys_status = m

    def window(self, w0: float, w1: float) -> list[int]:
        return [ms for w, ms in self.att_ms if w0 <= w <= w1]

    def close(self):
        self._stop.set()
        self._t.join(2)
        self.g.close()


def gaps_report(ms: list[int]) -> dict:
    ms = sorted(set(ms))
    gaps = [b - a for a, b in zip(ms, ms[1:])]
    period = 1000.0 / 12
    late = sum(max(0, round(gp / period) - 1) for gp in gaps if gp > 1.5 * period)
    span = (ms[-1] - ms[0]) / 1000.0 if len(ms) > 1 else math.nan
    return dict(n=len(ms), span_s=span, rate_hz=(len(ms) - 1) / span if span and span > 0 else math.nan,
                max_gap_ms=max(gaps) if gaps else math.nan, late=late)


def bench_params(g: RawGcs, repeats: int) -> dict:
    n = None
    singles = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        got = g.param_list(timeout_s=10, quiet_s=0.2)
        singles.append(time.perf_counter() - t0)
        n = len(got)
    lists = math.ceil(200 / n)
    # 200 parameters' worth: `lists` PARAM_REQUEST_LIST back to back, until every answer is in
    totals = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(lists):
            g.mav.send(M.MAVLink_param_request_list_message(1, 1))
        want, seen = lists * n, 0
        deadline = time.monotonic() + 10
        while seen < want and time.monotonic() < deadline:
            if g.recv("PARAM_VALUE", 0.5) is not None:
                seen += 1
        totals.append((time.perf_counter() - t0, seen))
    return dict(n=n, single=singles, lists=lists, totals=totals)


def bench_mission(g: RawGcs, repeats: int, n: int = 100) -> dict:
    up, down = [], []
    for r in range(repeats):
        items = mission_items_int(n, alt=4.0 + r * 0.01)
        t0 = time.perf_counter()
        res = g.mission_upload(items, timeout_s=20, quiet_s=0.3)
        up.append(time.perf_counter() - t0)
        assert res == M.MAV_MISSION_ACCEPTED, res
        t0 = time.perf_counter()
        back = g.mission_download(timeout_s=20, quiet_s=0.3)
        down.append(time.perf_counter() - t0)
        assert len(back) == n
    return dict(up=up, down=down)


def command_rtts(g: RawGcs, n: int, command: int, p1: float = 0.0) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        g.mav.send(M.MAVLink_command_long_message(1, 1, command, 0, p1, 0, 0, 0, 0, 0, 0))
        a = g.recv("COMMAND_ACK", 1.0, lambda m: m.command == command)
        if a is not None:
            out.append((time.perf_counter() - t0) * 1000)
    return out


class Flooder:
    """``rate_hz`` requests per second at the udpin endpoint from one socket; counts the replies."""

    def __init__(self, port: int, rate_hz: float):
        c = new_codec(248, 190)
        self.frames = [M.MAVLink_param_request_read_message(1, 1, b"", i % 80).pack(c) for i in range(80)]
        self.frames += [M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 30, 0, 0, 0, 0, 0, 0).pack(c),
                        M.MAVLink_ping_message(1, 1, 0, 0).pack(c), M.MAVLink_timesync_message(0, 1).pack(c),
                        M.MAVLink_mission_request_list_message(1, 1, 0).pack(c)] * 20
        self.codec = new_codec(248, 190)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.setblocking(False)
        self.dest = ("127.0.0.1", port)
        self.rate = rate_hz
        self.sent = self.replies = 0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    def start(self):
        self.t0 = time.monotonic()
        self._t.start()

    def _run(self):
        rng = random.Random(3)
        while not self._stop.is_set():
            due = int((time.monotonic() - self.t0) * self.rate)
            while self.sent < due:
                try:
                    self.sock.sendto(rng.choice(self.frames), self.dest)
                except BlockingIOError:
                    pass
                self.sent += 1
            while True:
                try:
                    data = self.sock.recv(65535)
                except BlockingIOError:
                    break
                self.replies += len(self.codec.parse_buffer(data) or [])
            time.sleep(0.001)

    def stop(self) -> float:
        self._stop.set()
        self._t.join(2)
        self.sock.close()
        return self.sent / (time.monotonic() - self.t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, shorter flood, 20k malformed datagrams")
    a = ap.parse_args(argv)
    repeats = 3 if a.quick else 5
    flood_s = 5.0 if a.quick else 15.0
    n_bad = 20_000 if a.quick else 100_000
    bench, mon, flood = free_udp_port(), free_udp_port(), free_udp_port()
    wd = Path(tempfile.mkdtemp(prefix="minirotor-bench-gcs-"))
    rows = []
    print(f"ground-station benchmark (CPython {sys.version.split()[0]}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f}); lockstep --speedup 1")
    try:
        with sitl(speedup=1, seed=12, workdir=wd / "wd",
                  extra_args=["--gcs", f"udpout:127.0.0.1:{bench}", "--gcs", f"udpout:127.0.0.1:{mon}",
                              "--gcs", f"udpin:127.0.0.1:{flood}"]) as v:
            g = RawGcs(f"udpin:127.0.0.1:{bench}")
            g.wait_vehicle()
            m = Monitor(mon)
            time.sleep(1.0)

            p = bench_params(g, repeats)
            single = statistics.median(p["single"])
            total = statistics.median(t for t, _ in p["totals"])
            complete = all(seen == p["lists"] * p["n"] for _, seen in p["totals"])
            rows.append((f"parameter list ({p['n']} params), median of {repeats}", f"{single * 1000:.1f} ms",
                         f"max {max(p['single']) * 1000:.1f} ms"))
            rows.append((f"{p['lists'] * p['n']} params ({p['lists']} lists back to back) >= 200, median",
                         f"{total * 1000:.1f} ms", "< 1 s " + ("PASS" if total < 1 and complete else "FAIL")))
            rows.append(("per parameter (200-param equivalent)", f"{total / (p['lists'] * p['n']) * 1e3:.3f} ms",
                         f"200 x = {total / (p['lists'] * p['n']) * 200 * 1000:.1f} ms"))

            ms = bench_mission(g, repeats)
            ud = [u + d for u, d in zip(ms["up"], ms["down"])]
            rows.append(("100-item mission upload, median", f"{statistics.median(ms['up']) * 1000:.1f} ms",
                         f"max {max(ms['up']) * 1000:.1f} ms"))
            rows.append(("100-item mission download, median", f"{statistics.median(ms['down']) * 1000:.1f} ms",
                         f"max {max(ms['down']) * 1000:.1f} ms"))
            rows.append(("100-item mission up + down, median", f"{statistics.median(ud) * 1000:.1f} ms",
                         "< 1 s " + ("PASS" if max(ud) < 1 else "FAIL") + f" (max {max(ud) * 1000:.0f} ms)"))

            n_cmd = 100 if a.quick else 300
            rt = command_rtts(g, n_cmd, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            rt += command_rtts(g, n_cmd, 31999)           # unsupported: UNSUPPORTED at once
            rows.append((f"COMMAND_ACK round trip ({len(rt)} of {2 * n_cmd}), median", f"{statistics.median(rt):.2f} ms",
                         f"p99 {pct(rt, 0.99):.2f} ms, max {max(rt):.2f} ms; p99 < 20 ms "
                         + ("PASS" if pct(rt, 0.99) < 20 and len(rt) == 2 * n_cmd else "FAIL")))

            # the 2 kHz flood
            w_before = time.monotonic()
            time.sleep(3.0)
            base = gaps_report(m.window(w_before, time.monotonic()))
            ec0 = (m.sys_status.errors_count1, m.sys_status.errors_count2)
            fl = Flooder(flood, 2000)
            s0, w0 = v.sim_time_s, time.monotonic()
            fl.start()
            rt_flood = []
            while time.monotonic() - w0 < flood_s:
                rt_flood += command_rtts(g, 10, 31999)
                time.sleep(0.05)
            rate = fl.stop()
            s1, w1 = v.sim_time_s, time.monotonic()
            during = gaps_report(m.window(w0 + 0.2, w1))
            rows.append(("ATTITUDE 12 Hz before the flood (sim time)", f"{base['rate_hz']:.2f} Hz",
                         f"max gap {base['max_gap_ms']:.0f} ms (sim time: information)"))
            ratio = (s1 - s0) / (w1 - w0)
            rows.append((f"2 kHz flood: {rate:.0f} requests/s for {w1 - w0:.1f} s wall, {fl.replies} frames back",
                         f"{ratio:.3f} sim s / wall s",
                         "1.0 = real time kept (+-0.02 sampling) " + ("PASS" if ratio >= 0.98 else "FAIL")))
            rows.append(("ATTITUDE during the flood (sim time)", f"{during['rate_hz']:.2f} Hz",
                         f"max gap {during['max_gap_ms']:.0f} ms (sim time under lockstep: information, no verdict)"))
            time.sleep(1.2)
            ec1 = (m.sys_status.errors_count1, m.sys_status.errors_count2)
            rows.append(("scheduler slips / overruns during the flood (SYS_STATUS errors_count1/2)",
                         f"{ec1[0] - ec0[0]} / {ec1[1] - ec0[1]}",
                         "the vehicle's own counts, over MAVLink"))
            rows.append(("COMMAND_ACK during the flood, median", f"{statistics.median(rt_flood):.2f} ms",
                         f"p99 {pct(rt_flood, 0.99):.2f} ms ({len(rt_flood)} acks)"))

            # 100k malformed datagrams, in batches: SYS_STATUS.errors_comm (1 Hz) is read after each one
            junk = garbage(random.Random(99), 4000)
            udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            out_addr = next(iter(g.conn.clients))          # the bench link's udpout socket on the autopilot
            ports = (flood, out_addr[1])
            drops0 = udp_drops(ports)
            batch, counted, send_s, saturated, deltas = 10_000, 0, 0.0, False, []
            for b in range(n_bad // batch):
                time.sleep(1.2)
                e0 = m.sys_status.errors_comm
                t0 = time.perf_counter()
                for i in range(batch):
                    udp.sendto(junk[(b * batch + i) % len(junk)], ("127.0.0.1", flood) if i % 2 else out_addr)
                    if i % 100 == 99:
                        time.sleep(0.002)                  # ~40k/s: the autopilot's 1 MB receive buffer keeps up
                send_s += time.perf_counter() - t0
                time.sleep(1.2)
                e1 = m.sys_status.errors_comm
                saturated |= e1 == 0xFFFF
                counted += e1 - e0
                deltas.append(e1 - e0)
            udp.close()
            kernel_drops = udp_drops(ports) - drops0
            w_after = time.monotonic()
            time.sleep(2.0)
            alive = g.param_list(timeout_s=10)
            after = gaps_report(m.window(w_after, time.monotonic()))
            rows.append((f"{n_bad} malformed datagrams sent", f"{send_s:.2f} s",
                         f"{n_bad / send_s:.0f} datagrams/s; kernel receive drops {kernel_drops}"))
            rows.append(("  bad frames counted (SYS_STATUS.errors_comm deltas)", f"{counted}",
                         ("saturated at 65535 (count incomplete); " if saturated else "")
                         + f"first batch: {deltas[0]} bad frames for {batch} datagrams"))
            rows.append(("  afterwards: parameter list complete, ATTITUDE", f"{len(alive)} params",
                         f"{after['rate_hz']:.2f} Hz; alive "
                         + ("PASS" if v.processes.alive() and len(alive) == p["n"] else "FAIL")))
            m.close()
            g.close()
        log = (wd / "wd" / "sitl.log").read_text(errors="replace")
        sm = re.search(r"scheduler slips (\d+), overruns (\d+)", log)
        rows.append(("autopilot scheduler summary on exit (whole run)",
                     f"slips {sm.group(1)}, overruns {sm.group(2)}" if sm else "not printed",
                     "its exit line; the same counts stream in SYS_STATUS errors_count1/2"))
    finally:
        shutil.rmtree(wd, ignore_errors=True)
    w = max(len(r[0]) for r in rows)
    print(f"{'figure':{w}s}  {'value':>22s}  notes")
    for name, value, note in rows:
        print(f"{name:{w}s}  {value:>22s}  {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
