"""The simulator node: lockstep never hangs without commands, and a bad scenario is a clear error."""

from __future__ import annotations

from pathlib import Path

from nad import sim
from nad.services.runtime import Node
from tests.helpers.probe import poll_until_exit

SCENARIOS = Path(sim.__file__).parent / "scenarios"


def test_lockstep_without_commands_reports_and_goes_on(bus, procs):
    ticks = []
    with Node("watch") as node:
        node.subscribe("clock", lambda m, _k: ticks.append(m.tick))
        node.sync()  # the router knows the subscription before the simulator's first tick
        p = procs.service(
            "sim",
            "--scenario",
            "task1a",
            "--lockstep",
            "--lockstep-timeout",
            "0.3",
            "--duration",
            "0.225",
        )
        assert poll_until_exit(node, p, 20, 0.3) == 0
    assert ticks == [0, 1, 2, 3, 4]
    warnings = [line for line in procs.errors("sim").splitlines() if "commands missing" in line]
    assert len(warnings) == 5 and "missing=cmd/wheels,cmd/arm,cmd/gripper" in warnings[0]


def test_bad_scenario_names_file_and_field(bus, procs, tmp_path):
    bad = tmp_path / "bad.toml"
    shipped = (SCENARIOS / "task1a.toml").read_text()
    bad.write_text(shipped.replace("[robot]", "[robot]\nwheelz = 3", 1))
    p = procs.service("sim", "--scenario", str(bad))
    assert p.wait(timeout=20) == 2
    err = procs.errors("sim")
    assert str(bad) in err and "wheelz" in err


class _Recorder:
    """Stands in for the Node: keeps what each publisher sends."""

    def __init__(self):
        self.sent: dict[str, list] = {}
        self.sim_time_ns = 0

    def publisher(self, suffix, **_options):
        box = self.sent.setdefault(suffix, [])

        class Pub:
            def publish(self, msg, stamp=None):
                box.append(msg)

        return Pub()

    def subscribe(self, suffix, handler):
        pass


def test_truth_carries_the_contacts_of_the_world():
    from nad.services.sim.node import SimNode
    from nad.services.sim.settings import SimSettings
    from nad.sim.world import Commands
    from tests.sim.sim_testkit import make_world, run

    world = make_world(robot={"x": 0.8, "y": 0.5})
    run(world, Commands(0.2, 0.2), 3.0)  # drive into the wall at x = 1.0
    assert world.contacts() >= 1
    fake = _Recorder()
    # the simulator's own options and defaults, as its CLI gives them
    settings = SimSettings.from_argv(["--scenario", "unused: the world is given"])
    SimNode(fake, world, settings).publish()
    (truth,) = fake.sent["sim/truth"]
    assert truth.contacts == world.contacts()


def test_truth_says_where_each_scripted_mover_is_and_the_console_draws_it_there():
    from nad.bus_schemas.robot import CONTROL_TICK
    from nad.services.console.core import ConsoleCore, Cursor
    from nad.services.console.scene import describe_scenario
    from nad.services.sim.node import SimNode
    from nad.services.sim.settings import SimSettings
    from nad.sim.scenario import load_scenario
    from nad.sim.world import Commands, World

    world = World(load_scenario("occluded"))
    node = SimNode(_Recorder(), world, SimSettings.from_argv(["--scenario", "occluded"]))
    for _ in range(45):  # about 2 s: the occluder is on its way across
        world.step(Commands(0.0, 0.0), CONTROL_TICK)
    node.publish()
    (truth,) = node.node.sent["sim/truth"]
    ((name, (x, y)),) = world.movers.poses().items()
    assert [(m.name, m.x, m.y) for m in truth.movers] == [("occluder", x, y)] and name == "occluder"
    assert y > 0.182 + 0.05  # it moved from its path's first point
    shapes = describe_scenario("occluded")["movers"]
    assert [(m["name"], m["shape"], m["width"]) for m in shapes] == [("occluder", "box", 0.18)]
    core, cursor = ConsoleCore({"n": 0, "sha256": "", "path": "x"}), Cursor()
    core.on_truth(truth)
    drawn = core.frame(cursor)["world"]["movers"]
    assert drawn == [{"name": "occluder", "x": round(x, 4), "y": round(y, 4)}]
