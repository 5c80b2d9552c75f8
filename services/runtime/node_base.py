"""What both kinds of node (the bus ``Node`` and the in-process ``LocalNode``) share: a topic's
key, the options of a publisher, and the count of malformed messages."""

from __future__ import annotations

from typing import TypedDict

from nad.bus_schemas import topic
from nad.services.runtime.drops import Drops


class PublishOptions(TypedDict, total=False):
    """The keyword options of ``publisher(suffix, **options)``, each None or left out by default.

    robot:    whose key the topic is published on (default: the node's robot);
    source:   the header's ``source`` (default: the node's name);
    lossless: a latest topic blocks rather than drops under congestion (default: in lockstep);
              in memory nothing drops, so ``LocalNode`` takes it for the protocol's sake.
    """

    robot: str | None
    source: str | None
    lossless: bool | None


class NodeBase:
    """The methods a node derives from its ``robot`` and its ``drops`` alone."""

    robot: str
    drops: Drops

    def key(self, suffix: str, robot: str | None = None) -> str:
        """The key of topic ``suffix`` of this node's robot (or of ``robot``)."""
        return topic(suffix).key(robot or self.robot)

    def drop_malformed(
        self, key: str, reason: str, what: str = "dropped malformed message"
    ) -> None:
        """Count and log (``what: reason``) a message from ``key`` that a handler found unusable."""
        self.drops.malformed_message(key, reason, what)
