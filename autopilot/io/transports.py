"""Ground-station transports: UDP out, UDP in, TCP server, each a set of MAVLink links.

A *link* is one peer conversation with its own codec (sequence numbers, parser
state, kept by :class:`autopilot.services.router.GroundServices`) and its own
requested stream rates: a UDP endpoint is one link, every
accepted TCP client is another.  Replies go to the link a request came from;
UDP replies go to the address it came from.

Endpoint URLs follow pymavlink: ``udpout:HOST:PORT`` (send to HOST:PORT, from
an optional local port), ``udpin:HOST:PORT`` (listen), ``tcpin:HOST:PORT``
(serve).  Every socket is non-blocking; ``poll`` is driven by the process's
selector.
"""
from __future__ import annotations

import errno
import socket
from dataclasses import dataclass, field


PEER_TIMEOUT_S = 10.0      # a UDP peer that has not spoken for this long stops getting streams
MAX_DATAGRAM = 1200        # frames are packed several to a datagram, whole, up to this size
TCP_BACKLOG = 1 << 18      # bytes queued for a TCP client beyond what its socket takes


class PortInUse(RuntimeError):
    pass


def _bind(sock: socket.socket, addr: tuple[str, int], what: str) -> None:
    try:
        sock.bind(addr)
    except OSError as exc:
        sock.close()
        if exc.errno in (errno.EADDRINUSE, errno.EACCES):
            raise PortInUse(f"{what}: port {addr[1]} on {addr[0]} is already in use "
                            f"(another instance? try --instance N)") from None
        raise


def parse_url(url: str) -> tuple[str, str, int]:
    """``udpout:127.0.0.1:14550`` -> ``("udpout", "127.0.0.1", 14550)``, with a clear error."""
    try:
        kind, host, port = url.split(":")
        if kind not in ("udpout", "udpin", "tcpin", "udp", "tcp"):
            raise ValueError
        kind = {"udp": "udpin", "tcp": "tcpin"}.get(kind, kind)
        return kind, host, int(port)
    except ValueError:
        raise ValueError(f"bad link URL {url!r}: want udpout:HOST:PORT, udpin:HOST:PORT or tcpin:HOST:PORT") from None


@dataclass
class Link:
    """One conversation: where to send, and who is listening.  Codecs live in the services' router."""
    link_id: str
    transport: "Transport"
    stream: bool = False                 # TCP: frames span reads
    peers: dict = field(default_factory=dict)   # UDP addr -> last wall time heard
    default_peer: tuple | None = None    # udpout target

    def targets(self, now_wall: float):
        out = [] if self.default_peer is None else [self.default_peer]
        for addr, seen in list(self.peers.items()):
            if now_wall - seen > PEER_TIMEOUT_S:
                del self.peers[addr]
            elif addr != self.default_peer:
                out.append(addr)
        return out

    outbox: dict = field(default_factory=dict)  # target -> frames waiting for flush()

    def send(self, data: bytes, addr=None, now_wall: float = 0.0) -> None:
        """Queue a frame for ``addr`` (a reply) or for every current listener (a stream or event)."""
        if self.stream:
            target = None
        elif addr is not None:
            target = addr
        elif self.peers:                       # streams to every current listener
            for target in self.targets(now_wall):
                self.outbox.setdefault(target, []).append(data)
            return
        elif self.default_peer is not None:     # udpout, nobody else heard: the common case, several a sample
            target = self.default_peer
        else:
            return
        frames = self.outbox.get(target)
        if frames is None:
            self.outbox[target] = [data]
        else:
            frames.append(data)

    def send_all(self, frames: list[bytes], now_wall: float = 0.0) -> None:
        """:meth:`send` of each of ``frames`` to the link's listeners (a tick's streams), in one go."""
        if self.stream:
            targets = (None,)
        elif self.peers:
            targets = self.targets(now_wall)
        elif self.default_peer is not None:
            targets = (self.default_peer,)
        else:
            return
        for target in targets:
            queued = self.outbox.get(target)
            if queued is None:
                self.outbox[target] = list(frames)
            else:
                queued += frames

    def flush(self) -> None:
        """Send the queued frames, several to a datagram (at most MAX_DATAGRAM bytes, whole frames); on a
        TCP link (a byte stream, no datagram to fill) all of them in one write."""
        for target, frames in self.outbox.items():
            if self.stream:
                self.transport.write(self, b"".join(frames), target)
                continue
            chunk, size = [], 0
            for f in frames:
                if chunk and size + len(f) > MAX_DATAGRAM:
                    self.transport.write(self, b"".join(chunk), target)
                    chunk, size = [], 0
                chunk.append(f)
                size += len(f)
            if chunk:
                self.transport.write(self, b"".join(chunk), target)
        self.outbox.clear()


class Transport:
    """Base: sockets that yield ``(link, datagram bytes, source address)``."""
    sockets: list

    def readable(self, sock, now_wall: float):
        raise NotImplementedError

    def write(self, link: Link, data: bytes, addr) -> None:
        raise NotImplementedError

    def links(self) -> list[Link]:
        raise NotImplementedError

    def close(self) -> None:
        for s in self.sockets:
            s.close()


class UdpTransport(Transport):
    """``udpout`` (fixed target, replies to senders too) or ``udpin`` (answer whoever speaks)."""

    def __init__(self, link_id: str, bind: tuple[str, int], target: tuple[str, int] | None,
                 sock: socket.socket | None = None):
        if sock is None:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            _bind(sock, bind, link_id)
        self.sock = sock
        self.sock.setblocking(False)
        self.sockets = [self.sock]
        self.link = Link(link_id, self, default_peer=target)
        self.tx_errors = 0

    def readable(self, sock, now_wall):
        out = []
        for _ in range(64):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:   # ICMP from a target nobody listens on
                continue
            self.link.peers[addr] = now_wall
            out.append((self.link, data, addr))
        return out

    def write(self, link, data, addr):
        try:
            self.sock.sendto(data, addr)
        except (BlockingIOError, ConnectionRefusedError, OSError):
            self.tx_errors += 1      # nobody listening yet, or the buffer is full: telemetry is lossy

    def links(self):
        return [self.link]


class TcpServerTransport(Transport):
    """``tcpin``: every accepted client is its own link (MAVProxy's ``--master tcp:...``)."""

    def __init__(self, link_id: str, bind: tuple[str, int], sock: socket.socket | None = None):
        if sock is None:
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            _bind(sock, bind, link_id)
            sock.listen(4)
        self.listener = sock
        self.listener.setblocking(False)
        self.link_id = link_id
        self.clients: dict[socket.socket, Link] = {}
        self.pending: dict[socket.socket, bytearray] = {}   # bytes a client's socket buffer did not take yet
        self.dropped = 0
        self.sockets = [self.listener]
        self.accepted: list[socket.socket] = []     # new sockets for the selector
        self.closed: list[tuple[socket.socket, str]] = []
        self._n = 0

    def readable(self, sock, now_wall):
        if sock is self.listener:
            try:
                client, _ = self.listener.accept()
            except (BlockingIOError, InterruptedError):
                return []
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._n += 1
            self.clients[client] = Link(f"{self.link_id}#{self._n}", self, stream=True)
            self.accepted.append(client)
            return []
        link = self.clients.get(sock)
        if link is None:
            return []
        try:
            data = sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            data = b""
        if not data:
            self._drop(sock)
            return []
        return [(link, data, None)]

    def _drop(self, sock):
        self.pending.pop(sock, None)
        link = self.clients.pop(sock, None)
        if link is not None:
            self.closed.append((sock, link.link_id))
        sock.close()

    def write(self, link, data, addr):
        """Queue and send; a client that does not keep up loses whole frames, never part of one."""
        for sock, l in list(self.clients.items()):
            if l is link:
                pending = self.pending.setdefault(sock, bytearray())
                if len(pending) + len(data) <= TCP_BACKLOG:
                    pending += data
                else:
                    self.dropped += 1          # slow client: drop telemetry rather than block the loops
                self._push(sock)

    def _push(self, sock) -> None:
        pending = self.pending.get(sock)
        while pending:
            try:
                n = sock.send(pending)
            except (BlockingIOError, InterruptedError):
                return                         # the rest goes with the next write
            except OSError:
                self._drop(sock)
                return
            del pending[:n]

    def links(self):
        return list(self.clients.values())

    def close(self):
        for s in list(self.clients):
            s.close()
        self.listener.close()


def open_transport(url: str, link_id: str, local_port: int | None = None, fd: int | None = None) -> Transport:
    """The transport for ``url``; ``fd``: an inherited socket, already bound (and listening, for TCP), that
    the supervisor keeps open across an autopilot reboot (``minirotor sitl``)."""
    kind, host, port = parse_url(url)
    sock = None
    if fd is not None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM if kind == "tcpin" else socket.SOCK_DGRAM,
                             fileno=fd)
    if kind == "udpout":
        return UdpTransport(link_id, (host, local_port or 0), (host, port), sock)
    if kind == "udpin":
        return UdpTransport(link_id, (host, port), None, sock)
    return TcpServerTransport(link_id, (host, port), sock)
