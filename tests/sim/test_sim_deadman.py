"""The simulator on the bus in real time stops the wheels when wheel commands stop coming, and
ends ``--until-goal`` a few ticks after the goal settled."""

from __future__ import annotations

import time
from types import SimpleNamespace

from nad.bus_schemas import GoalStatus, Header, WheelCommand
from nad.services.sim import node as sim_node
from nad.services.sim.node import UNTIL_GOAL_SETTLE, SimNode
from nad.services.sim.settings import SimSettings
from nad.sim.world import World
from tests.helpers.messages import goal_status


class StubNode:
    """Just what SimNode's constructor wires: publishers and subscriptions, kept for the test."""

    def __init__(self):
        self.handlers, self.sim_time_ns, self.stopping = {}, 0, False

    def publisher(self, suffix, **_options):
        return None

    def subscribe(self, suffix, handler):
        self.handlers[suffix] = handler


def _sim(*argv: str) -> tuple[SimNode, StubNode]:
    node = StubNode()
    return SimNode(
        node, World.from_scenario("task1a"), SimSettings.from_argv(["--scenario", "task1a", *argv])
    ), node


def _wheels(left: float, right: float) -> WheelCommand:
    return WheelCommand(header=Header(stamp=0, seq=0, source="motion"), left=left, right=right)


def test_wheels_stop_once_commands_are_older_than_the_deadman(monkeypatch):
    now = [1000.0]  # the node's monotonic clock, moved by the test: no wall-clock window
    monkeypatch.setattr(
        sim_node, "time", SimpleNamespace(monotonic=lambda: now[0], perf_counter=time.perf_counter)
    )
    sim, node = _sim("--deadman", "0.05")
    node.handlers["cmd/wheels"](_wheels(0.05, 0.04), "k")
    now[0] += 0.04
    sim._deadman()
    assert (sim.commands.left, sim.commands.right) == (0.05, 0.04)  # fresh: kept
    now[0] += 0.02
    sim._deadman()
    assert (sim.commands.left, sim.commands.right) == (0.0, 0.0) and sim.deadman_stops == 1
    node.handlers["cmd/wheels"](_wheels(0.02, 0.02), "k")
    sim._deadman()
    assert sim.commands.left == 0.02  # a new command drives again


def test_until_goal_ends_after_the_goal_settles_unless_a_new_goal_comes():
    sim, node = _sim("--until-goal")

    def status(state: str) -> GoalStatus:
        return goal_status(state, sim.tick)

    sim.tick = 100
    node.handlers["org/goal/status"](status("reached"), "k")
    assert sim.end_tick == 100 + UNTIL_GOAL_SETTLE
    node.handlers["org/goal/status"](status("active"), "k")
    assert sim.end_tick is None
    assert "org/goal/status" not in _sim()[1].handlers
