"""The GUI's ASGI app (Starlette): the page, its REST calls, and one WebSocket of telemetry per page.

| route | |
|---|---|
| ``GET /`` | the page (``static/index.html``; the token, when one is needed, goes into a meta tag and a cookie) |
| ``GET /static/...`` | the page's JavaScript, CSS and uPlot, shipped in the package (held in memory) |
| ``WS /ws`` | server -> page: ``hello``, then frames ~30/s and events (``param``, ``params``, ``mission``, ``statustext``) |
| ``GET /api/params``, ``POST /api/params/{name}`` ``{"value": x}`` | the parameter list; a PARAM_SET whose answer carries the echo |
| ``GET /api/mission[?refresh=1]``, ``PUT /api/mission`` ``{"items": [...]}`` | the vehicle's mission; an upload (in flight too) |
| ``POST /api/command/{action}`` | arm, disarm, takeoff ``{"alt_ft"}``, land, rtl, mode ``{"mode"}``, mission-start, calibrate-gyro/mag/level |

Every route sits behind :class:`gcs_tools.gui.security.Guard`.  The
WebSocket is read-only: everything that changes the vehicle is a POST/PUT,
which must carry ``Content-Type: application/json`` and the page's Origin.
"""
from __future__ import annotations

import asyncio
import collections
import contextlib
import json
import math
from pathlib import Path

import anyio
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from ..errors import GcsError, NoVehicle
from ..modes import MODES
from . import forms
from .bridge import Bridge
from .security import TOKEN_COOKIE, Guard

STATIC = Path(__file__).parent / "static"
FRAME_PERIOD_S = 1.0 / 30.0
MAX_PAGE_EVENTS = 2000          # events a page may fall behind by (a parameter list is ~100)
# the page runs only its own scripts and cannot be framed by another site (clickjacking an Arm button)
PAGE_HEADERS = {"cache-control": "no-store", "x-frame-options": "DENY", "x-content-type-options": "nosniff",
                "content-security-policy": "default-src 'self'; connect-src 'self'; img-src 'self' data:; "
                                           "style-src 'self' 'unsafe-inline'; frame-ancestors 'none'"}


def _sanitize(x):
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _sanitize(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_sanitize(v) for v in x]
    return x


def dumps(msg) -> str:
    try:
        return json.dumps(msg, allow_nan=False, separators=(",", ":"))
    except ValueError:
        return json.dumps(_sanitize(msg), allow_nan=False, separators=(",", ":"))


class PageQueue:
    """One page's outgoing messages: every event, in order, and only the newest frame.

    A page that falls behind skips frames (each is the whole state), never an event: a parameter
    list or a mission sent once would otherwise be lost behind a burst of parameter echoes."""

    def __init__(self, max_events: int = MAX_PAGE_EVENTS):
        self.events: collections.deque[str] = collections.deque(maxlen=max_events)
        self.frame: str | None = None
        self._ready = asyncio.Event()

    def put(self, text: str, is_frame: bool) -> None:
        if is_frame:
            self.frame = text
        else:
            self.events.append(text)
        self._ready.set()

    async def get(self) -> str:
        while not self.events and self.frame is None:
            self._ready.clear()
            await self._ready.wait()
        if self.events:
            return self.events.popleft()
        frame, self.frame = self.frame, None
        return frame


class Hub:
    """The pages' WebSockets, one :class:`PageQueue` each."""

    def __init__(self):
        self.clients: set[PageQueue] = set()

    def publish(self, msg: dict) -> None:
        text, is_frame = dumps(msg), msg.get("type") == "frame"
        for q in list(self.clients):
            q.put(text, is_frame)


MEDIA = {".js": "text/javascript", ".css": "text/css", ".html": "text/html", ".txt": "text/plain"}


def static_files() -> dict[str, tuple[bytes, str]]:
    """Every file under ``static/`` in memory, by its path there: a few hundred kB, served without a thread hop."""
    out = {}
    for path in STATIC.rglob("*"):
        if path.is_file():
            out[path.relative_to(STATIC).as_posix()] = (path.read_bytes(), MEDIA.get(path.suffix, "text/plain"))
    return out


def create_app(bridge: Bridge, *, token: str | None = None, allowed_hosts: frozenset[str] | None = None,
               frame_period_s: float = FRAME_PERIOD_S) -> Guard:
    hub = Hub()
    index_html = (STATIC / "index.html").read_text()
    files = static_files()

    async def broadcast():
        """A frame every ``frame_period_s`` on a fixed schedule (the poll's own time is not added to the
        period); the ticks missed while the loop was late are skipped, not sent in a burst."""
        loop = asyncio.get_running_loop()
        due = loop.time()
        while True:
            for msg in bridge.poll():
                hub.publish(msg)
            due += frame_period_s
            now = loop.time()
            while due <= now:
                due += frame_period_s
            await asyncio.sleep(due - now)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        task = asyncio.get_running_loop().create_task(broadcast())
        try:
            yield
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    async def index(request: Request):
        html = index_html.replace("{{TOKEN}}", token or "")
        resp = HTMLResponse(html, headers=PAGE_HEADERS)
        if token is not None:
            resp.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="strict")
        return resp

    async def static(request: Request):
        f = files.get(request.path_params["path"])
        if f is None:
            return JSONResponse({"ok": False, "error": "not found"}, status_code=404)
        return Response(f[0], media_type=f[1], headers={"cache-control": "no-cache"})

    async def run(fn, *args):
        """A blocking gcs_tools call in a worker thread, its failure as a JSON answer."""
        try:
            return JSONResponse(_sanitize(await anyio.to_thread.run_sync(fn, *args)))
        except forms.FormError as e:
            return JSONResponse({"ok": False, "error": str(e)}, status_code=422)
        except NoVehicle as e:
            return JSONResponse({"ok": False, "error": str(e)}, status_code=503)
        except GcsError as e:
            return JSONResponse({"ok": False, "error": str(e), "result": e.result,
                                 "statustext": e.statustext}, status_code=409)

    async def body(request: Request) -> dict | Response:
        if request.headers.get("content-type", "").split(";")[0].strip() != "application/json":
            return JSONResponse({"ok": False, "error": "Content-Type must be application/json"}, status_code=415)
        try:
            data = await request.json()
        except ValueError:
            return JSONResponse({"ok": False, "error": "the body is not JSON"}, status_code=400)
        if not isinstance(data, dict):
            return JSONResponse({"ok": False, "error": "the body must be a JSON object"}, status_code=400)
        return data

    async def params(request: Request):
        snap = bridge.snapshot()
        return JSONResponse(_sanitize({"state": snap["params_state"], "values": snap["params"],
                                       "types": snap["types"]}))

    async def set_param(request: Request):
        data = await body(request)
        if isinstance(data, Response):
            return data
        return await run(bridge.set_param, request.path_params["name"], data.get("value"))

    async def mission(request: Request):
        if request.query_params.get("refresh"):
            return await run(lambda: {"ok": True, "items": bridge.refresh_mission()})
        snap = bridge.snapshot()
        return JSONResponse(_sanitize({"ok": True, "items": snap["mission"], "state": snap["mission_state"]}))

    async def put_mission(request: Request):
        data = await body(request)
        if isinstance(data, Response):
            return data
        return await run(lambda: {"ok": True, "items": bridge.upload(data.get("items"))})

    async def command(request: Request):
        data = await body(request)
        if isinstance(data, Response):
            return data
        return await run(bridge.command, request.path_params["action"], data)

    async def ws(websocket: WebSocket):
        await websocket.accept()
        q = PageQueue()
        hello = {"type": "hello", "url": bridge.url, "limits": forms.limits_for_page(),
                 "modes": [m.name for m in MODES], **bridge.snapshot()}
        await websocket.send_text(dumps(hello))
        hub.clients.add(q)

        async def pump():
            while True:
                await websocket.send_text(await q.get())

        async def listen():
            with contextlib.suppress(WebSocketDisconnect):
                while True:
                    await websocket.receive_text()     # the page says nothing that matters; this sees it go

        try:
            async with anyio.create_task_group() as tg:
                async def first(fn):
                    with contextlib.suppress(Exception):
                        await fn()
                    tg.cancel_scope.cancel()
                tg.start_soon(first, pump)
                tg.start_soon(first, listen)
        finally:
            hub.clients.discard(q)

    routes = [
        Route("/", index),
        Route("/api/params", params),
        Route("/api/params/{name}", set_param, methods=["POST"]),
        Route("/api/mission", mission, methods=["GET"]),
        Route("/api/mission", put_mission, methods=["PUT"]),
        Route("/api/command/{action}", command, methods=["POST"]),
        WebSocketRoute("/ws", ws),
        Route("/static/{path:path}", static),
    ]
    app = Starlette(routes=routes, lifespan=lifespan)
    guard = Guard(app, token=token, allowed_hosts=allowed_hosts)
    guard.hub = hub
    return guard
