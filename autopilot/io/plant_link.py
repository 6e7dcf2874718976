"""The autopilot's side of the HIL link (link/hil.py): announce, receive samples, answer each once.

The plant binds its port; the autopilot sends there from an ephemeral port.
Until samples flow, a HEARTBEAT every ``ANNOUNCE_S`` (wall) tells the plant
where the autopilot is.  Every HIL_SENSOR gets exactly one HIL_ACTUATOR_CONTROLS;
a repeated sample (the plant re-sends what it thinks was lost) gets the cached
reply again, so the plant's trajectory never depends on timing.

A sample from before the cached replies cannot be a re-send: it comes from a
new plant whose clock started again (a restarted ``minirotor plant`` on the
same port).  :attr:`PlantLink.restarted` then holds ``(last t_us, new t_us)``
and nothing more is returned: everything the autopilot keeps hangs on the old
clock, so the process stops (autopilot/process.py).
"""
from __future__ import annotations

import socket
from collections import OrderedDict

from link import hil
from link.mavlink import mavlink, new_codec, parse_datagram

ANNOUNCE_S = 0.5
REPLY_CACHE = 16


class PlantLink:
    def __init__(self, plant_addr: tuple[str, int], system_id: int):
        self.plant_addr = plant_addr
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.codec = new_codec(system_id, 1)
        self.replies: OrderedDict[int, bytes] = OrderedDict()
        self.last_t_us = -1
        self.last_rx_wall = None
        self._last_announce = -1e9
        self.rx_bad = 0
        self.duplicates = 0
        self.stale = 0
        self.restarted: tuple[int, int] | None = None
        self._pending: list[bytes] = []

    def announce(self, now_wall: float) -> None:
        """HEARTBEAT to the plant while no samples arrive (first contact, plant restart)."""
        quiet = self.last_rx_wall is None or now_wall - self.last_rx_wall > ANNOUNCE_S
        if quiet and now_wall - self._last_announce >= ANNOUNCE_S:
            self._last_announce = now_wall
            hb = mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_HELICOPTER, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, mavlink.MAV_STATE_ACTIVE, 3)
            self._send(hb.pack(self.codec))

    def _send(self, data: bytes) -> None:
        try:
            self.sock.sendto(data, self.plant_addr)
        except (BlockingIOError, ConnectionRefusedError, OSError):
            pass   # plant not there (yet): the announce loop keeps trying

    def receive(self, now_wall: float) -> list:
        """Drain the socket; return the new messages in order.

        Repeated samples are answered here from the cache and not returned.
        """
        out = []
        for _ in range(256):
            try:
                data = self.sock.recv(65535)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue
            msgs, bad = parse_datagram(self.codec, data)
            self.rx_bad += bad
            for m in msgs:
                self.last_rx_wall = now_wall
                if m.get_type() == "HIL_SENSOR":
                    t = m.time_usec
                    if t in self.replies:
                        self.duplicates += 1
                        self._send(self.replies[t])
                        continue
                    if t <= self.last_t_us:
                        if not self.replies or t < next(iter(self.replies)):
                            self.restarted = (self.last_t_us, t)
                            return out
                        self.stale += 1
                        continue
                out.append(m)
        return out

    def reply(self, cmd: hil.ActuatorCommand) -> None:
        """Queue the answer to one sample; :meth:`flush` sends what a batch of samples produced."""
        data = hil.encode_actuators(cmd).pack(self.codec)
        self.replies[cmd.t_us] = data
        while len(self.replies) > REPLY_CACHE:
            self.replies.popitem(last=False)
        self.last_t_us = max(self.last_t_us, cmd.t_us)
        self._pending.append(data)

    def flush(self) -> None:
        """One datagram for all queued replies (the plant parses every frame in it, in order)."""
        if self._pending:
            self._send(b"".join(self._pending))
            self._pending.clear()

    def close(self) -> None:
        self.sock.close()
