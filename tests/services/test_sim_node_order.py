"""The simulator's order of a tick's messages: the clock first by default (lockstep, the
in-process system), and in its own real-time loop the clock last, after the robots' messages
were dispatched, each robot's frame last with its warm-ups just before the render."""

from __future__ import annotations

from nad.services.sim.node import SimNode
from nad.services.sim.settings import SimSettings
from nad.sim.world import World


class _Composite:
    def __init__(self, log: list[str]):
        self.log = log

    def warm_up(self, robot: str) -> None:
        self.log.append(f"warm-up {robot}")


class _Node:
    """Stands in for a member node of a composed process: logs what it is asked, in order."""

    robot = "khepera"

    def __init__(self):
        self.log: list[str] = []
        self.sim_time_ns = 0
        self.composite = _Composite(self.log)

    def publisher(self, suffix, robot=None, **_options):
        log, name = self.log, suffix if robot is None else f"{robot}/{suffix}"

        class Pub:
            def publish(self, msg, stamp=None):
                log.append(name)

        return Pub()

    def subscribe(self, suffix, handler, robot=None):
        pass

    def poll(self, timeout_s=0.0):
        self.log.append("dispatch")


def _sim(scenario: str) -> tuple[SimNode, _Node]:
    node = _Node()
    return SimNode(
        node, World.from_scenario(scenario), SimSettings.from_argv(["--scenario", scenario])
    ), node  # type: ignore[arg-type]


SENSORS = ["sensors/proximity", "sensors/odometry", "sensors/gripper"]


def test_by_default_the_clock_comes_first_and_nothing_is_dispatched():
    sim, node = _sim("task1a")
    sim.publish()
    assert node.log == ["clock", *SENSORS, "camera/image", "sim/truth"]


def test_in_real_time_each_robots_frame_goes_through_before_the_clock():
    sim, node = _sim("task1a")
    sim.publish(real_time=True)
    assert node.log == [*SENSORS, *_frame("khepera"), "clock"]
    sim, node = _sim("duo")  # two robots: each one's frame dispatched before the next render
    sim.publish(real_time=True)
    assert node.log == [
        *(f"r1/{s}" for s in SENSORS),
        *_frame("r1", "r1/"),
        *(f"r2/{s}" for s in SENSORS),
        *_frame("r2", "r2/"),
        "clock",
    ]


def _frame(robot: str, prefix: str = "") -> list[str]:
    return [f"{prefix}sim/truth", f"warm-up {robot}", f"{prefix}camera/image", "dispatch"]
