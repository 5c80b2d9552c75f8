"""Several nodes in one process: one Zenoh session, one inbox, one dispatch thread.

A composed process (``nad-robot``: the dataflow's ``ROBOT_SET``) builds each member service on a
:class:`~nad.services.runtime.node.Node` of its own (its name, log, liveliness token, drops,
timers, ticks), but they share this session and inbox. What one member publishes on a key
another member reads (the composition's ``local`` suffixes) is handed to that member in memory,
as the message object itself, queued in the shared inbox like any arrival (so a handler never
runs inside another's publish), and put on the bus as well, under the same key: the recorder,
the console and every tool still see every message. A member subscribes to such a key in
memory only, never on the bus (where it would hear it twice).

The order of a lockstep tick does not change: each member still fires on its own inputs of the
tick (its lockstep gate files them by stamp, wherever they came from).

Off lockstep (wall or sim time: real time, where latency counts) a member's messages go on the bus
after the in-memory hand-offs: a publish made while messages handed in memory wait in the inbox
is encoded and put once they have all been dispatched. So vision's detections reach motion, and
motion's wheel command the bus, before the detections (and vision's fields) are encoded and put:
each put costs 0.1-0.3 ms on a 2-core host whose CPUs slept since the last frame. Every message
still goes on the bus, each key's in the order published, with its own seq; only the interleaving
of different keys on the bus changes. In lockstep every put is made at once, as before.

Warm-ups (``--low-latency``, real time): a member whose work on a frame costs three times as much
when it ran nothing for a few milliseconds (vision on a 2-core virtual machine: 0.28 ms a
changed frame back to back, 0.9-1.0 ms one frame per 45 ms, asleep or spinning alike; the
host's other work evicts its caches within 5-10 ms) registers a warm-up (:meth:`on_warm_up`):
work of the same kind whose result nothing reads. The clock member (the simulator) runs a
robot's warm-ups just before it renders that robot's frame (:meth:`warm_up`), so the frame finds
the caches warmer: vision 0.56-0.8 ms instead of 0.9-1.3 ms in the world composition (the render
comes between; 0.36-0.45 ms right after a warm-up), for about a frame's work of CPU more.

A composite may host the members of several robots (the world composition of a ``[[robots]]``
scenario: the simulator and every robot's organization, vision and motion): a key is local when
its suffix is and it belongs to one of those robots.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import zenoh

from nad.bus_schemas import Message, encode, topic
from nad.services.runtime.config import BusSettings
from nad.services.runtime.drops import Drops
from nad.services.runtime.inbox import (
    Delivery,
    Inbox,
    PendingQuery,
    QueryRoute,
    RawRoute,
    TypedRoute,
)
from nad.services.runtime.node import _IDLE_WAIT_S, Node, open_session
from nad.services.runtime.publisher import M, TypedPublisher
from nad.services.runtime.signals import close_session, install_stop_signals
from nad.services.runtime.ticker import TimeMode

if TYPE_CHECKING:
    from nad.services.runtime.service import OwnLoop

Route = TypedRoute | RawRoute | QueryRoute
# while the inbox never empties, every member's timers and lockstep timeouts still run this often
_SWEEP_S = 0.005


class MemberPublisher(TypedPublisher):
    """A member's publisher: the message to the members that read it (``routes``: in memory,
    queued in the shared inbox), then on the bus as any publisher's (off lockstep once the
    hand-offs waiting are dispatched: :class:`LaterPuts`)."""

    def __init__(
        self,
        pub: TypedPublisher,
        routes: list[TypedRoute],
        inbox: Inbox,
        later: LaterPuts | None = None,
    ):
        self.__dict__.update(pub.__dict__)  # the same declared publisher, seq and clock
        self.routes, self.inbox, self.later = routes, inbox, later
        self.waiting = 0  # this publisher's messages in ``later``: the next ones wait behind them

    def publish(self, msg: M, stamp: int | None = None) -> M:
        msg = self.stamped(msg, stamp)
        for route in self.routes:
            self.inbox.put(Delivery(route, self.key, None, message=msg))
        later = self.later
        if later is None:
            self.put_bytes(encode(msg))
            return msg
        later.handed += len(self.routes)
        if later.handed or self.waiting:
            self.seq += 1  # counted now: the next message's is the next one
            self.waiting += 1
            later.puts.append(functools.partial(self.put_later, msg))
        else:
            self.put_bytes(encode(msg))
        return msg

    def put_later(self, msg: Message) -> None:
        """The bus put of a message published before (stamped, its seq counted)."""
        self.waiting -= 1
        self.put_bytes(encode(msg), counted=True)


class LocalTee(MemberPublisher):
    """A member's publisher of a local key, which other members read in memory."""


class LaterPuts:
    """Off lockstep: the messages handed in memory not yet dispatched (``handed``) and the bus
    puts (and other work: :meth:`Composite.after_hand_offs`) that wait for them, in order."""

    def __init__(self) -> None:
        self.handed = 0
        self.puts: list[Callable[[], None]] = []

    def dispatched(self) -> None:
        """One message handed in memory is being dispatched (before its handler runs: what the
        handler publishes goes out at once once nothing else waits)."""
        self.handed = max(0, self.handed - 1)

    def flush(self, drained: bool = False) -> None:
        """Put what waits once no hand-off does (``drained``: the inbox is empty, so none can:
        a hand-off the full inbox refused is not waited for)."""
        if drained:
            self.handed = 0
        if self.handed or not self.puts:
            return
        puts, self.puts = self.puts, []
        for put in puts:
            put()


class Composite:
    """The session, inbox and dispatch loop that the member nodes of one process share."""

    def __init__(
        self,
        name: str,
        local: Iterable[str],
        *,
        robot: str,
        settings: BusSettings | None = None,
        time_mode: TimeMode = TimeMode.WALL,
        lockstep_timeout_s: float = 2.0,
        robots: Iterable[str] = (),
    ):
        self.name, self.robot = name, robot
        self.robots = tuple(dict.fromkeys((robot, *robots)))  # the process's own robot first
        self.local = frozenset(local)
        # the keys handed over in memory: every local suffix of every robot hosted here
        self._local_keys = frozenset(topic(s).key(r) for s in self.local for r in self.robots)
        self.settings = settings or BusSettings.from_env()
        self.time_mode, self.lockstep_timeout_s = time_mode, lockstep_timeout_s
        self.log = logging.getLogger(name)
        self.drops = Drops(self.log)  # what the shared inbox refused
        self.inbox = Inbox(
            self.drops.overflow,
            self.drops.oversized,
            limit=self.settings.inbox_messages,
            byte_limit=self.settings.inbox_bytes,
        )
        self.session: zenoh.Session | None = None
        self.members: list[Node] = []
        self._local_routes: dict[str, list[TypedRoute]] = {}
        self._owners: dict[int, Node] = {}
        # off lockstep the bus puts wait for the hand-offs (see the module)
        self.later = LaterPuts() if time_mode is not TimeMode.LOCKSTEP else None
        self._stop = threading.Event()
        self._restore_signals: Callable[[], None] | None = None
        self.keep_warm = False  # run the members' warm-ups (--low-latency, real time)
        self._warm_ups: dict[str, list[Callable[[], None]]] = {}

    # ---- members ---------------------------------------------------------------------------
    def member(
        self, name: str, time_mode: TimeMode | None = None, robot: str | None = None
    ) -> Node:
        """A new member node (not yet open) on this process's session and inbox (on the
        composite's time mode unless ``time_mode``; of the composite's robot unless ``robot``,
        then its log lines under ``robot/name``, telling the robots' services apart)."""
        node = Node(
            name,
            robot=robot or self.robot,
            log_name=f"{robot}/{name}" if robot not in (None, self.robot) else None,
            settings=self.settings,
            time_mode=time_mode or self.time_mode,
            lockstep_timeout_s=self.lockstep_timeout_s,
            composite=self,
        )
        self.members.append(node)
        return node

    def is_local(self, suffix: str, key: str) -> bool:
        """``key`` is handed over in memory: a local suffix of a robot this process hosts."""
        return suffix in self.local and key in self._local_keys

    def subscribe_local(self, key: str, route: TypedRoute) -> None:
        self._local_routes.setdefault(key, []).append(route)

    def tee(self, pub: TypedPublisher, local: bool = True) -> MemberPublisher:
        """A member's publisher: handing its messages to the members that read them when
        ``local``, putting them on the bus after the hand-offs off lockstep."""
        # the list is shared: a member that subscribes after this publisher was made still gets it
        routes = self._local_routes.setdefault(pub.key, []) if local else []
        return (LocalTee if local else MemberPublisher)(pub, routes, self.inbox, self.later)

    def own(self, route: Route, node: Node) -> None:
        self._owners[id(route)] = node

    def after_hand_offs(self, fn: Callable[[], None]) -> None:
        """``fn`` now, or off lockstep once the hand-offs waiting (and the puts queued behind
        them) are done: work for observers only, kept off camera -> wheels (vision's fields)."""
        later = self.later
        if later is None or not (later.handed or later.puts):
            fn()
            return

        def guarded() -> None:  # run from the dispatch loop: a failure is a handler's
            try:
                fn()
            except Exception:
                self.drops.handler_failed("work after the hand-offs failed")

        later.puts.append(guarded)

    # ---- warm-ups (see the module) ---------------------------------------------------------
    def on_warm_up(self, robot: str, fn: Callable[[], None]) -> None:
        """``fn`` warms a member of ``robot`` up for its next frame (run only when keep_warm)."""
        self._warm_ups.setdefault(robot, []).append(fn)

    def warm_up(self, robot: str) -> None:
        """Just before ``robot``'s next frame is made: its members' warm-ups, if keep_warm."""
        if not self.keep_warm:
            return
        fns = self._warm_ups.get(robot, [])
        for fn in list(fns):
            try:
                fn()
            except Exception:  # logged once, and that warm-up is not run again
                self.drops.handler_failed("warm-up failed, not run again", robot=robot)
                fns.remove(fn)

    # ---- lifecycle -------------------------------------------------------------------------
    def open(self) -> Composite:
        self.session = open_session(self.settings)
        return self

    def require_session(self) -> zenoh.Session:
        if self.session is None:
            raise RuntimeError(f"composite {self.name} is not open")
        return self.session

    def stop(self) -> None:
        self._stop.set()
        for node in self.members:
            node.stop()
        self.inbox.wake()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def install_signals(self) -> None:
        if self._restore_signals is None:
            self._restore_signals = install_stop_signals(self.stop, self._stop.is_set, self.log)

    def run(self, clock: OwnLoop | None = None) -> None:
        """Dispatch for every member until a signal or :meth:`stop` (Node.run, for all of them);
        with ``clock`` (a member's own loop: the simulator) that loop runs instead, and every
        member is dispatched whenever it waits (its node's ``poll`` is :meth:`poll`)."""
        self.install_signals()
        for node in self.members:
            node.announce()
        if clock is not None:
            clock.run()
            return
        while not self._stop.is_set():
            wait = min(node._timers.wait_s(_IDLE_WAIT_S) for node in self.members)
            self.poll(wait)

    def poll(self, timeout_s: float = 0.0) -> None:
        """Dispatch what is queued, for every member (up to ``timeout_s`` waiting for the first
        item), then every member's due timers and timed-out lockstep ticks: a member's own loop
        waits here (Node.poll of a member)."""
        item = self.inbox.get(timeout_s)
        swept = time.monotonic()
        while item is not None:
            self._dispatch(item)
            if time.monotonic() - swept >= _SWEEP_S:  # a steady stream never starves a timer
                self._sweep()
                swept = time.monotonic()
            item = self.inbox.get(0)
        if self.later is not None:
            self.later.flush(drained=True)
        self._sweep()

    def _dispatch(self, item: Delivery | PendingQuery) -> None:
        # A member's lockstep tick fires on the arrival that completes it (its gate's
        # on_arrival), so only its owner can have become ready; the other members' timers
        # and timeouts wait for the sweep once the inbox is empty (with the members of many
        # robots in one process, a sweep after every item cost more than the ticks).
        owner = self._owners.get(id(item.route), self.members[0])
        later = self.later
        if isinstance(item, PendingQuery):
            owner._answer(item)
        else:
            if later is not None and item.message is not None:
                later.dispatched()
            owner._deliver(item)
        owner._run_timers()
        if later is not None:
            later.flush()

    def _sweep(self) -> None:
        for node in self.members:
            node._run_timers()
            if node._ticks is not None:
                node._ticks.fire_ready()

    def close(self) -> None:
        """Close every member, then the session (signals restored)."""
        if self.later is not None and self.session is not None:
            self.later.flush(drained=True)  # nothing is dispatched any more
        for node in reversed(self.members):
            node.close()
        self.drops.log_summary()
        close_session(self.session, self._restore_signals)
        self.session, self._restore_signals = None, None
