"""The autopilot's side of the HIL link (link/hil.py): announce, receive samples, answer each once.

The plant binds its port; the autopilot sends there from an ephemeral port, connected to the
plant's (so only the plant's datagrams come in).
Until samples flow, a HEARTBEAT every ``ANNOUNCE_S`` (wall) tells the plant
where the autopilot is.  Every HIL_SENSOR gets exactly one HIL_ACTUATOR_CONTROLS;
a repeated sample (the plant re-sends what it thinks was lost) gets the cached
reply again, at once, so the plant's trajectory never depends on timing.  A
datagram may hold several samples (link/hil.py, "Datagrams"): the replies to
the new samples one :meth:`PlantLink.receive` read go back together in one
datagram (:meth:`PlantLink.flush`).

A sample from before the cached replies cannot be a re-send: it comes from a
new plant whose clock started again (a restarted ``minirotor plant`` on the
same port).  :attr:`PlantLink.restarted` then holds ``(last t_us, new t_us)``
and nothing more is returned: everything the autopilot keeps hangs on the old
clock, so the process stops (autopilot/process.py).
"""
from __future__ import annotations

import socket
from collections import OrderedDict, deque

from link import hil
from link.hil_codec import HIL_SENSOR, HilCodec
from link.mavlink import mavlink, new_codec

ANNOUNCE_S = 0.5
REPLY_CACHE = 16


class PlantLink:
    def __init__(self, plant_addr: tuple[str, int], system_id: int):
        self.plant_addr = plant_addr
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.connect(plant_addr)        # only the plant's datagrams come in; send() takes no address
        self.sock.setblocking(False)
        self.codec = new_codec(system_id, 1)
        self.wire = HilCodec(self.codec)     # struct codec for the HIL frames, pymavlink for the rest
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
            self._send(self.wire.pack(hb))

    def _send(self, data: bytes) -> None:
        try:
            self.sock.send(data)
        except (BlockingIOError, ConnectionRefusedError, OSError):
            pass   # plant not there (yet): the announce loop keeps trying

    def receive(self, now_wall: float, datagrams: int = 256) -> list:
        """Read up to ``datagrams`` datagrams (or until the socket is dry); return the new messages in order
        (:meth:`link.hil_codec.HilCodec.parse`: HIL_SENSOR a ``hil.SensorSample``, HIL_GPS a
        ``hil.GpsSample``, SIM_STATE and anything else a pymavlink message).

        Repeated samples are answered here from the cache and not returned.
        """
        out = []
        recv, parse, replies = self.sock.recv, self.wire.parse, self.replies
        for _ in range(datagrams):
            try:
                data = recv(65535)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue
            msgs, bad = parse(data)
            self.rx_bad += bad
            if msgs:
                self.last_rx_wall = now_wall
            for kind, item in msgs:
                if kind == HIL_SENSOR:
                    t = item.t_us
                    if t in replies:
                        self.duplicates += 1
                        self._send(replies[t])
                        continue
                    if t <= self.last_t_us:
                        if not self.replies or t < next(iter(self.replies)):
                            self.restarted = (self.last_t_us, t)
                            return out
                        self.stale += 1
                        continue
                out.append(item)
        return out

    def reply(self, cmd: hil.ActuatorCommand) -> None:
        """Queue the answer to one sample; :meth:`flush` sends what a batch of samples produced."""
        data = self.wire.actuators(cmd)
        self.replies[cmd.t_us] = data
        if len(self.replies) > REPLY_CACHE:
            self.replies.popitem(last=False)
        if cmd.t_us > self.last_t_us:
            self.last_t_us = cmd.t_us
        self._pending.append(data)

    def flush(self) -> None:
        """One datagram for all queued replies (the plant parses every frame in it, in order)."""
        if self._pending:
            self._send(b"".join(self._pending))
            self._pending.clear()

    def close(self) -> None:
        self.sock.close()


class HeldSamples:
    """Plant messages the script lockstep (services/hold.py) keeps back: in order, each sample once.

    While a ground-station script holds simulated time, the plant's next
    samples (up to its pipeline depth, re-sent every so often) wait here.
    """

    RESTART_US = 500_000

    def __init__(self):
        self.queue: deque = deque()
        self.last_t_us = -1          # newest HIL_SENSOR queued

    def gate(self, msgs, admits) -> list:
        """Queue ``msgs`` (dropping repeats of a queued sample and what came with it); return what ``admits``."""
        skip = False
        for m in msgs:
            if m.get_type() == "HIL_SENSOR":
                t = m.time_usec
                if t + self.RESTART_US < self.last_t_us:      # the plant started over
                    self.queue.clear()
                    self.last_t_us = -1
                skip = t <= self.last_t_us
                if not skip:
                    self.last_t_us = t
            if not skip:
                self.queue.append(m)
        out = []
        q = self.queue
        while q and not (q[0].get_type() == "HIL_SENSOR" and not admits(q[0].time_usec)):
            out.append(q.popleft())
        return out
