"""Who may drive the page's server: a page that can arm a helicopter must not be drivable by another site.

Three checks, in an ASGI middleware in front of every route:

* **Host**: without a token (the loopback default) the Host header must name
  this server by a loopback name, so a hostile site re-pointing its own
  domain at 127.0.0.1 (DNS rebinding) gets nothing, not even a GET.
* **Token**: with a token (required for a non-loopback ``--http``), every
  request and WebSocket carries it: the ``X-Minirotor-Token`` header, the
  ``token`` query parameter, or the cookie the page sets on first load.
* **Origin**: a WebSocket and every state-changing request (anything but
  GET/HEAD/OPTIONS) must carry ``Origin: http://<Host>``, the page's own; a
  missing Origin is refused too (browsers always send it there).
"""
from __future__ import annotations

import hmac
import ipaddress
from http.cookies import SimpleCookie
from urllib.parse import parse_qs

TOKEN_HEADER = "x-minirotor-token"
TOKEN_COOKIE = "minirotor_token"
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def is_loopback(host: str) -> bool:
    """``127.0.0.1``, ``::1``, ``localhost``: True; any other name or address: False."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def loopback_hosts(port: int) -> frozenset[str]:
    return frozenset({f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}"})


def _headers(scope) -> dict[str, str]:
    return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}


def request_token(scope, headers: dict[str, str]) -> str | None:
    if TOKEN_HEADER in headers:
        return headers[TOKEN_HEADER]
    q = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    if q.get("token"):
        return q["token"][0]
    if "cookie" in headers:
        c = SimpleCookie()
        try:
            c.load(headers["cookie"])
        except Exception:
            return None
        if TOKEN_COOKIE in c:
            return c[TOKEN_COOKIE].value
    return None


class Guard:
    """ASGI middleware applying the three checks; refusals are 400/401/403 (a WebSocket is closed unaccepted)."""

    def __init__(self, app, *, token: str | None, allowed_hosts: frozenset[str] | None):
        self.app = app
        self.token = token
        self.allowed_hosts = allowed_hosts
        self.refused = 0

    def why_refused(self, scope) -> tuple[int, str] | None:
        h = _headers(scope)
        host = h.get("host", "")
        if self.allowed_hosts is not None and host not in self.allowed_hosts:
            return 400, f"host {host!r} is not this server"
        if self.token is not None:
            got = request_token(scope, h)
            if got is None or not hmac.compare_digest(got.encode(), self.token.encode()):
                return 401, "missing or wrong token"
        changing = scope["type"] == "websocket" or scope.get("method", "GET") not in SAFE_METHODS
        if changing:
            origin = h.get("origin")
            if origin != f"http://{host}":
                return 403, f"origin {origin!r} is not this page's (http://{host})"
        return None

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        refusal = self.why_refused(scope)
        if refusal is None:
            return await self.app(scope, receive, send)
        self.refused += 1
        code, text = refusal
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008, "reason": text[:120]})
            return
        body = ('{"ok": false, "error": %s}' % _json_str(text)).encode()
        await send({"type": "http.response.start", "status": code,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"cache-control", b"no-store")]})
        await send({"type": "http.response.body", "body": body})


def _json_str(text: str) -> str:
    import json
    return json.dumps(text)
