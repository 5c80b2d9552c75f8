"""The inbox's cost per message: Zenoh's callback handing a sample over, the node thread taking it.

Run: python bench/bench_inbox.py [--messages N] [--runs R]
Prints CPU ns per message (the best of R runs: a shared host's load only adds) for a control key (queued) and a latest key (slot), each beside its floor:
the same hand-off through a bare ``queue.SimpleQueue`` with no bounds at all (what any inbox
costs at least), and the ratio. Also the cost of dropping an oversize payload (no copy, no
decoding). Fake samples stand in for Zenoh's (the bus itself is bench/bus_floor.py's floor).
"""

from __future__ import annotations

import argparse
import logging
import queue
import time

from nad.bus_schemas import topic
from nad.services.runtime.drops import Drops
from nad.services.runtime.inbox import Delivery, Inbox, TypedRoute

PAYLOAD = b'{"header":{"stamp":1,"seq":1,"source":"sim"},"values":[0,0,0,0,0,0,0,0]}' * 3


class _Payload(bytes):
    """Zenoh's payload: its length a native call, its bytes a copy."""

    def to_bytes(self) -> bytes:
        return bytes(self)


class _Sample:
    def __init__(self, key: str, data: bytes):
        self.key_expr, self.payload, self.encoding = key, _Payload(data), "application/json"


def _inbox_ns(suffix: str, n: int, data: bytes = PAYLOAD) -> float:
    t = topic(suffix)
    drops = Drops(logging.getLogger("bench"))
    drops.log.disabled = True
    inbox = Inbox(drops.overflow, drops.oversized)
    on_sample = inbox.subscriber_callback(
        TypedRoute(t, lambda m, k: None), latest=t.delivery == "latest"
    )
    sample = _Sample(t.key(), data)
    t0 = time.thread_time_ns()
    for _ in range(n):
        on_sample(sample)
        item = inbox.get(0)
        if item is not None and item.payload is None:
            inbox.take_latest(item.key)
    return (time.thread_time_ns() - t0) / n


def _floor_ns(suffix: str, n: int) -> float:
    """The same hand-off with no bound, no byte count, no size check."""
    t = topic(suffix)
    q: queue.SimpleQueue = queue.SimpleQueue()
    route, sample = TypedRoute(t, lambda m, k: None), _Sample(t.key(), PAYLOAD)
    t0 = time.thread_time_ns()
    for _ in range(n):
        q.put_nowait(
            Delivery(route, str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding))
        )
        q.get_nowait()
    return (time.thread_time_ns() - t0) / n


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--messages", type=int, default=50_000)
    p.add_argument("--runs", type=int, default=15)
    args = p.parse_args()
    for suffix in ("sensors/proximity", "camera/image"):
        figure = min(_inbox_ns(suffix, args.messages) for _ in range(args.runs))
        floor = min(_floor_ns(suffix, args.messages) for _ in range(args.runs))
        print(
            f"inbox hand-off, {suffix} ({topic(suffix).delivery}): {figure:.0f} ns/msg, "
            f"floor (bare SimpleQueue) {floor:.0f} ns/msg, ratio {figure / floor:.2f}"
        )
    big = b"x" * (topic("sensors/proximity").max_bytes + 1)
    dropped = min(_inbox_ns("sensors/proximity", args.messages, big) for _ in range(args.runs))
    print(f"oversize payload dropped before copying: {dropped:.0f} ns/msg")


if __name__ == "__main__":
    main()
