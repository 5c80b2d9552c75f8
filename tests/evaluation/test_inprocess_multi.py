"""The in-process system of several robots: duo's two deliveries, each robot on its own bus,
the same run twice."""

from __future__ import annotations

import pytest

from nad.tools.evaluation.inprocess import InProcessSystem

# the whole system run to its goal in one process (nad eval's): an end-to-end test, not a unit one
pytestmark = pytest.mark.e2e


def _run() -> tuple[dict[str, list[tuple[str, int]]], list, InProcessSystem]:
    system = InProcessSystem("duo", None)
    statuses: dict[str, list[tuple[str, int]]] = {"r1": [], "r2": []}
    truths = []
    for r in statuses:
        system.subscribe(
            "org/goal/status", lambda m, _k, r=r: statuses[r].append((m.state, m.step)), robot=r
        )
        system.subscribe(
            "sim/truth", lambda m, k: truths.append((k, m.tick, m.robot.x, m.robot.y)), robot=r
        )
    for _ in range(600):
        system.step()
        if all(("reached" in {s for s, _ in v}) for v in statuses.values()):
            break
    return statuses, truths, system


def test_two_robots_in_one_process_deliver_their_bricks_alike_twice():
    (statuses, truths, system), again = _run(), _run()
    assert statuses == again[0] and truths == again[1]
    for r in ("r1", "r2"):
        assert statuses[r][0] == ("active", 0) and "reached" in {s for s, _ in statuses[r]}, (
            statuses[r]
        )
    patches = {b.name: b.patch for b in system.world.truth()[1]}
    assert patches == {"green": "lightblue", "blue": "lightyellow"}
    assert {k for k, *_ in truths} == {"nad/r1/sim/truth", "nad/r2/sim/truth"}
