"""Two separate processes exchange every registered message type over a router."""

from __future__ import annotations

import json
import time

import msgspec
from hypothesis import HealthCheck, given, settings

from nad.bus_schemas import TOPICS, UNSTAMPED, GoalRequest, GripperState, decode, encode
from nad.services.runtime import Node
from tests.helpers.examples import example_of
from tests.helpers.procs import REPO  # noqa: F401  (the listener runs from the repo root)
from tests.helpers.waits import poll_until


def _wait_alive(node: Node, service: str, timeout_s: float = 10.0) -> None:
    """Up and subscribed: a node's token is declared after its subscriptions."""
    if node.wait_for([service], timeout_s=timeout_s):
        raise TimeoutError(f"{service} never came up")


def _received(procs, n: int, timeout_s: float = 15.0, period_s: float = 0.1) -> list[dict]:
    deadline = time.monotonic() + timeout_s
    lines: list[dict] = []
    while time.monotonic() < deadline:
        lines = [json.loads(x) for x in procs.output("listener").splitlines() if x.startswith("{")]
        if len(lines) >= n:
            break
        time.sleep(period_s)
    return lines


def test_every_type_crosses_processes_unchanged(bus, procs):
    procs.python("listener", "-m", "tests.helpers.bus_listener")
    sent: list[tuple[str, object]] = []
    with Node("sender") as node:
        _wait_alive(node, "listener")
        pubs = {t.suffix: node.publisher(t.suffix) for t in TOPICS if not t.query}
        assert all(p.wait_matched() for p in pubs.values()), (
            "the listener's subscriptions never matched"
        )

        def sender(t):
            @settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
            @given(example_of(t.type))
            def send(msg):
                pubs[t.suffix].put_bytes(encode(msg))
                sent.append((t.key(), msg))
                if (
                    t.delivery == "latest"
                ):  # it keeps only the newest unread sample: until it is read
                    _received(procs, len(sent), timeout_s=5.0, period_s=0.005)
                else:
                    time.sleep(0.002)

            return send

        for t in TOPICS:
            if not t.query:
                sender(t)()

        # Request/reply: the listener echoes each request back.
        @settings(max_examples=8, deadline=None)
        @given(example_of(GoalRequest))
        def ask(req):
            reply = node.request("org/goal", req, timeout_s=5.0)
            assert reply.accepted
            assert decode(GoalRequest, reply.message.encode()) == req

        ask()

    got = _received(procs, len(sent))
    assert len(got) == len(sent)
    by_key: dict[str, list] = {}
    for line in got:
        by_key.setdefault(line["key"], []).append(line["msg"])
    for key, msg in sent:
        assert msgspec.to_builtins(msg) == by_key[key].pop(0), key
    assert all(not rest for rest in by_key.values())


def test_malformed_payload_is_dropped_logged_and_counted(bus, procs):
    procs.python("listener", "-m", "tests.helpers.bus_listener")
    with Node("sender") as node:
        _wait_alive(node, "listener")
        pub = node.publisher("sensors/gripper")
        assert pub.wait_matched()
        pub.put_bytes(b'{"header": {"stamp": 1, "seq": 0, "source": "x"}, "arm": "high"}')
        pub.put_bytes(b"\x00\xff not json")
        good = pub.publish(
            GripperState(header=UNSTAMPED, arm=0.5, opening=1.0, object_present=False), 5
        )
    got = _received(procs, 1)
    assert [g["msg"] for g in got] == [msgspec.to_builtins(good)]
    poll_until(lambda: '"nad/khepera/sensors/gripper": 2' in procs.errors("listener"), 5, 0.1)
    log = procs.errors("listener")
    drops = [line for line in log.splitlines() if "dropped malformed message" in line]
    assert len(drops) == 2, log
    assert "field 'arm'" in drops[0] and "nad/khepera/sensors/gripper" in drops[0]
    assert '"nad/khepera/sensors/gripper": 2' in log
    assert procs.procs[-1][1].poll() is None  # still running
