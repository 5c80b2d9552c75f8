"""Byte budgets over a real router: Zenoh's own message cap from the registry, oversize requests."""

from __future__ import annotations

import json
import time

import zenoh

from nad.bus_schemas.registry import MAX_MESSAGE_BYTES, topic
from nad.services.runtime import Node
from nad.services.runtime.config import ZENOH_MAX_MESSAGE, BusSettings, zenoh_config


def test_every_session_takes_no_message_bigger_than_any_key_may_carry(tmp_path):
    def rx_max(settings: BusSettings) -> int:
        return json.loads(zenoh_config(settings).get_json("transport/link/rx/max_message_size"))

    assert MAX_MESSAGE_BYTES < ZENOH_MAX_MESSAGE <= MAX_MESSAGE_BYTES + 2**20
    for mode in ("client", "peer", "router"):
        assert rx_max(BusSettings.for_mode(mode)) == ZENOH_MAX_MESSAGE
    lower = tmp_path / "z.json5"
    lower.write_text("{transport: {link: {rx: {max_message_size: 100000}}}}")
    assert rx_max(BusSettings.for_mode("client", zenoh_config_file=str(lower))) == 100000


def _until(cond, node: Node, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < deadline:
        node.poll(0.05)


def test_a_message_over_the_cap_never_reaches_a_service_and_the_link_stays_up(bus):
    got: list[int] = []
    with Node("victim", bus_log=False) as victim, Node("sender", bus_log=False) as sender:
        victim.subscribe_raw("nad/khepera/x/**", lambda _k, p, _e: got.append(len(p)))
        pub = sender.session.declare_publisher(
            "nad/khepera/x/y", congestion_control=zenoh.CongestionControl.BLOCK
        )
        deadline = time.monotonic() + 10
        while not got and time.monotonic() < deadline:  # until the subscription is known
            pub.put(b"p")
            victim.poll(0.05)
        pub.put(b"x" * (ZENOH_MAX_MESSAGE + 1))
        pub.put(b"after")
        _until(lambda: 5 in got, victim)
    assert got and 5 in got, got
    assert max(got) < ZENOH_MAX_MESSAGE
    assert not victim.drops.oversize  # dropped by Zenoh, before any callback


def test_an_oversize_request_is_answered_with_an_error_and_counted(bus):
    t = topic("org/goal")
    with Node("organization", bus_log=False) as org, Node("asker", bus_log=False) as asker:
        calls: list[object] = []
        org.queryable("org/goal", calls.append)
        replies: list[str] = []
        deadline = time.monotonic() + 10
        while not replies and time.monotonic() < deadline:  # until the queryable is known
            for r in asker.session.get(t.key(), payload=b"{" + b" " * t.max_bytes, timeout=1.0):
                replies.append(r.err.payload.to_string() if r.err is not None else "ok")
        org.poll(0)
    assert replies and all("over the" in r for r in replies), replies
    assert org.drops.oversize[t.key()] >= 1 and calls == []
