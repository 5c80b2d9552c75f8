"""The simulator node with several robots: each robot's sensors and truth on its own keys, its
commands from its own keys, and --until-goal ends only when every robot's goal settled."""

from __future__ import annotations

from nad.bus_schemas import Header, WheelCommand
from nad.services.sim.node import SimNode
from nad.services.sim.settings import UNTIL_GOAL_SETTLE, SimSettings
from nad.sim.world import World
from tests.helpers.messages import goal_status


class _Bus:
    """Stands in for the Node: what goes out on which robot's key, and who listens where."""

    def __init__(self):
        self.sent: dict[tuple[str | None, str], list] = {}
        self.handlers: dict[tuple[str | None, str], object] = {}
        self.sim_time_ns = 0

    def publisher(self, suffix, robot=None, **_options):
        box = self.sent.setdefault((robot, suffix), [])

        class Pub:
            def publish(self, msg, stamp=None):
                box.append(msg)

        return Pub()

    def subscribe(self, suffix, handler, robot=None):
        self.handlers[(robot, suffix)] = handler


def _sim(*argv: str) -> tuple[SimNode, _Bus]:
    bus = _Bus()
    return SimNode(
        bus, World.from_scenario("duo"), SimSettings.from_argv(["--scenario", "duo", *argv])
    ), bus


def test_each_robot_publishes_on_its_own_keys_and_obeys_its_own_commands():
    sim, bus = _sim()
    sim.publish()
    (t1,), (t2,) = bus.sent[("r1", "sim/truth")], bus.sent[("r2", "sim/truth")]
    assert (round(t1.robot.x, 2), round(t2.robot.x, 2)) == (0.2, 2.0)
    assert len(bus.sent[(None, "clock")]) == 1 and ("r2", "camera/image") in bus.sent
    assert not any(robot is None for robot, suffix in bus.sent if suffix != "clock")
    header = Header(stamp=0, seq=0, source="motion")
    bus.handlers[("r2", "cmd/wheels")](WheelCommand(header=header, left=0.1, right=-0.1), "k")
    assert (sim.commands_of["r2"].left, sim.commands_of["r1"].left) == (0.1, 0.0)


def test_until_goal_waits_for_every_robots_goal():
    sim, bus = _sim("--until-goal")

    def status(state):
        return goal_status(state, sim.tick)

    sim.tick = 50
    bus.handlers[("r1", "org/goal/status")](status("reached"), "k")
    assert sim.end_tick is None  # r2 still works
    sim.tick = 80
    bus.handlers[("r2", "org/goal/status")](status("reached"), "k")
    assert sim.end_tick == 80 + UNTIL_GOAL_SETTLE


def test_lockstep_waits_for_every_robots_commands_under_their_own_names():
    sim, bus = _sim("--lockstep")
    assert set(sim.commands_in.gate.inputs) == {
        f"{r}/cmd/{c}" for r in ("r1", "r2") for c in ("wheels", "arm", "gripper")
    }
    assert ("r2", "cmd/gripper") in bus.handlers
