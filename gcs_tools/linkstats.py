"""Frames received and lost on one MAVLink link, from the senders' sequence numbers (pure; no I/O, no clock).

Every MAVLink frame carries a sequence number (0-255) that its sender counts
up by one per frame it sends on that link, and a sender is one (system,
component) pair.  A gap in one sender's numbers is frames lost on the way;
this is how QGroundControl and pymavlink count "loss".  The count is right
only if *every* frame received is fed, whatever its type: a ground station
that counted only the types it shows would call the others lost (the GUI's
link panel once showed 10-13 % loss on a loss-free loopback link in this way:
SYSTEM_TIME and AVAILABLE_MODES_MONITOR were not in its tap).
"""
from __future__ import annotations

SEQ_MOD = 256
RESTART_GAP = SEQ_MOD // 2     # a jump of half the range or more is a restarted sender (or a repeat), not loss


class LinkCounter:
    """``feed()`` every frame received; ``received``, ``lost`` and :meth:`loss_pct` add up all senders."""

    def __init__(self) -> None:
        self._last: dict[tuple[int, int], int] = {}
        self.received = 0
        self.lost = 0

    def feed(self, sender: tuple[int, int], seq: int) -> None:
        """One frame from ``sender`` = (system id, component id) with sequence number ``seq``."""
        last = self._last.get(sender)
        if last is not None:
            gap = (seq - last - 1) % SEQ_MOD
            if gap < RESTART_GAP:
                self.lost += gap
        self._last[sender] = seq
        self.received += 1

    def loss_pct(self) -> float:
        """Lost frames in percent of the frames sent (received + lost); 0 before any frame."""
        total = self.received + self.lost
        return 100.0 * self.lost / total if total else 0.0
