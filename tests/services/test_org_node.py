"""The organization node on the bus: goals are requests with a clear reply, and they drive the sequence."""

from __future__ import annotations

import subprocess
import sys
import time

from nad.bus_schemas import GoalRequest
from nad.services.runtime import Node
from tests.helpers.procs import REPO


def _until(node: Node, cond, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        node.poll(0.05)
    return cond()


def test_goal_requests_over_the_bus(bus, procs):
    procs.service("organization", "--period", "0.02")
    statuses, behaviors = [], []
    with Node("console") as node:
        node.subscribe("org/goal/status", lambda m, _k: statuses.append(m))
        node.subscribe("org/behaviors", lambda m, _k: behaviors.append(m))
        assert not node.wait_for(["organization"], 20)  # announced once it is wired

        r = subprocess.run(
            [sys.executable, "-m", "nad.tools.nad", "goal", "fly"],
            capture_output=True,
            text=True,
            cwd=REPO,
            timeout=30,
        )
        assert r.returncode == 1
        assert (
            r.stdout.startswith("rejected: unknown goal 'fly'; valid goals:")
            and "deliver(" in r.stdout
        )

        reply = node.request(
            "org/goal",
            GoalRequest(
                action="set", goal="deliver", params={"object": "green", "ground": "nowhere"}
            ),
        )
        assert not reply.accepted and "lightblue" in reply.message

        reply = node.request(
            "org/goal",
            GoalRequest(
                action="set", goal="deliver", params={"object": "green", "ground": "lightblue"}
            ),
        )
        assert reply.accepted and set(reply.sources) == {87, 92, 104}
        assert _until(
            node, lambda: any(s.state == "active" and s.goal == "deliver" for s in statuses)
        )
        # With no robot attached the colours are still determined: the default neuron's context.
        assert _until(node, lambda: any(b.target_color == "green" for b in behaviors))

        reply = node.request("org/goal", GoalRequest(action="cancel"))
        assert reply.accepted
        assert _until(node, lambda: any(s.state == "cancelled" for s in statuses))
        n = len(behaviors)
        assert _until(node, lambda: len(behaviors) > n + 10)
        assert behaviors[-1].active == []  # cancel brings every motor neuron to rest
