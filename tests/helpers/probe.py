"""A quiet node that watches a test's bus from the side."""

from __future__ import annotations

from nad.services.runtime import BusSettings, Node

__all__ = ["probe"]


def probe(port: int, **node_args) -> Node:
    """A node named ``probe`` on the router at 127.0.0.1:PORT that announces no liveliness and
    puts no log lines on the bus (so it changes nothing of what a run sees); ``node_args`` go to
    :class:`Node` (``robot=...``). Use it as a context manager."""
    settings = BusSettings(connect=(f"tcp/127.0.0.1:{port}",))
    return Node("probe", settings=settings, alive=False, bus_log=False, **node_args)
