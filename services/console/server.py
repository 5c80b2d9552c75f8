"""The web side: one static page and a WebSocket that streams the core's frames to it.

Runs uvicorn in a thread of its own (its own asyncio loop), so the bus node's thread is never
held up by a browser. Flow control: at most one frame is in flight per client; the page
acknowledges each frame after drawing it, and the next frame carries the newest state. A slow
browser therefore skips states instead of queueing them.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import uvicorn
from starlette.applications import Starlette
from starlette.responses import FileResponse, JSONResponse
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from nad.bus_schemas import GoalRequest
from nad.services.console.calibration import Calibration, CalibrationInputError
from nad.services.console.calibration_routes import calibration_routes
from nad.services.console.core import ConsoleCore, Cursor
from nad.services.runtime.web_access import WebAccess
from nad.services.vision.config import VisionConfig
from nad.services.vision.core import image_from_message

STATIC = Path(__file__).parent / "static"
POLL_S = 0.01  # how often a client's sender looks for news
ACK_TIMEOUT_S = 2.0  # a page that stops acknowledging (hidden tab) still gets a frame this often
log = logging.getLogger("console")

# (request) -> reply dict; blocking, run in a worker thread.
GoalSender = Callable[[GoalRequest], dict[str, Any]]


def _announce(text: str) -> None:
    print(f"nad console: {text}", flush=True)
    log.info(text)


def bind(host: str, port: int) -> socket.socket:
    """The listening socket, bound before the server starts so a busy port is a clear error."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        raise ValueError(
            f"--port {port}: cannot listen on {host}:{port} ({err.strerror or err})"
        ) from None
    sock.listen(16)
    sock.setblocking(False)
    return sock


class AccessGuard:
    """ASGI middleware: every request passes :class:`WebAccess` (Host, Origin, token) first.

    The page's static files need no token (they are the package's own), only a right Host and
    Origin. A refused WebSocket is closed before it is accepted (HTTP 403 to the client)."""

    def __init__(self, app, access: WebAccess, on_refused: Callable[[str], None]):
        self.app, self.access, self.on_refused = app, access, on_refused

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        access = self.access
        if scope["type"] == "http" and scope["path"].startswith("/static/"):
            access = WebAccess(access.hosts, access.origins, None)
        refused = access.refusal(headers, scope.get("query_string", b"").decode("latin-1"))
        if refused is None:
            return await self.app(scope, receive, send)
        status, reason = refused
        self.on_refused(f"refused {scope['type']} {scope['path'][:40]}: {reason}")
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008})
            return
        body = f"nad console: {reason}\n".encode()
        await send(
            {
                "type": "http.response.start",
                "status": status,
                "headers": [
                    (b"content-type", b"text/plain; charset=utf-8"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


class ConsoleServer:
    """The console's web server (starlette on uvicorn, in a thread): the page, its WebSocket,
    goal requests and the camera panel's calibration, behind the host, origin and token checks.
    ``announce`` tells the user what a calibration saved (default: the console's output)."""

    def __init__(
        self,
        core: ConsoleCore,
        hello: dict[str, Any],
        send_goal: GoalSender,
        access: WebAccess | None = None,
        calibration: Calibration | None = None,
        announce: Callable[[str], None] | None = None,
    ):
        self.core, self.hello, self.send_goal = core, hello, send_goal
        self.calibration = calibration or Calibration(VisionConfig.default())
        self.access = access or WebAccess()
        self.refused = 0
        self.bad_input = 0
        self.frame_errors = 0
        self.clients = 0
        self._server: uvicorn.Server | None = None
        self._thread: threading.Thread | None = None
        self.app = Starlette(
            routes=[
                Route("/", self._index),
                Route("/network.json", self._network),
                WebSocketRoute("/ws", self._ws),
                *calibration_routes(
                    self.calibration,
                    self._newest_frame,
                    announce or _announce,
                    self._refused_request,
                ),
                Mount("/static", StaticFiles(directory=STATIC), name="static"),
            ]
        )
        self.asgi = AccessGuard(self.app, self.access, self._refuse)

    # ---- lifecycle ------------------------------------------------------------------------
    def start(self, sock: socket.socket) -> None:
        config = uvicorn.Config(
            self.asgi,
            log_level="warning",
            lifespan="off",
            ws="websockets-sansio",
            timeout_graceful_shutdown=1,
            ws_ping_interval=5,
            ws_ping_timeout=10,
        )
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(
            target=self._server.run, kwargs={"sockets": [sock]}, name="console-web", daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=5)

    # ---- routes -----------------------------------------------------------------------------
    async def _index(self, _request):
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def _network(self, _request):
        return JSONResponse(self.hello["network"])

    async def _ws(self, ws: WebSocket) -> None:
        # AccessGuard let it through: a loopback (or allowed) Host, the console's own Origin (or
        # none: not a browser), the token if one is needed
        await ws.accept()
        self.clients += 1
        send_lock = asyncio.Lock()
        acked = asyncio.Event()
        acked.set()

        async def send(obj: dict[str, Any]) -> None:
            async with send_lock:
                await ws.send_text(json.dumps(obj, separators=(",", ":")))

        sender = None
        try:
            await send({"type": "hello", **self.hello})  # the page needs it before any frame
            sender = asyncio.create_task(self._stream(send, acked))
            while True:
                text = await ws.receive_text()
                await self._on_client(text, send, acked)
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            if sender is not None:
                sender.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await sender
            self.clients -= 1

    async def _stream(self, send, acked: asyncio.Event) -> None:
        cursor, seq = Cursor(), 0
        while not (self._server and self._server.should_exit):
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(acked.wait(), ACK_TIMEOUT_S)
            try:
                frame = self.core.frame(cursor)
            except Exception:  # one bad message must not silence the page: skip it, go on
                self.frame_errors += 1
                if self.frame_errors in (1, 10) or self.frame_errors % 100 == 0:
                    log.exception(f"building a frame failed ({self.frame_errors} so far)")
                await asyncio.sleep(0.1)
                continue
            if frame is None:
                await asyncio.sleep(POLL_S)
                continue
            acked.clear()
            seq += 1
            await send({"type": "frame", "seq": seq, "sent": time.time(), "ch": frame})

    async def _on_client(self, text: str, send, acked: asyncio.Event) -> None:
        try:
            msg = json.loads(text)
            kind = msg["type"]
        except (ValueError, KeyError, TypeError):
            self._bad(f"not a JSON object with a 'type': {text[:80]!r}")
            return
        if kind == "ack":
            acked.set()
        elif kind == "goal":
            asyncio.create_task(self._goal(msg, send))
        else:
            self._bad(f"unknown message type {kind!r}")

    async def _goal(self, msg: dict[str, Any], send) -> None:
        reply: dict[str, Any]
        enabled, reason = self.core.goal_control()
        try:
            req = msgspec.convert(
                {k: msg[k] for k in ("action", "goal", "params") if k in msg}, GoalRequest
            )
        except (msgspec.ValidationError, TypeError) as err:
            self._bad(f"bad goal request: {err}")
            reply = {"accepted": False, "message": f"bad goal request from the page: {err}"}
        else:
            if not enabled:
                reply = {"accepted": False, "message": reason}
            else:
                reply = await asyncio.to_thread(self.send_goal, req)
        with contextlib.suppress(Exception):
            await send(
                {
                    "type": "goal_reply",
                    "id": msg.get("id"),
                    "request": {k: msg.get(k) for k in ("action", "goal", "params")},
                    **reply,
                }
            )

    def _newest_frame(self) -> np.ndarray | None:
        image = self.core.image
        if image is None:
            return None
        try:
            return image_from_message(image)
        except ValueError as err:
            raise CalibrationInputError(
                f"the newest camera frame cannot be used: {err}", 409
            ) from None

    def _refuse(self, what: str) -> None:
        self.refused += 1
        if self.refused in (1, 10, 100) or self.refused % 1000 == 0:
            log.warning(f"{what} ({self.refused} refused so far)")

    def _refused_request(self, what: str) -> None:
        """A calibration request answered with an error (the page shows it): counted, logged."""
        self.bad_input += 1
        log.info(f"{what} ({self.bad_input} bad page requests so far)")

    def _bad(self, what: str) -> None:
        self.bad_input += 1
        log.warning(f"dropped page message ({self.bad_input} so far): {what}")
