"""autopilot.io.transports.Link: a tick's streams queued at once (send_all) as frame-by-frame sends queue them."""
from __future__ import annotations

import pytest

from autopilot.io.transports import PEER_TIMEOUT_S, Link


def links(kind: str) -> Link:
    """The link shapes: udpout with nobody heard, udpout that heard peers (one gone quiet), udpin that
    heard one, a TCP client, and a udpin that heard nobody (no one to send to)."""
    link = Link("l", transport=None, stream=kind == "tcp",
                default_peer=("127.0.0.1", 14550) if kind.startswith("udpout") else None)
    if kind in ("udpout+peers", "udpin+peer"):
        link.peers[("127.0.0.1", 40001)] = 100.0
    if kind == "udpout+peers":
        link.peers[("127.0.0.1", 40002)] = 100.0 - PEER_TIMEOUT_S - 1.0       # stops getting streams
        link.peers[("127.0.0.1", 14550)] = 100.0                              # the default peer spoke too
    return link


@pytest.mark.parametrize("kind", ["udpout", "udpout+peers", "udpin+peer", "tcp", "udpin"])
def test_send_all_queues_what_send_queues(kind):
    one, many = links(kind), links(kind)
    for link in (one, many):
        link.send(b"reply", ("127.0.0.1", 40001), 100.0)                      # a reply queued before
    frames = [b"a", b"bb", b"ccc"]
    for f in frames:
        one.send(f, None, 100.0)
    many.send_all(frames, 100.0)
    assert many.outbox == one.outbox and many.peers == one.peers
    frames.append(b"later")                                                   # the queue is the link's own
    assert many.outbox == one.outbox
