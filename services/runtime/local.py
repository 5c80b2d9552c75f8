"""The in-process bus: services wired to each other without Zenoh, in one thread, in lockstep.

A :class:`LocalBus` holds one robot's messages of the current and the previous tick by topic
suffix and stamp, and calls its subscribers on delivery. A :class:`LocalNode` is a
:class:`~nad.services.runtime.service_node.ServiceNode` on it (publishers stamp and count ``seq``
as ``TypedPublisher`` does), so a service's ``build(node, settings)`` runs unchanged; the caller
(``nad eval``'s in-process system) fires each node's tick. :class:`SimLocalNode` is the
simulator's: it publishes on every robot's bus.
"""

from __future__ import annotations

import logging
from collections import defaultdict
from collections.abc import Callable, Mapping
from typing import Any, Unpack

import msgspec

from nad.bus_schemas import UNSTAMPED, Header, topic
from nad.bus_schemas.registry import DEFAULT_ROBOT
from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.runtime.drops import Drops
from nad.services.runtime.inbox import Handler
from nad.services.runtime.node_base import NodeBase, PublishOptions
from nad.services.runtime.publisher import M, stamped
from nad.services.runtime.service_node import Publishes
from nad.services.runtime.tick_driver import TickHandler
from nad.services.runtime.ticker import TimeMode

SIM = "sim"


class LocalBus:
    """Messages of the current and the previous tick, by topic suffix and stamp."""

    def __init__(self, robot: str = DEFAULT_ROBOT) -> None:
        self.robot = robot
        self.subscribers: dict[str, list[Handler]] = defaultdict(list)
        self.by_stamp: dict[str, dict[int, Any]] = defaultdict(dict)
        self.inputs: set[str] = set()  # the suffixes some node takes as a tick input
        self._at: dict[int, set[str]] = {}  # stamp -> the suffixes delivered with it
        self._keys: dict[str, str] = {}  # suffix -> this robot's key, made once

    def read(self, suffix: str) -> bool:
        """Does a node take ``suffix`` as a tick input, or a subscriber listen to it?"""
        return suffix in self.inputs or bool(self.subscribers.get(suffix))

    def deliver(self, suffix: str, msg: Any) -> None:
        stamp = msg.header.stamp
        self.by_stamp[suffix][stamp] = msg
        at = self._at.get(stamp)
        if at is None:
            at = self._at[stamp] = set()
        at.add(suffix)
        handlers = self.subscribers.get(suffix)
        if handlers:
            key = self._keys.get(suffix)
            if key is None:
                key = self._keys[suffix] = topic(suffix).key(self.robot)
            for handler in handlers:
                handler(msg, key)

    def get(self, suffix: str, stamp: int | None) -> Any:
        return None if stamp is None else self.by_stamp[suffix].get(stamp)

    def forget_before(self, stamp: int) -> None:
        """Drop every message stamped before ``stamp`` (by stamp: a tick's topics at once)."""
        for s in tuple(self._at):  # a tuple, not a comprehension: no frame of its own
            if s < stamp:
                for suffix in self._at.pop(s):
                    del self.by_stamp[suffix][s]


class LocalPublisher:
    """``publish(msg, stamp)`` like the runtime's TypedPublisher, delivered in-process (by
    ``LocalBus.deliver``, which bench_eval.py's digest watches); ``stamped``'s check and
    replace are done here, with the topic's type and suffix looked up once."""

    def __init__(self, bus: LocalBus, suffix: str, source: str) -> None:
        self.bus, self.topic, self.source = bus, topic(suffix), source
        self.seq = 0
        self._type, self._suffix = self.topic.type, suffix

    @property
    def read(self) -> bool:
        """Anyone reads this topic here (``service_node.is_read``)."""
        return self.bus.read(self.topic.suffix)

    def publish(self, msg: M, stamp: int | None = None) -> M:
        if type(msg) is not self._type:
            stamped(self.topic, msg, UNSTAMPED)  # raises the TypeError it names
        header = Header(stamp=0 if stamp is None else stamp, seq=self.seq, source=self.source)
        msg = msgspec.structs.replace(msg, header=header)
        self.seq += 1
        self.bus.deliver(self._suffix, msg)
        return msg


class LocalNode(NodeBase):
    """A :class:`ServiceNode` on a :class:`LocalBus`: what the services' build functions use of
    ``Node``, in lockstep; the caller fires ``tick_fn`` with the inputs of ``tick_inputs``."""

    time_mode = TimeMode.LOCKSTEP

    def __init__(self, bus: LocalBus, name: str) -> None:
        self.bus, self.name, self.robot = bus, name, bus.robot
        self.log = logging.getLogger(name)
        self.drops = Drops(self.log)
        self.stopping = False
        self.tick_inputs: dict[str, int] = {}
        self.tick_fn: TickHandler | None = None
        self.queries: dict[str, Callable[[Any], Any]] = {}

    def publisher(self, suffix: str, **options: Unpack[PublishOptions]) -> Publishes:
        buses = self._buses_of(suffix, options.get("robot"))
        pubs = [LocalPublisher(bus, suffix, options.get("source") or self.name) for bus in buses]
        return pubs[0] if len(pubs) == 1 else _Fanout(pubs)

    def subscribe(self, suffix: str, handler: Handler, *, robot: str | None = None) -> None:
        self._bus_of(robot).subscribers[suffix].append(handler)

    def _bus_of(self, robot: str | None) -> LocalBus:
        """The bus of ``robot``'s keys: a robot's node has its own only."""
        return self.bus

    def _buses_of(self, suffix: str, robot: str | None) -> list[LocalBus]:
        """The buses a publisher of ``suffix`` delivers on."""
        return [self._bus_of(robot)]

    def queryable(self, suffix: str, handler: Callable[[Any], Any]) -> None:
        self.queries[suffix] = handler

    def on_tick(
        self, inputs: Mapping[str, int], fn: TickHandler, period_s: float = CONTROL_TICK
    ) -> None:
        if any(lag not in (0, 1) for lag in inputs.values()):  # as the bus's ticker refuses
            raise ValueError("lockstep input lag must be 0 or 1")
        self.tick_inputs, self.tick_fn = dict(inputs), fn
        self.bus.inputs.update(inputs)

    def every(self, period_s: float, fn: Callable[[], None]) -> None:
        raise RuntimeError(f"{self.name}: an in-process node runs in lockstep and has no timers")

    def now_ns(self) -> int:
        """The newest clock stamp on its bus (0 before the first tick)."""
        return max(self.bus.by_stamp["clock"], default=0)


class SimLocalNode(LocalNode):
    """The simulator's node: ``robot=`` picks that robot's bus; the clock goes to every bus."""

    def __init__(self, buses: Mapping[str, LocalBus], default: str) -> None:
        super().__init__(buses[default], SIM)
        self.buses = buses

    def _bus_of(self, robot: str | None) -> LocalBus:
        return self.buses[robot or self.robot]

    def _buses_of(self, suffix: str, robot: str | None) -> list[LocalBus]:
        """A robot's key on that robot's bus, a shared one (the clock) on every bus."""
        if topic(suffix).per_robot:
            return [self._bus_of(robot)]
        return list(self.buses.values())


class _Fanout:
    """One publisher for every robot's bus (the shared clock); each keeps its own seq."""

    def __init__(self, pubs: list[LocalPublisher]) -> None:
        self.pubs = pubs

    @property
    def read(self) -> bool:
        return any(p.read for p in self.pubs)

    def publish(self, msg: M, stamp: int | None = None) -> M:
        for p in self.pubs:
            out = p.publish(msg, stamp)
        return out
