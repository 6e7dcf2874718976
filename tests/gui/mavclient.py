"""An independent MAVLink client for the GUI tests: raw pymavlink, none of gcs_tools.

It checks what the page did from outside, as a second ground station would:
the parameter the vehicle now holds, the mission it now has, its armed state,
and when each ATTITUDE arrived (for the page's telemetry latency).
"""
from __future__ import annotations

import collections
import threading
import time

from link.mavlink import mavlink, mavutil


class MavClient:
    def __init__(self, port: int):
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=250,
                                               source_component=191)
        self.cond = threading.Condition()
        self.queue: collections.deque = collections.deque(maxlen=5000)
        self.attitude_wall: dict[int, float] = {}        # time_boot_ms -> wall arrival (time.time())
        self.latest: dict[str, object] = {}
        self.system = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                m = self.conn.recv_match(blocking=True, timeout=0.05)
            except OSError:
                continue
            if m is None or m.get_type() == "BAD_DATA":
                continue
            now = time.time()
            with self.cond:
                if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and self.system is None:
                    self.system = m.get_srcSystem()
                if m.get_type() == "ATTITUDE":
                    self.attitude_wall[m.time_boot_ms] = now
                    if len(self.attitude_wall) > 20000:
                        for k in list(self.attitude_wall)[:5000]:
                            del self.attitude_wall[k]
                self.latest[m.get_type()] = m
                self.queue.append(m)
                self.cond.notify_all()

    def close(self):
        self._stop.set()
        self._thread.join(2.0)
        self.conn.close()

    def wait(self, match, timeout_s: float = 3.0):
        """The next message (from now on) for which ``match(m)`` is true, or None after ``timeout_s`` wall."""
        deadline = time.monotonic() + timeout_s
        with self.cond:
            self.queue.clear()
            while True:
                while self.queue:
                    m = self.queue.popleft()
                    if match(m):
                        return m
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.cond.wait(left)

    def wait_connected(self, timeout_s: float = 10.0) -> int:
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while self.system is None and time.monotonic() < deadline:
                self.cond.wait(0.1)
        assert self.system is not None, "the independent client heard no vehicle"
        return self.system

    def send(self, msg):
        self.conn.mav.send(msg)

    def stream(self, msg_id: int, hz: float) -> None:
        """SET_MESSAGE_INTERVAL on this client's own link."""
        self.send(mavlink.MAVLink_command_long_message(self.system, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                       msg_id, 1e6 / hz, 0, 0, 0, 0, 0))

    def param(self, name: str) -> float:
        """PARAM_REQUEST_READ by name, three tries; the vehicle's value."""
        for _ in range(3):
            with self.cond:
                self.queue.clear()
            self.send(mavlink.MAVLink_param_request_read_message(self.system, 1, name.encode(), -1))
            m = self.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id.rstrip("\x00") == name, 1.0)
            if m is not None:
                return float(m.param_value)
        raise AssertionError(f"no PARAM_VALUE for {name}")

    def mission(self) -> list:
        """The vehicle's mission items (MISSION_ITEM_INT), downloaded with the plain protocol."""
        def count():
            self.send(mavlink.MAVLink_mission_request_list_message(self.system, 1, 0))
            return self.wait(lambda m: m.get_type() == "MISSION_COUNT", 1.0)
        c = count() or count() or count()
        assert c is not None, "no MISSION_COUNT"
        items = []
        for seq in range(c.count):
            for _ in range(3):
                self.send(mavlink.MAVLink_mission_request_int_message(self.system, 1, seq, 0))
                m = self.wait(lambda m, s=seq: m.get_type() == "MISSION_ITEM_INT" and m.seq == s, 1.0)
                if m is not None:
                    items.append(m)
                    break
            else:
                raise AssertionError(f"mission item {seq} not sent")
        self.send(mavlink.MAVLink_mission_ack_message(self.system, 1, 0, 0))
        return items

    @property
    def armed(self) -> bool | None:
        hb = self.latest.get("HEARTBEAT")
        return None if hb is None else bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
