"""What a service's ``build(node, settings)`` may use of its node, as a ``typing.Protocol``.

Two kinds of node satisfy it: the bus ``Node`` (``node.py``, a Zenoh session) and the in-process
``LocalNode`` (``local.py``, the lockstep system of ``nad eval``). A service typed against
``ServiceNode`` runs unchanged on either; mypy checks that both kinds keep satisfying it (the
assignments at the bottom).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Protocol, Unpack

from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.runtime.inbox import Handler
from nad.services.runtime.node_base import PublishOptions
from nad.services.runtime.publisher import M
from nad.services.runtime.tick_driver import TickHandler
from nad.services.runtime.ticker import TimeMode


class Publishes(Protocol):
    """What the services call on a publisher: ``publish(msg, stamp)`` returns the message sent."""

    def publish(self, msg: M, stamp: int | None = None) -> M: ...


def is_read(pub: Publishes) -> bool:
    """Does anyone read what ``pub`` publishes? Always on the bus (a recorder or console may
    listen at any time); in-process (``LocalPublisher.read``) only while a node takes the topic
    as a tick input or a subscriber listens, so a message only observers read (``nad eval``
    has none) need not even be built."""
    return getattr(pub, "read", True)


class ServiceNode(Protocol):
    """The node a service is built on: its name and robot, a logger, the time mode, typed
    publishers and subscriptions, a queryable, a lockstep tick and wall-clock timers."""

    name: str
    robot: str
    log: logging.Logger
    time_mode: TimeMode

    def key(self, suffix: str, robot: str | None = None) -> str: ...

    def publisher(self, suffix: str, **options: Unpack[PublishOptions]) -> Publishes: ...

    def subscribe(self, suffix: str, handler: Handler, *, robot: str | None = None) -> None: ...

    def drop_malformed(
        self, key: str, reason: str, what: str = "dropped malformed message"
    ) -> None: ...

    def queryable(self, suffix: str, handler: Callable[[Any], Any]) -> None: ...

    def on_tick(
        self, inputs: Mapping[str, int], fn: TickHandler, period_s: float = CONTROL_TICK
    ) -> None: ...

    def every(self, period_s: float, fn: Callable[[], None]) -> None: ...

    def now_ns(self) -> int: ...


if TYPE_CHECKING:  # mypy: both kinds of node satisfy the protocol
    from nad.services.runtime.local import LocalNode
    from nad.services.runtime.node import Node

    def _satisfied(bus: Node, local: LocalNode) -> tuple[ServiceNode, ServiceNode]:
        return bus, local
