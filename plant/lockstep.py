"""The plant's side of the pipelined lockstep HIL protocol (link/hil.py), sans I/O.

:class:`HilServer` holds the helicopter, the replies received and the samples
sent but not yet answered.  It never touches a socket or a clock: the process
(plant.process) feeds it datagrams and asks it for the next one to send.

Rule (link.hil docstring): integrating from ``t_n`` to ``t_{n+1}`` needs the
reply to sample ``n - latency``; before that reply exists the plant waits.
For ``n - latency < 1`` the initial command (disarmed, centred, throttle 0)
acts.  So up to ``latency`` samples are in flight and plant and autopilot
run in parallel; the trajectory depends on the seed and commands only.

Packing (link.hil docstring, "Datagrams"): in lockstep the samples go out
``batch`` to a datagram, samples ``(j-1)*batch + 1 .. j*batch`` in datagram
``j``, whatever the timing, so the bytes on the wire are as deterministic as the
trajectory.  With ``batch <= latency + 1`` every reply a datagram's samples
need belongs to an earlier datagram: the plant never waits on a sample it has
not sent.
"""
from __future__ import annotations

from dataclasses import dataclass

from link import hil
from link.hil_codec import HIL_ACTUATOR_CONTROLS, HilCodec
from link.mavlink import mavlink


@dataclass
class Counters:
    samples: int = 0
    replies: int = 0
    duplicates: int = 0
    malformed: int = 0
    unexpected: int = 0
    stale: int = 0
    resent: int = 0


class HilServer:
    """Pipelined lockstep state machine around a :class:`plant.model.Helicopter`."""

    def __init__(self, heli, codec, latency: int = hil.DEFAULT_LATENCY_SAMPLES,
                 truth_rate_hz: float = hil.DEFAULT_TRUTH_RATE_HZ, lockstep: bool = True, batch: int = 1):
        self.heli = heli
        self.codec = codec
        self.wire = HilCodec(codec)          # struct codec for the HIL frames, pymavlink for the rest
        self.latency = int(latency)
        self.lockstep = lockstep
        self.batch = int(batch) if lockstep else 1      # samples per datagram
        if not 1 <= self.batch <= self.latency + 1:
            raise ValueError(f"batch {batch}: want 1 .. latency + 1 = {self.latency + 1} samples per datagram")
        self._chunk: list[bytes] = []        # frames of the samples of the datagram being filled
        self.truth_every = max(1, int(round(heli.rate_hz / truth_rate_hz)))
        self.n = heli.k                      # samples produced so far
        self.replies: dict[int, hil.ActuatorCommand] = {}
        self.outbox: dict[int, bytes] = {}   # sample index -> the datagram it went in, until answered
        self.latest = hil.INITIAL_COMMAND    # free-running: the newest command
        self.latest_k = 0
        self.count = Counters()
        self.events: list[str] = []          # one-line notices for the process to print
        self._crash_told = False

    # ---------------------------------------------------------------- input
    def k_of(self, t_us: int) -> int | None:
        k = int(round(t_us * self.heli.rate_hz / 1e6))
        return k if k >= 1 and hil.sample_time_us(k, self.heli.rate_hz) == t_us else None

    def on_datagram(self, data: bytes) -> str | None:
        """Decode one datagram from the autopilot; bad or unexpected data is counted, never raised.

        Returns ``"heartbeat"`` if it held a HEARTBEAT (its sender becomes the
        autopilot), ``"actuators"`` if it held HIL_ACTUATOR_CONTROLS, else None.
        """
        msgs, bad = self.wire.parse(data)
        self.count.malformed += bad if (msgs or bad) else 1     # a truncated frame decodes to nothing
        seen = None
        for kind, m in msgs:
            if kind == HIL_ACTUATOR_CONTROLS:
                self._on_actuators(m)
                seen = seen or "actuators"
            elif kind == "HEARTBEAT":
                seen = "heartbeat"
            else:
                self.count.unexpected += 1
        return seen

    def _on_actuators(self, cmd: hil.ActuatorCommand) -> None:
        k = self.k_of(cmd.t_us)
        if k is None or k > self.n:
            self.count.stale += 1
            return
        if k in self.replies or k < self.n - self.latency:
            self.count.duplicates += 1
            return
        self.replies[k] = cmd
        self.outbox.pop(k, None)
        self.count.replies += 1
        if k > self.latest_k:
            self.latest_k, self.latest = k, cmd

    # ---------------------------------------------------------------- stepping
    def needed(self) -> int:
        """Index of the reply the next step needs (< 1: the initial command)."""
        return self.n - self.latency

    def can_step(self) -> bool:
        if not self.lockstep:
            return True
        k = self.needed()
        return k < 1 or k in self.replies

    def step(self) -> bytes | None:
        """Advance one sample; return the datagram to send now, or None while the datagram fills.

        A sample's frames are HIL_SENSOR [+ HIL_GPS] [+ SIM_STATE] [+ STATUSTEXT];
        the datagram holds the frames of ``batch`` samples in order (one sample
        when free-running).
        """
        k = self.needed()
        if self.lockstep:
            cmd = hil.INITIAL_COMMAND if k < 1 else self.replies.pop(k)
        else:
            cmd = self.latest
        if len(self.replies) > self.latency:      # (lockstep keeps only replies >= k: nothing to drop)
            for old in [j for j in self.replies if j < k]:
                del self.replies[old]
        heli = self.heli
        send_truth = (heli.k + 1) % self.truth_every == 0
        sample, gps, truth = heli.step(cmd, send_truth)
        self.n = heli.k
        w = self.wire
        buf = w.sensor(sample)
        if gps is not None:
            buf += w.gps(gps)
        if send_truth:
            buf += w.truth(truth)
        if heli.crashed and not self._crash_told:
            self._crash_told = True
            why = f"plant: CRASH: {heli.crash_reason}"
            self.events.append(f"{why} at t={heli.t_us / 1e6:.2f} s")
            buf += w.pack(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_CRITICAL, why[:50].encode(), 0, 0))
        self.count.samples += 1
        if not self.lockstep:
            return buf
        self._chunk.append(buf)
        return None if self.n % self.batch else self.flush()

    def flush(self) -> bytes | None:
        """The datagram of the samples stepped since the last one (None if there are none): at a full
        ``batch`` from :meth:`step`, or when the plant stops part-way through one."""
        chunk, outbox, n = self._chunk, self.outbox, self.n
        if len(chunk) == 1:
            buf = outbox[n] = chunk[0]
        elif chunk:
            buf = b"".join(chunk)
            for j in range(n - len(chunk) + 1, n + 1):
                outbox[j] = buf
        else:
            return None
        chunk.clear()
        if len(outbox) > self.latency + self.batch:
            for old in [j for j in self.outbox if j <= self.n - self.latency - 1]:   # answered, by the rule
                del self.outbox[old]
        return buf

    def unanswered(self) -> list[bytes]:
        """The datagrams sent with a sample still unanswered, oldest first, as they were sent (to re-send)."""
        out: list[bytes] = []
        for j in sorted(self.outbox):
            buf = self.outbox[j]
            if not out or out[-1] is not buf:
                out.append(buf)
        return out
