"""``nad foxglove``: the live bus in Foxglove or Lichtblick, over the Foxglove WebSocket protocol.

Serves (127.0.0.1:8765 by default; subprotocols foxglove.sdk.v1 and foxglove.websocket.v1) the
same channels a recording holds: one per bus key, JSON with the schema the recorder writes
(msgpack payloads, the camera frame, only as their derived channel ``foxglove/camera_image``),
and the derived Foxglove channels (``foxglove/tf``, ``foxglove/scene``, ...). Open the app,
"Open connection", Foxglove WebSocket, ``ws://localhost:8765``. A client sees every message of a
channel from its first, whenever it subscribes, and a late one the newest at once (the log's
last 100 lines, the goal's last 20 states). Only requests naming this machine (Host) from no page
or the app's (Origin) are served; beyond loopback with a token. Zenoh callbacks only queue the
sample (bounded; overflow is counted and logged), a worker thread converts and sends.
"""

from __future__ import annotations

import argparse
import collections
import functools
import queue
import threading
import time

from nad.bus_schemas import JSON, payload_wire
from nad.bus_schemas.header import peek_header
from nad.bus_schemas.registry import MAX_MESSAGE_BYTES, topic_for_key
from nad.services.foxglove.arena_layout import ArenaLayout, layout_from_scenario
from nad.services.foxglove.derive import Deriver
from nad.services.foxglove.ws_server import FoxgloveWsServer, advert
from nad.services.recorder.channels import MESSAGE_ENCODING, SCHEMA_ENCODING, spec_for_key
from nad.services.runtime import Node, web_access
from nad.services.runtime.inbox import INBOX_BYTES
from nad.services.runtime.log import kv
from nad.services.runtime.web_access import WebAccess, is_loopback

QUEUE_SIZE = 10_000
# Browser pages allowed besides the clients that send no Origin (the desktop apps, served from
# file://, send none; nor do non-browser clients): Foxglove's web app. More with --allow-origin.
DEFAULT_ORIGINS = ("https://app.foxglove.dev",)


class LiveView:
    """Bus samples -> Foxglove channels on ``server`` (a FoxgloveWsServer, or anything with its
    ``publish(topic, advert, payload, log_time)``)."""

    def __init__(self, server, layout: ArenaLayout | None, offset_ns: int, log=None):
        self.server, self.offset, self.log = server, offset_ns, log
        self.deriver = Deriver(layout, offset_ns)
        self.queue: queue.Queue = queue.Queue(maxsize=QUEUE_SIZE)
        self.dropped: collections.Counter[str] = collections.Counter()
        self.oversize: collections.Counter[str] = collections.Counter()
        self.max_queued_bytes, self.queued_bytes = INBOX_BYTES, 0
        self._bytes_lock = threading.Lock()
        self.failures = 0
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._drain, name="foxglove-live", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def on_sample(self, sample) -> None:
        """Zenoh callback: queue only. A payload bigger than its key's type may be (the
        registry's max_bytes) is dropped uncopied; the queue is bounded in bytes as well."""
        key = str(sample.key_expr)
        size = len(sample.payload)
        t = topic_for_key(key)
        if size > (t.max_bytes if t is not None else MAX_MESSAGE_BYTES):
            self.oversize[key] += 1
            return
        with self._bytes_lock:
            if self.queued_bytes + size > self.max_queued_bytes:
                self.dropped[key] += 1
                return
            self.queued_bytes += size
        try:
            self.queue.put_nowait((key, sample.payload.to_bytes(), time.time_ns()))
        except queue.Full:
            self._release(size)
            self.dropped[key] += 1

    def _release(self, size: int) -> None:
        with self._bytes_lock:
            self.queued_bytes -= size

    def publish(self, key: str, payload: bytes, recv_ns: int) -> None:
        """One bus message out as it is, then whatever the deriver makes of it."""
        if payload_wire(payload) == JSON:
            header = peek_header(payload)
            stamp = recv_ns if header is None else header.stamp + self.offset
            self.server.publish(key, _bus_advert(key), payload, max(stamp, 0))
        for d in self.deriver.feed(key, payload):
            s = d.message.get_schema()
            self.server.publish(
                d.topic, _derived_advert(s.name, s.encoding, s.data), d.message.encode(), d.log_time
            )

    def _drain(self) -> None:
        while not (self._done.is_set() and self.queue.empty()):
            try:
                key, payload, recv_ns = self.queue.get(timeout=0.1)
            except queue.Empty:
                continue
            self._release(len(payload))
            try:
                self.publish(key, payload, recv_ns)
            except Exception:  # one bad message must not stop the view
                self.failures += 1
                if self.log is not None and self.failures in (1, 10, 100):
                    self.log.exception(
                        "live view: message not sent", extra=kv(key=key, n=self.failures)
                    )
            self._report_drops()

    def _report_drops(self) -> None:
        for counts, what in (
            (self.dropped, "live view queue full: messages lost"),
            (self.oversize, "live view: oversize payloads dropped"),
        ):
            for key in list(counts):
                n = counts.pop(key, 0)
                if n and self.log is not None:
                    self.log.warning(what, extra=kv(key=key, n=n))

    def close(self) -> None:
        self._done.set()
        self._thread.join(timeout=5)


@functools.cache
def _bus_advert(key: str) -> dict:
    spec = spec_for_key(key)
    return advert(
        MESSAGE_ENCODING,
        spec.schema_name,
        SCHEMA_ENCODING if spec.schema_name else "",
        spec.schema_data,
    )


@functools.cache
def _derived_advert(name: str, encoding: str, data: bytes) -> dict:
    return advert(encoding, name, encoding, data)


def access_of(args: argparse.Namespace) -> WebAccess:
    return WebAccess.for_server(
        args.host,
        args.allow_host,
        [*DEFAULT_ORIGINS, *args.allow_origin],
        args.token,
        flag="--host",
    )


def checked(args: argparse.Namespace) -> argparse.Namespace:
    """Before the bus opens: the web access rules (WebAccessError, a ValueError: exit 2)."""
    args.access = access_of(args)
    return args


def build(node: Node, args: argparse.Namespace):
    layout = None
    if args.scenario:
        layout = layout_from_scenario(args.scenario)  # ValueError / OSError: a bad argument
    access = getattr(args, "access", None) or access_of(args)
    server = FoxgloveWsServer(f"nad {node.robot}", args.host, args.port, access)
    server.start()
    view = LiveView(server, layout, time.time_ns() if args.epoch_time else 0, node.log)
    shown = f"[{args.host}]" if ":" in args.host else args.host
    url = f"ws://{shown}:{server.port}{access.url_suffix()}"
    view.start()
    node.subscribe_callback("nad/**", view.on_sample)  # before the line: it says "ready"
    node.log.info("foxglove server", extra=kv(url=f"ws://{shown}:{server.port}"))
    if not is_loopback(args.host):
        node.log.warning(
            f"serving on {args.host}, not only loopback: whoever has the token and reaches "
            "this machine on that port can watch the robot; accepted host names: "
            f"{', '.join(sorted(access.hosts))}"
        )
    print(f"Foxglove WebSocket on {url} (Open connection -> Foxglove WebSocket)", flush=True)

    def close() -> None:
        view.close()
        server.stop()

    return close


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--port", type=int, default=8765, help="WebSocket port (default 8765; 0 = a free one)"
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to serve on (default 127.0.0.1: this machine only; any other needs --token)",
    )
    web_access.add_arguments(
        parser,
        origins_help=" (default: none, " + ", ".join(DEFAULT_ORIGINS) + ")",
        listen_flag="--host",
    )
    parser.add_argument(
        "--scenario",
        default="",
        help="simulated run: draw this scenario's arena in the 3D scene (default none: "
        "a real robot, placed by odometry)",
    )
    parser.add_argument(
        "--epoch-time",
        action="store_true",
        help="times on an epoch base (bus stamps + now), as nad run --epoch-time records",
    )
