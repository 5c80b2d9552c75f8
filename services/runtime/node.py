"""A service's connection to the bus: one Zenoh session and the node thread that serves it.

The parts, each in its own module: typed publishers (publisher), the hand-off from Zenoh's
threads to the node's thread (inbox), periodic callbacks (timers), ticks per time mode and
lockstep inputs (tick_driver, ticker), liveliness tokens (liveliness), what was dropped (drops)
and stop signals (signals). The node wires them to one session and runs the dispatch loop.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Unpack

import msgspec
import zenoh

from nad.bus_schemas import UNSTAMPED, LogLine, MalformedMessage, decode, encode, schema_name, topic
from nad.bus_schemas.logs import Level
from nad.bus_schemas.registry import DEFAULT_ROBOT, Topic
from nad.bus_schemas.robot import CONTROL_TICK
from nad.bus_schemas.sensors import Clock
from nad.services.runtime.config import BusSettings, zenoh_config
from nad.services.runtime.drops import Drops
from nad.services.runtime.inbox import (
    Delivery,
    Handler,
    Inbox,
    PendingQuery,
    QueryRoute,
    RawHandler,
    RawRoute,
    TypedRoute,
)
from nad.services.runtime.liveliness import ALIVE_PREFIX, declare_alive, live_instances, watch_alive
from nad.services.runtime.log import BusLogHandler, kv
from nad.services.runtime.node_base import NodeBase, PublishOptions
from nad.services.runtime.publisher import TypedPublisher
from nad.services.runtime.signals import close_session, install_stop_signals
from nad.services.runtime.tick_driver import TickDriver, TickHandler
from nad.services.runtime.ticker import TICK_TIME, TickTime, TimeMode
from nad.services.runtime.timers import Timers

if TYPE_CHECKING:
    from nad.services.runtime.composite import Composite

_IDLE_WAIT_S = 0.1  # the dispatch loop's longest wait: how soon it notices a stop or a deadline
# Logged on close: the most the inbox held (messages, bytes) against its budget.
INBOX_PEAK = "inbox peak"


class Node(NodeBase):
    """A service's connection to the bus: one Zenoh session, typed publishers and subscriptions,
    queryables, timers, and the node thread that dispatches to them."""

    def __init__(
        self,
        name: str,
        *,
        robot: str = DEFAULT_ROBOT,
        settings: BusSettings | None = None,
        time_mode: TimeMode = TimeMode.WALL,
        lockstep_timeout_s: float = 2.0,
        alive: bool = True,
        bus_log: bool = True,
        composite: Composite | None = None,
        log_name: str | None = None,
    ):
        self.name = name
        self.robot = robot
        self.settings = settings or BusSettings.from_env()
        self.time_mode = time_mode
        self.log = logging.getLogger(log_name or name)
        self.drops = Drops(self.log)
        self.session: zenoh.Session | None = None
        self.sim_time_ns: int | None = None  # under sim time: the newest nad/clock stamp
        self.last_clock: Clock | None = None
        self._alive = alive
        self._bus_log = bus_log
        self._log_handler: BusLogHandler | None = None
        self._token: zenoh.LivelinessToken | None = None
        self._subs: list[Any] = []
        self._pubs: list[TypedPublisher] = []
        # a member of a composed process shares its session and its inbox (one dispatch thread)
        self.composite = composite
        self._inbox = (
            composite.inbox
            if composite is not None
            else Inbox(
                self.drops.overflow,
                self.drops.oversized,
                limit=self.settings.inbox_messages,
                byte_limit=self.settings.inbox_bytes,
            )
        )
        self._timers = Timers()
        self._ticks: TickDriver | None = None
        # where the ticks' time goes (compute, lockstep wait), logged on close for bench_lockstep
        self.tick_time = TickTime()
        self._lockstep_timeout_s = lockstep_timeout_s
        self._stop = threading.Event()
        self._restore_signals: Callable[[], None] | None = None

    # ---- lifecycle -------------------------------------------------------------------------
    def open(self) -> Node:
        self.session = (
            self.composite.require_session()
            if self.composite is not None
            else open_session(self.settings)
        )
        if self.time_mode is not TimeMode.WALL:
            self.subscribe("clock", self._on_clock)
        if self._bus_log:
            self._start_bus_log()
        self.log.debug(
            "bus open", extra=kv(mode=self.settings.mode, connect=",".join(self.settings.connect))
        )
        return self

    def _start_bus_log(self) -> None:
        """Every log line of this process also goes out on ``log`` (a dropping publisher).

        One node per process does it (the first to open), so nodes sharing a process do not
        send each line once each."""
        if any(isinstance(h, BusLogHandler) for h in logging.getLogger().handlers):
            return
        pub = self.publisher("log")
        lock = threading.Lock()

        def send(level: Level, name: str, message: str, file: str, line: int) -> None:
            # a node that is itself the sim clock (the simulator) sets sim_time_ns without a sim
            # time mode; its lines belong on that clock too
            stamp = self.sim_time_ns if self.sim_time_ns is not None else self.now_ns()
            with lock:  # seq and order across the threads that log
                pub.publish(
                    LogLine(
                        header=UNSTAMPED,
                        level=level,
                        name=name,
                        message=message,
                        file=file,
                        line=line,
                    ),
                    stamp,
                )

        self._log_handler = BusLogHandler(send)
        logging.getLogger().addHandler(self._log_handler)

    def announce(self) -> None:
        """Declare the liveliness token: the node is wired and ready (``nad status`` shows it).

        Called by :meth:`run` (or explicitly by nodes with their own loop) after every
        subscription is declared, so whoever waits for the token can rely on being heard."""
        if self._alive and self._token is None and self.session is not None:
            self._token = declare_alive(self.session, self.robot, self.name)

    def require_session(self) -> zenoh.Session:
        """The session, between open() and close() (RuntimeError outside them)."""
        if self.session is None:
            raise RuntimeError(f"node {self.name} is not open")
        return self.session

    def sync(self, timeout_s: float = 2.0) -> None:
        """One round trip to the router (a liveliness query it answers): the declarations made
        before it (subscriptions, queryables) are known there when it returns, so a message
        published after it by anyone reaches them. Readiness on an event, not a sleep."""
        for _reply in (
            self.require_session().liveliness().get(f"{ALIVE_PREFIX}/-/router/*", timeout=timeout_s)
        ):
            pass

    def live_services(self, timeout_s: float = 0.5, robot: str | None = None) -> set[str]:
        """Names of the services whose liveliness token is up for this node's robot (or ``robot``)."""
        return {name for name, _ in self.live_instances(timeout_s, robot)}

    def live_instances(
        self, timeout_s: float = 0.5, robot: str | None = None
    ) -> set[tuple[str, str]]:
        """(service, session id) of every liveliness token up for this node's robot (or ``robot``)."""
        return live_instances(self.require_session(), robot or self.robot, timeout_s)

    def wait_for(
        self, services: set[str] | list[str], timeout_s: float = 30.0, robot: str | None = None
    ) -> set[str]:
        """Wait until ``services`` (of this node's robot, or ``robot``) are live (or stop/timeout);
        returns those still missing.

        A liveliness subscriber wakes the wait the moment a token appears (no polling);
        meanwhile the inbox is dispatched."""
        missing = set(services)
        arrived: queue.SimpleQueue[str] = queue.SimpleQueue()

        def on_service(name: str) -> None:  # Zenoh's thread: hand off only
            arrived.put(name)
            self._inbox.wake()

        sub = watch_alive(self.require_session(), robot or self.robot, on_service)
        try:
            deadline = time.monotonic() + timeout_s
            while missing and not self._stop.is_set() and time.monotonic() < deadline:
                while not arrived.empty():
                    missing.discard(arrived.get_nowait())
                if missing:
                    self.poll(min(0.1, max(0.0, deadline - time.monotonic())))
        finally:
            with contextlib.suppress(Exception):
                sub.undeclare()
        return missing

    def close(self) -> None:
        if self.session is None:
            return
        self.drops.log_summary()
        if self.tick_time.ticks:
            self.log.info(TICK_TIME, extra=kv(**self.tick_time.fields()))
        if self._log_handler is not None:
            logging.getLogger().removeHandler(self._log_handler)
            self._log_handler = None
        # to the log file only: a diagnostic, not an event of the run
        self.log.info(
            INBOX_PEAK,
            extra=kv(
                messages=self._inbox.peak_messages,
                bytes=self._inbox.peak_bytes,
                budget_bytes=self._inbox.byte_limit,
            ),
        )
        for sub in self._subs:
            with contextlib.suppress(Exception):
                sub.undeclare()
        for pub in self._pubs:
            pub.undeclare()
        if self._token is not None:
            with contextlib.suppress(Exception):
                self._token.undeclare()
        # a composed process's session is closed by its composite
        close_session(self.session if self.composite is None else None, self._restore_signals)
        self.session, self._restore_signals = None, None

    def __enter__(self) -> Node:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def stop(self) -> None:
        self._stop.set()
        self._inbox.wake()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    # ---- time --------------------------------------------------------------------------------
    def now_ns(self) -> int:
        """Wall time, or under sim time the last nad/clock stamp (0 before the first tick)."""
        if self.time_mode is not TimeMode.WALL:
            return self.sim_time_ns or 0
        return time.time_ns()

    def _on_clock(self, msg: Clock, _key: str) -> None:
        self.sim_time_ns = msg.header.stamp
        self.last_clock = msg
        if self._ticks is not None:
            self._ticks.on_clock(msg)

    # ---- publishing ----------------------------------------------------------------------------
    def publisher(self, suffix: str, **options: Unpack[PublishOptions]) -> TypedPublisher:
        """A typed publisher of ``suffix`` (the options: ``node_base.PublishOptions``)."""
        t = topic(suffix)
        key = t.key(options.get("robot") or self.robot)
        lossless = options.get("lossless")
        if lossless is None:  # a lockstep node's every message is some tick's input
            lossless = self.time_mode is TimeMode.LOCKSTEP
        source = options.get("source") or self.name
        pub = TypedPublisher(self.require_session(), t, key, source, self.now_ns, lossless=lossless)
        if self.composite is not None:
            local = self.composite.is_local(suffix, key)
            # handed in memory to the members that read it; off lockstep put after the hand-offs
            # (but the log's lines, which any thread may publish, at once)
            if local or (self.composite.later is not None and suffix != "log"):
                pub = self.composite.tee(pub, local)
        self._pubs.append(pub)
        return pub

    # ---- subscribing --------------------------------------------------------------------------
    def subscribe(self, suffix: str, handler: Handler, *, robot: str | None = None) -> None:
        """Call ``handler(message, key)`` on the node thread for every valid message on ``suffix``."""
        t = topic(suffix)
        route = TypedRoute(t, handler)
        key = t.key(robot or self.robot)
        if self.composite is not None:
            self.composite.own(route, self)
            if self.composite.is_local(suffix, key):  # a member of this process publishes it
                self.composite.subscribe_local(key, route)
                return
        self._subs.append(
            self.require_session().declare_subscriber(
                key,
                self._inbox.subscriber_callback(route, latest=t.delivery == "latest"),
            )
        )

    def subscribe_raw(self, key_expr: str, handler: RawHandler) -> None:
        """``handler(key, payload, encoding)`` for every sample under ``key_expr``, undecoded."""
        self._subs.append(
            self.require_session().declare_subscriber(
                key_expr, self._inbox.subscriber_callback(RawRoute(handler), latest=False)
            )
        )

    def subscribe_callback(self, key_expr: str, callback: Callable[[zenoh.Sample], None]) -> None:
        """Direct zenoh callback, for nodes with their own bounded queue (the recorder)."""
        self._subs.append(self.require_session().declare_subscriber(key_expr, callback))

    def _deliver(self, item: Delivery) -> None:
        route, key = item.route, item.key
        if item.message is not None:  # from a member of this composed process: no decode
            try:
                handler: Any = route.handler  # a typed route's (only those take local messages)
                handler(item.message, key)
            except Exception:
                self.drops.handler_failed("handler failed", key=key)
            return
        payload = item.payload if item.payload is not None else self._inbox.take_latest(item.key)
        if payload is None:
            return
        try:
            if isinstance(route, RawRoute):
                route.handler(key, payload, item.encoding)
                return
            try:
                msg: msgspec.Struct = decode(route.topic.type, payload, key)
            except MalformedMessage as err:
                self.drops.malformed_message(key, str(err))
                return
            route.handler(msg, key)
        except Exception:
            self.drops.handler_failed("handler failed", key=key)

    # ---- queries ----------------------------------------------------------------------------------
    def queryable(self, suffix: str, handler: Callable[[Any], Any]) -> None:
        """Answer requests on ``suffix`` with ``handler(request) -> reply`` on the node thread."""
        t = topic(suffix)
        key = t.key(self.robot)
        route = QueryRoute(t, handler)
        if self.composite is not None:
            self.composite.own(route, self)
        self._subs.append(
            self.require_session().declare_queryable(key, self._inbox.query_callback(route, key))
        )

    def _answer(self, item: PendingQuery) -> None:
        t, key, query = item.route.topic, item.key, item.query
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            try:
                req: msgspec.Struct = decode(t.type, payload, key)
            except MalformedMessage as err:
                self.drops.malformed_message(key, str(err), "rejected malformed request")
                query.reply_err(str(err).encode())
                return
            reply = item.route.handler(req)
            query.reply(
                key,
                encode(reply),
                encoding=zenoh.Encoding.APPLICATION_JSON.with_schema(schema_name(_reply_type(t))),
            )
        except Exception:
            self.drops.handler_failed("query handler failed", key=key)
            with contextlib.suppress(Exception):
                query.reply_err(b"internal error")
        finally:
            with contextlib.suppress(Exception):
                query.drop()

    def request(
        self, suffix: str, req: Any, timeout_s: float = 3.0, robot: str | None = None
    ) -> Any:
        """Send a request to a queryable topic (of this node's robot, or ``robot``); returns the
        decoded reply or raises TimeoutError."""
        t = topic(suffix)
        key = t.key(robot or self.robot)
        for r in self.require_session().get(key, payload=encode(req), timeout=timeout_s):
            if r.ok is not None:
                return decode(_reply_type(t), r.ok.payload.to_bytes(), key)
            raise RuntimeError(r.err.payload.to_string() if r.err is not None else "empty reply")
        raise TimeoutError(
            f"no {t.type.__name__} handler answered on {key} (is the service running?)"
        )

    # ---- timers and ticks -------------------------------------------------------------------------
    def every(self, period_s: float, fn: Callable[[], None]) -> None:
        self._timers.add(period_s, fn)

    def on_tick(
        self, inputs: Mapping[str, int], fn: TickHandler, period_s: float = CONTROL_TICK
    ) -> None:
        """Fire ``fn(tick, msgs)`` per the node's time mode (see tick_driver).

        ``inputs`` maps topic suffixes to their lockstep lag (0 or 1). ``msgs`` holds, per input, the
        newest message received for this tick (lockstep: the one stamped with it), or None.
        """
        if self._ticks is not None:
            raise RuntimeError(f"{self.name}: on_tick is set once per node")
        self._ticks = TickDriver(self, inputs, fn, period_s, self._lockstep_timeout_s)

    def _run_timers(self) -> None:
        for fn in self._timers.due():
            try:
                fn()
            except Exception:
                self.drops.handler_failed("timer failed")

    # ---- main loop -------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> None:
        """Dispatch until SIGINT/SIGTERM/SIGHUP, :meth:`stop` or ``duration_s``."""
        self.install_signals()
        self.announce()
        deadline = None if duration_s is None else time.monotonic() + duration_s
        while not self._stop.is_set():
            if deadline is not None and time.monotonic() >= deadline:
                break
            item = self._inbox.get(self._timers.wait_s(_IDLE_WAIT_S))
            if item is not None:
                self._handle(item)
            self._run_timers()
            if self._ticks is not None:
                self._ticks.fire_ready()  # a lockstep tick whose wait timed out

    def _handle(self, item: Delivery | PendingQuery) -> None:
        if isinstance(item, PendingQuery):
            self._answer(item)
        else:
            self._deliver(item)

    def poll(self, timeout_s: float = 0.0) -> None:
        """Dispatch what is queued (up to ``timeout_s`` waiting for the first item); for own loops.
        A member of a composed process dispatches for all members (they share the inbox)."""
        if self.composite is not None:
            self.composite.poll(timeout_s)
            return
        item = self._inbox.get(timeout_s)
        while item is not None:
            self._handle(item)
            item = self._inbox.get(0)
        self._run_timers()

    def install_signals(self) -> Callable[[], None]:
        """SIGINT/SIGTERM/SIGHUP call :meth:`stop`; returns a function that restores the old
        handlers (:meth:`close` does that too)."""
        if self._restore_signals is None:
            self._restore_signals = install_stop_signals(self.stop, self._stop.is_set, self.log)
        return self._restore_signals


def open_session(settings: BusSettings) -> zenoh.Session:
    """A Zenoh session on the project's config builder (the only place one is opened)."""
    return zenoh.open(zenoh_config(settings))


def _reply_type(t: Topic) -> type:
    """The reply type of a query topic."""
    if t.reply_type is None:
        raise ValueError(f"{t.suffix} is not a query topic (the registry gives it no reply type)")
    return t.reply_type
