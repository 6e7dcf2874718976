"""gcs_tools.linkstats: frames lost on a link, from each sender's MAVLink sequence numbers."""
from __future__ import annotations

import math

from gcs_tools.linkstats import LinkCounter


def test_counter_counts_gaps_per_sender_across_the_wrap():
    c = LinkCounter()
    for seq in (250, 251, 252, 255, 0, 1):            # 253, 254 lost; the numbers wrap at 256
        c.feed((1, 1), seq)
    for seq in (7, 8, 10):                            # another component counts its own numbers: 9 lost
        c.feed((1, 191), seq)
    assert (c.received, c.lost) == (9, 3) and math.isclose(c.loss_pct(), 100 * 3 / 12)


def test_counter_takes_a_restart_or_a_repeat_for_no_loss():
    c = LinkCounter()
    for seq in (100, 101, 3, 4, 4):                   # the sender restarted at 3, then one frame came twice
        c.feed((1, 1), seq)
    assert (c.received, c.lost) == (5, 0) and c.loss_pct() == 0.0
