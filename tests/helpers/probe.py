"""A quiet node that watches a test's bus from the side."""

from __future__ import annotations

import subprocess
import time

from nad.services.runtime import BusSettings, Node

__all__ = ["poll_until_exit", "probe"]


def probe(port: int, **node_args) -> Node:
    """A node named ``probe`` on the router at 127.0.0.1:PORT that announces no liveliness and
    puts no log lines on the bus (so it changes nothing of what a run sees); ``node_args`` go to
    :class:`Node` (``robot=...``). Use it as a context manager."""
    settings = BusSettings(connect=(f"tcp/127.0.0.1:{port}",))
    return Node("probe", settings=settings, alive=False, bus_log=False, **node_args)


def poll_until_exit(
    node: Node, proc: subprocess.Popen, timeout_s: float, after_s: float
) -> int | None:
    """Take ``node``'s messages until ``proc`` has ended (``timeout_s`` at most), then for
    ``after_s`` more: what it published last is still on its way when it exits. Its exit code
    (None: it still runs)."""
    deadline = time.monotonic() + timeout_s
    while proc.poll() is None and time.monotonic() < deadline:
        node.poll(0.05)
    node.poll(after_s)
    return proc.poll()
