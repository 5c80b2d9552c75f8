"""A Foxglove WebSocket protocol (v1) server that loses no message and serves only this machine.

Why not foxglove-sdk's server: it has no hook to check a request's Host or Origin (DNS
rebinding), no token, accepts only the ``foxglove.sdk.v1`` subprotocol (Lichtblick before 1.22
and older Foxglove releases offer ``foxglove.websocket.v1``, the same protocol under its old
name), and sends a channel's messages only from the moment a client has subscribed, so a client
misses what came between the channel's advertisement and its subscription (each channel's first
message, a goal status that came once). The protocol is small: JSON ``serverInfo``, ``advertise``,
``subscribe``/``unsubscribe``, and binary message frames (opcode 1, subscription id, log time,
payload). The messages themselves are still foxglove-sdk's types.

No loss: a channel is advertised with its first message. Each channel keeps its newest messages
(``LATCH``: one, the log's last 100, the goal history's last 20). A client learns of a channel
with a copy of those, and what the channel carries after that waits for its subscription (up to
``PENDING_MAX`` messages, ``PENDING_BYTES`` per client or ``PENDING_S``); on subscribing it gets
them all, in order, then the live stream. A client that subscribes later gets the channel's
newest messages at once.

Every client has a bounded outgoing queue (``CLIENT_QUEUE`` frames, ``CLIENT_BYTES``): a slow one
loses data frames (counted and logged), never the others' and never the bus's.
"""

from __future__ import annotations

import asyncio
import base64
import collections
import json
import logging
import struct
import threading
import time
from dataclasses import dataclass, field
from urllib.parse import urlsplit

from websockets.asyncio.server import ServerConnection, serve
from websockets.datastructures import MultipleValuesError
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response
from websockets.typing import Subprotocol

from nad.services.runtime.web_access import WebAccess

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")  # one protocol, two names
MESSAGE_DATA = 0x01
LATCH = {"log": 100, "org/goal/status": 20}  # key suffix (or derived topic's last part) -> depth
PENDING_MAX = 2000
PENDING_BYTES = 32 << 20  # all channels' waiting messages of one client
PENDING_S = 10.0
CLIENT_QUEUE = 2048  # outgoing frames per client
CLIENT_BYTES = 32 << 20
log = logging.getLogger("foxglove")


@dataclass
class Channel:
    """An advertised Foxglove channel and the recent messages a new subscriber is given."""

    id: int
    topic: str
    advert: dict
    recent: collections.deque


@dataclass(eq=False)  # one per connection, in a set
class Client:
    """One connected Foxglove client: its send queue, subscriptions and the byte and drop counts
    that bound it."""

    conn: ServerConnection
    out: asyncio.Queue
    subs: dict[int, int] = field(default_factory=dict)  # channel id -> subscription id
    # channel id -> (deadline, messages waiting for the subscription), None once given or dropped
    waiting: dict[int, tuple[float, list] | None] = field(default_factory=dict)
    waiting_bytes: int = 0
    queued_bytes: int = 0
    dropped: int = 0


def latch_depth(topic: str) -> int:
    for suffix, depth in LATCH.items():
        if topic.endswith("/" + suffix):
            return depth
    return 1


class FoxgloveWsServer:
    """Runs in a thread of its own (its own asyncio loop); :meth:`publish` is thread-safe."""

    def __init__(self, name: str, host: str, port: int, access: WebAccess):
        self.name, self.host, self.access = name, host, access
        self.channels: dict[str, Channel] = {}
        self.clients: set[Client] = set()
        self.refused = self.bad_input = 0
        self.port = port
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._stop: asyncio.Future | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="foxglove-ws", daemon=True)
        self._session = str(time.time_ns())

    # ---- lifecycle ----------------------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()
        self._ready.wait(10)
        if self._error is not None:
            raise ValueError(
                f"--port {self.port}: cannot listen on {self.host}:{self.port} "
                f"({getattr(self._error, 'strerror', None) or self._error})"
            )

    def stop(self) -> None:
        if self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set_result, None)
        self._thread.join(timeout=5)

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._main())

    async def _main(self) -> None:
        self._stop = self._loop.create_future()
        try:
            server = await serve(
                self._handler,
                self.host,
                self.port,
                subprotocols=[Subprotocol(p) for p in SUBPROTOCOLS],
                process_request=self._check,
                compression=None,
                max_size=1 << 20,
                server_header=None,
            )
        except OSError as err:
            self._error = err
            self._ready.set()
            return
        self.port = server.sockets[0].getsockname()[1]
        self._ready.set()
        async with server:
            await self._stop
            server.close()

    # ---- access -------------------------------------------------------------------------------
    def _check(self, conn: ServerConnection, request: Request) -> Response | None:
        try:
            headers = {
                k.lower(): request.headers[k]
                for k in ("Host", "Origin", "Authorization")
                if k in request.headers
            }
        except MultipleValuesError as err:
            refused: tuple[int, str] | None = (400, f"more than one {err} header")
        else:
            refused = self.access.refusal(headers, urlsplit(request.path).query)
        if refused is None:
            return None
        self.refused += 1
        if self.refused in (1, 10, 100) or self.refused % 1000 == 0:
            log.warning(f"refused a connection: {refused[1]} ({self.refused} so far)")
        return conn.respond(refused[0], f"nad foxglove: {refused[1]}\n")

    # ---- publishing (any thread) ---------------------------------------------------------------
    def publish(self, topic: str, advert: dict, payload: bytes, log_time: int) -> None:
        """advert: the channel's encoding, schemaName, schema (text; protobuf base64), schemaEncoding."""
        self._loop.call_soon_threadsafe(self._publish, topic, advert, payload, log_time)

    def _publish(self, topic: str, advert: dict, payload: bytes, log_time: int) -> None:
        ch = self.channels.get(topic)
        if ch is None:
            ch = Channel(
                len(self.channels) + 1,
                topic,
                {"id": len(self.channels) + 1, "topic": topic, **advert},
                collections.deque(maxlen=latch_depth(topic)),
            )
            self.channels[topic] = ch
            for c in self.clients:
                self._advertise(c, [ch])
        ch.recent.append((log_time, payload))
        now = time.monotonic()
        for c in self.clients:
            sub = c.subs.get(ch.id)
            if sub is not None:
                self._send_data(c, sub, log_time, payload)
                continue
            waiting = c.waiting.get(ch.id)
            if waiting is not None:
                deadline, msgs = waiting
                if now > deadline or len(msgs) >= PENDING_MAX or c.waiting_bytes > PENDING_BYTES:
                    c.waiting[ch.id] = None  # never subscribed: it gets the newest on subscribing
                    c.waiting_bytes -= sum(len(m[1]) for m in msgs)
                else:
                    msgs.append((log_time, payload))
                    c.waiting_bytes += len(payload)

    # ---- clients -------------------------------------------------------------------------------
    async def _handler(self, conn: ServerConnection) -> None:
        client = Client(conn, asyncio.Queue(maxsize=CLIENT_QUEUE))
        self._control(
            client,
            {
                "op": "serverInfo",
                "name": self.name,
                "capabilities": [],
                "supportedEncodings": [],
                "metadata": {},
                "sessionId": self._session,
            },
        )
        self.clients.add(client)
        self._advertise(client, list(self.channels.values()))
        writer = asyncio.create_task(self._write(client))
        try:
            async for text in conn:
                self._on_client(client, text)
        except ConnectionClosed:
            pass
        finally:
            self.clients.discard(client)
            writer.cancel()

    async def _write(self, client: Client) -> None:
        try:
            while True:
                frame = await client.out.get()
                client.queued_bytes -= len(frame)
                await client.conn.send(frame)
        except (ConnectionClosed, asyncio.CancelledError):
            pass

    def _advertise(self, client: Client, channels: list[Channel]) -> None:
        if not channels:
            return
        deadline = time.monotonic() + PENDING_S
        for ch in channels:
            client.waiting[ch.id] = (deadline, list(ch.recent))
            client.waiting_bytes += sum(len(m[1]) for m in ch.recent)
        self._control(client, {"op": "advertise", "channels": [ch.advert for ch in channels]})

    def _on_client(self, client: Client, text) -> None:
        try:
            msg = json.loads(text)
            op = msg["op"]
            if op == "subscribe":
                for s in msg["subscriptions"]:
                    self._subscribe(client, int(s["id"]), int(s["channelId"]))
            elif op == "unsubscribe":
                ids = {int(i) for i in msg["subscriptionIds"]}
                client.subs = {ch: sub for ch, sub in client.subs.items() if sub not in ids}
        except (ValueError, KeyError, TypeError) as err:
            self.bad_input += 1
            if self.bad_input in (1, 10, 100) or self.bad_input % 1000 == 0:
                log.warning(
                    f"dropped a client message ({self.bad_input} so far): {err!r} in {str(text)[:80]!r}"
                )

    def _subscribe(self, client: Client, sub: int, channel_id: int) -> None:
        ch = next((c for c in self.channels.values() if c.id == channel_id), None)
        if ch is None:
            raise ValueError(f"no channel {channel_id}")
        waiting = client.waiting.pop(channel_id, None)
        backlog = waiting[1] if waiting is not None else list(ch.recent)
        if waiting is not None:
            client.waiting_bytes -= sum(len(m[1]) for m in backlog)
        client.subs[channel_id] = sub
        for log_time, payload in backlog:
            self._send_data(client, sub, log_time, payload)

    def _send_data(self, client: Client, sub: int, log_time: int, payload: bytes) -> None:
        frame = struct.pack("<BIQ", MESSAGE_DATA, sub, log_time) + payload
        if client.out.full() or client.queued_bytes + len(frame) > CLIENT_BYTES:
            client.dropped += 1
            if client.dropped in (1, 100) or client.dropped % 10_000 == 0:
                log.warning(f"a slow client lost {client.dropped} messages so far")
            return
        client.out.put_nowait(frame)
        client.queued_bytes += len(frame)

    def _control(self, client: Client, msg: dict) -> None:
        # control messages always go out: a full queue makes room by dropping data frames
        while client.out.full():
            client.queued_bytes -= len(client.out.get_nowait())
            client.dropped += 1
        text = json.dumps(msg, separators=(",", ":"))
        client.out.put_nowait(text)
        client.queued_bytes += len(text)


def advert(encoding: str, schema_name: str, schema_encoding: str, schema: bytes) -> dict:
    """A channel's description for ``advertise``: the schema as text, a binary one in base64."""
    text = (
        base64.b64encode(schema).decode()
        if schema_encoding in ("protobuf", "flatbuffer")
        else schema.decode()
    )
    return {
        "encoding": encoding,
        "schemaName": schema_name,
        "schema": text,
        "schemaEncoding": schema_encoding,
    }
