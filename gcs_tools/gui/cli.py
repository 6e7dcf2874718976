"""``minirotor gui [--connect URL] [--http HOST:PORT]``: the report's ground-station GUI as a local web page.

Defaults (interfaces.md section 10): ``--connect udpin:127.0.0.1:14550``,
``--http 127.0.0.1:8080``.  A non-loopback ``--http`` gets a token, printed
at start, that every request and WebSocket must carry.  Ctrl-C stops it.
"""
from __future__ import annotations

import argparse
import asyncio
import secrets
import socket
import sys

from ..errors import NoVehicle
from ..vehicle import DEFAULT_URL

DEFAULT_HTTP = "127.0.0.1:8080"


def parse_http(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise argparse.ArgumentTypeError(f"--http wants HOST:PORT, not {text!r}")
    try:
        p = int(port)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--http port {port!r} is not a number") from None
    if not 0 <= p <= 65535:
        raise argparse.ArgumentTypeError(f"--http port {p} is outside 0 .. 65535")
    return host.strip("[]"), p


def token_for(host: str, given: str | None) -> str | None:
    """The token requests must carry: ``given``; else none on loopback; else a random one (printed at start)."""
    from .security import is_loopback
    if given:
        return given
    return None if is_loopback(host) else secrets.token_urlsafe(18)


def build_parser(prog: str = "minirotor gui") -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description="The ground-station GUI (live sensors, calibration, "
                                 "gains, waypoints) as a local web page, spoken to the vehicle over MAVLink.")
    ap.add_argument("--connect", default=DEFAULT_URL, metavar="URL",
                    help=f"the vehicle's MAVLink link, pymavlink style (default {DEFAULT_URL})")
    ap.add_argument("--http", default=DEFAULT_HTTP, type=parse_http, metavar="HOST:PORT",
                    help=f"where the page is served (default {DEFAULT_HTTP}; port 0 = any free port)")
    ap.add_argument("--system", type=int, default=None, metavar="N", help="only this system id (default: the first)")
    ap.add_argument("--token", default=None, help="require this token even on loopback (a non-loopback --http "
                    "always gets one; by default a random one, printed)")
    return ap


def main(argv: list[str] | None = None, prog: str = "minirotor gui") -> int:
    args = build_parser(prog).parse_args(argv)
    import uvicorn

    from .bridge import Bridge
    from .security import is_loopback, loopback_hosts
    from .server import create_app

    host, port = args.http
    loopback = is_loopback(host)
    token = token_for(host, args.token)
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as e:
        print(f"{prog}: cannot listen on {host}:{port}: {e.strerror or e}"
              + (" (another minirotor gui? try --http 127.0.0.1:0)" if port else ""), file=sys.stderr)
        return 2
    sock.listen(128)                       # connections queue from now on: the URL printed below works at once
    port = sock.getsockname()[1]
    bridge = Bridge(args.connect, target_system=args.system)
    try:
        bridge.open()
    except NoVehicle as e:
        sock.close()
        print(f"{prog}: {e}", file=sys.stderr)
        return 3
    shown = f"[{host}]" if family == socket.AF_INET6 else host
    app = create_app(bridge, token=token, allowed_hosts=loopback_hosts(port) if loopback and token is None else None)
    url = f"http://{shown}:{port}/" + (f"?token={token}" if token else "")
    print(f"minirotor gui: listening on {url} (vehicle link {args.connect})", flush=True)
    if token:
        print(f"minirotor gui: token {token} (needed on every request; the link above carries it)", flush=True)
    config = uvicorn.Config(app, log_level="warning", ws="websockets-sansio", lifespan="on")
    server = uvicorn.Server(config)
    try:
        asyncio.run(server.serve(sockets=[sock]))
    except KeyboardInterrupt:
        return 130
    finally:
        bridge.close()
        sock.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
