"""Helpers for the real-client tests: free ports, a MAVProxy driven over stdin, bounded waits.

Every process started here is ended by PID (SIGTERM, bounded wait, SIGKILL),
descendants included; nothing listens anywhere but 127.0.0.1.
"""
from __future__ import annotations

import os
import queue
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from gcs_tools.testing import end_processes


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def mavproxy_exe() -> str | None:
    """``mavproxy.py`` next to this interpreter (the venv), else on PATH."""
    here = Path(sys.executable).parent / "mavproxy.py"
    return str(here) if here.exists() else shutil.which("mavproxy.py")


def end_process(p: subprocess.Popen, term_wait_s: float = 5.0) -> None:
    """SIGTERM, bounded wait, SIGKILL, by PID; then any descendant that outlived it."""
    end_processes([p], term_wait_s)


class MavProxy:
    """MAVProxy 1.8.x as a subprocess, driven line by line on its stdin (its interactive shell reads a pipe).

    ``--non-interactive`` ignores stdin and ``--cmd`` runs before the link is up,
    so the test speaks to the shell instead: :meth:`cmd` writes a line,
    :meth:`expect` waits (bounded, wall) for a regular expression in its output.
    """

    def __init__(self, master: str, state_dir: Path, modules: str = "log,wp,param,arm,mode,cmdlong,misc,ftp"):
        exe = mavproxy_exe()
        if exe is None:
            raise FileNotFoundError("mavproxy.py")
        self.state_dir = Path(state_dir)
        self.state_dir.mkdir(parents=True, exist_ok=True)
        self.proc = subprocess.Popen(
            [sys.executable, exe, "--master", master, "--state-basedir", str(self.state_dir),
             "--default-modules", modules],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
            cwd=str(self.state_dir), env=dict(os.environ, PYTHONUNBUFFERED="1"))
        self.lines: list[str] = []
        self._q: queue.Queue = queue.Queue()
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._pos = 0

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._lock:
                self.lines.append(line.rstrip("\n"))
        self._q.put(None)

    def cmd(self, line: str) -> None:
        with self._lock:
            self._pos = len(self.lines)          # expect() looks at output from here on
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout_s: float = 10.0, since_start: bool = False) -> re.Match:
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        start = 0 if since_start else self._pos
        while True:
            with self._lock:
                for line in self.lines[start:]:
                    m = rx.search(line)
                    if m:
                        return m
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise AssertionError(f"MAVProxy: no {pattern!r} within {timeout_s:g} s; last output:\n"
                                     + "\n".join(self.output()[-25:]))
            time.sleep(0.05)

    def ask_until(self, line: str, pattern: str, want, timeout_s: float = 10.0) -> re.Match:
        """Send ``line`` again (bounded, wall) until the first group of ``pattern`` in its answer is ``want``.

        For a value MAVProxy caches from PARAM_VALUE: under load it can answer a
        command from its cache before it has read the echo that another client
        has already seen.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            self.cmd(line)
            m = self.expect(pattern, max(0.5, deadline - time.monotonic()))
            if type(want)(m.group(1)) == want or time.monotonic() > deadline:
                return m

    def output(self) -> list[str]:
        with self._lock:
            return list(self.lines)

    def close(self) -> None:
        try:
            if self.proc.poll() is None:
                self.proc.stdin.write("exit\n")
                self.proc.stdin.flush()
                self.proc.stdin.close()
                self.proc.wait(5.0)
        except (OSError, subprocess.TimeoutExpired, ValueError):
            pass
        end_process(self.proc)
        self._reader.join(2.0)


class UdpRelay:
    """A UDP relay between the autopilot's ``--gcs udpout:127.0.0.1:PORT`` and a client listening on ``client_port``.

    One socket bound to :attr:`port` (give it to the autopilot): datagrams from
    the autopilot go to the client, datagrams from the client go back to the
    autopilot's address.  ``drop`` is the probability (seeded RNG) that a
    datagram is lost, in either direction; ``tap(direction, data)`` sees every
    datagram before the drop decision (``"up"`` = client -> vehicle).
    """

    def __init__(self, client_port: int, drop: float = 0.0, seed: int = 1, tap=None):
        import random
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.client = ("127.0.0.1", client_port)
        self.vehicle = None
        self.drop = drop
        self.rng = random.Random(seed)
        self.tap = tap
        self.passed = {"up": 0, "down": 0}
        self.dropped = {"up": 0, "down": 0}
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except (socket.timeout, BlockingIOError):
                continue
            except OSError:
                break
            up = addr[1] == self.client[1]
            if not up:
                self.vehicle = addr
            d = "up" if up else "down"
            if self.tap is not None:
                self.tap(d, data)
            if self.rng.random() < self.drop:
                self.dropped[d] += 1
                continue
            dest = self.vehicle if up else self.client
            if dest is not None:
                try:
                    self.sock.sendto(data, dest)
                    self.passed[d] += 1
                except OSError:
                    pass

    def close(self) -> None:
        self._stop.set()
        self._t.join(2.0)
        self.sock.close()


class RawGcs:
    """A bare pymavlink ground station (no reader thread, no automatic heartbeats): it sends only what it is told.

    ``url`` as pymavlink takes it (``udpin:127.0.0.1:PORT``: listen where the
    vehicle's ``--gcs udpout`` link sends).  Every wait is bounded in wall time.
    """

    def __init__(self, url: str, system_id: int = 250, component_id: int = 190):
        from link.mavlink import mavutil
        self.conn = mavutil.mavlink_connection(url, source_system=system_id, source_component=component_id)
        self.conn.mav.robust_parsing = True
        self.mav = self.conn.mav
        from link.mavlink import mavlink
        self.M = mavlink

    def recv(self, types, timeout_s: float, pred=lambda m: True):
        """The next message of one of ``types`` (from system 1) that satisfies ``pred``, or None."""
        types = {types} if isinstance(types, str) else set(types)
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.conn.recv_match(blocking=True, timeout=min(left, 0.05))
            if m is None:
                continue
            if m.get_type() in types and m.get_srcSystem() == 1 and pred(m):
                return m

    def wait_vehicle(self, timeout_s: float = 20.0) -> None:
        if self.recv("HEARTBEAT", timeout_s) is None:
            raise AssertionError(f"no HEARTBEAT within {timeout_s:g} s")

    def heartbeat(self) -> None:
        M = self.M
        self.mav.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE, 3))

    def param_set(self, name: str, value: float, timeout_s: float = 0.3, tries: int = 30) -> float:
        M = self.M
        for _ in range(tries):
            self.mav.send(M.MAVLink_param_set_message(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32))
            m = self.recv("PARAM_VALUE", timeout_s, lambda m: m.param_id == name)
            if m is not None:
                return m.param_value
        raise AssertionError(f"PARAM_SET {name}: no echo in {tries} tries")

    def param_list(self, timeout_s: float = 20.0, quiet_s: float = 0.3) -> dict[int, tuple[str, float]]:
        """PARAM_REQUEST_LIST, then re-read missing indexes one by one (what QGC does on a lossy link)."""
        M = self.M
        got: dict[int, tuple[str, float]] = {}
        count = None
        deadline = time.monotonic() + timeout_s
        self.mav.send(M.MAVLink_param_request_list_message(1, 1))
        while count is None or len(got) < count:
            if time.monotonic() > deadline:
                raise AssertionError(f"parameter list incomplete: {len(got)} of {count}")
            m = self.recv("PARAM_VALUE", quiet_s)
            if m is not None:
                count = m.param_count
                got[m.param_index] = (m.param_id, m.param_value)
                continue
            if count is None:
                self.mav.send(M.MAVLink_param_request_list_message(1, 1))
            else:
                for i in [i for i in range(count) if i not in got][:16]:
                    self.mav.send(M.MAVLink_param_request_read_message(1, 1, b"", i))
        return got

    def mission_upload(self, items: list, timeout_s: float = 20.0, quiet_s: float = 0.3) -> int:
        """Upload MISSION_ITEM_INT ``items`` (answering either request kind); return the final MISSION_ACK type.

        On silence it re-sends what it sent last (the COUNT, or the last item,
        which the vehicle answers with its ACK again if the ACK was lost).
        """
        M = self.M
        n = len(items)
        last = M.MAVLink_mission_count_message(1, 1, n, 0)
        self.mav.send(last)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.recv(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), quiet_s)
            if m is None:
                self.mav.send(last)
                continue
            if m.get_type() == "MISSION_ACK":
                return m.type
            last = items[m.seq]
            self.mav.send(last)
        raise AssertionError("mission upload: no final MISSION_ACK")

    def mission_download(self, timeout_s: float = 20.0, quiet_s: float = 0.3) -> list:
        M = self.M
        deadline = time.monotonic() + timeout_s
        count = None
        while count is None:
            if time.monotonic() > deadline:
                raise AssertionError("mission download: no MISSION_COUNT")
            self.mav.send(M.MAVLink_mission_request_list_message(1, 1, 0))
            m = self.recv("MISSION_COUNT", quiet_s)
            count = None if m is None else m.count
        got = []
        while len(got) < count:
            if time.monotonic() > deadline:
                raise AssertionError(f"mission download: {len(got)} of {count}")
            self.mav.send(M.MAVLink_mission_request_int_message(1, 1, len(got), 0))
            m = self.recv("MISSION_ITEM_INT", quiet_s, lambda m: m.seq == len(got))
            if m is not None:
                got.append(m)
        self.mav.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, 0))
        return got

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:
            pass


def mission_items_int(n: int, lat: float = 34.7107, lon: float = -86.7505, alt: float = 4.0) -> list:
    """``n`` NAV_WAYPOINT MISSION_ITEM_INT messages near home (GLOBAL_RELATIVE_ALT_INT), alt rising by 0.1 m."""
    from link.mavlink import mavlink as M
    return [M.MAVLink_mission_item_int_message(1, 1, i, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 16, 0, 1,
                                               0.0, 1.0, 0.0, float("nan"), int((lat + 1e-5 * i) * 1e7),
                                               int(lon * 1e7), alt + 0.1 * i, 0) for i in range(n)]
