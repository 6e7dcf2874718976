"""The script lockstep: a ground station holds simulated time while it decides (sans I/O).

Why: in lockstep the plant's trajectory depends only on the seed and on the
commands, but a ground-station command lands at a simulated time that depends
on wall-clock timing (at x35 a few milliseconds are a tenth of a simulated
second).  A script that says *when*, in simulated time, it acts makes the
whole flight repeatable.

Protocol (MAV_CMD_USER_1 = ``MAV_CMD_SIM_RUN_UNTIL`` here), in COMMAND_INT
(``x``) or COMMAND_LONG (``param5``): run until simulated time ``x``
milliseconds since boot, then hold.

* ``x >= 0``: the autopilot answers COMMAND_ACK IN_PROGRESS at once, processes
  every plant sample stamped ``<= x`` ms and no later one (the plant, in
  lockstep, waits for the replies it does not get), and then sends the final
  COMMAND_ACK ACCEPTED with ``result_param2`` = the held time in ms.  Every
  telemetry message of the samples up to ``x`` went out before that ACK, on
  the same link, so the script decides on complete telemetry.  While held,
  ground-station messages are still handled, at the held time.
* ``x`` = INT32_MAX or negative: release (run freely again), ACCEPTED.

The I/O edge asks :meth:`SimHold.admits` before it processes a sample and
:meth:`SimHold.due` after every sample and every ground-station datagram.
"""
from __future__ import annotations

from link.mavlink import mavlink

from .base import Peer

MAV_CMD_SIM_RUN_UNTIL = mavlink.MAV_CMD_USER_1
INT32_MAX = 2**31 - 1


class SimHold:
    """Where simulated time may run to, and who waits to hear that it got there."""

    def __init__(self, held: bool = False):
        self.until_us: int | None = 0 if held else None   # None: no hold
        self.waiter: Peer | None = None

    @property
    def active(self) -> bool:
        return self.until_us is not None

    def command(self, x: float, peer: Peer) -> int:
        """Handle MAV_CMD_SIM_RUN_UNTIL; return the MAV_RESULT of the immediate COMMAND_ACK."""
        if x != x:                              # NaN: not a time
            return mavlink.MAV_RESULT_DENIED
        x = int(x)
        if x < 0 or x >= INT32_MAX:
            self.until_us, self.waiter = None, None
            return mavlink.MAV_RESULT_ACCEPTED
        self.until_us, self.waiter = x * 1000, peer
        return mavlink.MAV_RESULT_IN_PROGRESS

    def admits(self, t_us: int) -> bool:
        """May the sample stamped ``t_us`` be processed now?"""
        return self.until_us is None or t_us <= self.until_us

    def holding(self, next_t_us: int) -> bool:
        """True while the next sample (stamped ``next_t_us``) must wait."""
        return self.until_us is not None and next_t_us > self.until_us

    def due(self, t_us: int, next_t_us: int) -> list:
        """The final ACK, once every sample up to the hold is processed (``(peer, msg)`` pairs)."""
        if self.waiter is None or not self.holding(next_t_us):
            return []
        peer, self.waiter = self.waiter, None
        return [(peer, mavlink.MAVLink_command_ack_message(MAV_CMD_SIM_RUN_UNTIL, mavlink.MAV_RESULT_ACCEPTED, 0,
                                                           int(t_us // 1000), peer.system_id, peer.component_id))]
