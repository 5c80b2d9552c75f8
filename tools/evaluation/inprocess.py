"""The whole system in one process, without the bus: the nodes' own code, in lockstep order.

Each service's ``build(node, settings)`` (organization, vision, motion) and the simulator's
``SimNode`` are wired to a ``LocalNode`` (``nad.services.runtime.local``, the in-process bus)
instead of a Zenoh session. Every tick runs exactly
what a lockstep ``nad run`` runs: the simulator publishes the clock and the sensors of tick k,
then each service fires with its inputs of tick k (lag 0) or k - 1 (lag 1), in the order their
lag-0 inputs demand, and the simulator steps with motion's commands of tick k. The services'
input tables (their ``INPUTS``) and the firing order come from the dataflow's declaration
(``nad.services.dataflow``), as the nodes' own do, so the two can never disagree;
a test compares the streams of both on the same scenario.

Used by ``nad eval``: a run costs only the services' compute, with no processes or sockets.
A scenario of several robots (``[[robots]]``) gets an organization, vision and motion per robot,
each on a bus of its robot's own; the simulator publishes on every robot's bus and one clock.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, cast

from nad.bus_schemas import GoalRequest
from nad.bus_schemas.registry import DEFAULT_ROBOT
from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.dataflow import firing_order
from nad.services.runtime.inbox import Handler
from nad.services.runtime.local import SIM, LocalBus, LocalNode, SimLocalNode
from nad.services.runtime.service import make_parser
from nad.services.runtime.ticker import Tick

if TYPE_CHECKING:
    from nad.services.runtime.node import Node


def _service_args(
    prog: str, add_arguments: Callable[[argparse.ArgumentParser], None], argv: list[str]
) -> argparse.Namespace:
    """The Namespace the service's own command line gives for ``argv`` (so defaults agree)."""
    return _parser(prog, add_arguments).parse_args(["--lockstep", *argv])


@functools.lru_cache(maxsize=16)
def _parser(
    prog: str, add_arguments: Callable[[argparse.ArgumentParser], None]
) -> argparse.ArgumentParser:
    """A service's parser (on the services' common options, as its CLI makes it), made once
    per process: building one (every option's help looked up through gettext) cost a run's
    set-up more than parsing with it, and parsing leaves a parser as it was, so every run of a
    worker parses with the same one."""
    parser = make_parser(prog, "")
    add_arguments(parser)
    return parser


def service_settings(name: str, module: Any, argv: list[str]) -> Any:
    """What the service's ``build`` takes for ``argv``: its checked settings, as nad-<name> makes them."""
    args = _service_args(f"nad-{name}", module.add_arguments, argv)
    if not hasattr(module, "checked"):
        return args
    key = _settings_key(name, argv, args)
    if key is None:
        return module.checked(args)
    if key not in _SETTINGS:
        if len(_SETTINGS) >= SETTINGS_KEPT:
            _SETTINGS.clear()
        _SETTINGS[key] = module.checked(args)
    return _SETTINGS[key]


# The organization's checked settings of the runs before in this process, by command line and
# network file contents: reading and compiling the network is most of a run's set-up (12 ms
# of 30), and an evaluation worker runs the same network again and again. Nothing changes
# the settings or the compiled network it holds (the core copies what it steps).
SETTINGS_KEPT = 32
_SETTINGS: dict[tuple, Any] = {}


def _settings_key(name: str, argv: list[str], args: argparse.Namespace) -> tuple | None:
    """The key of a service's settings that may be kept; None: check them afresh (another
    service, a goal script, or a network file that cannot be read: its own error says so)."""
    if name != "organization" or getattr(args, "goals", None):
        return None
    try:
        with open(args.network, "rb") as f:
            return (tuple(argv), str(args.network), f.read())
    except OSError:
        return None


class InProcessSystem:
    """Simulator, organization, vision and motion of one robot (or of every robot of a
    ``[[robots]]`` scenario: ``goal`` then applies to each, or None each its own task), stepped
    tick by tick. ``nodes``, ``bus`` and ``request`` are the first robot's; ``sets`` every robot's."""

    def __init__(
        self,
        scenario: str,
        goal: str | None,
        params: Mapping[str, str] | None = None,
        *,
        network: str | None = None,
        tick: float = CONTROL_TICK,
        seed: int | None = None,
        robot: str = DEFAULT_ROBOT,
        realism: str | None = None,
    ) -> None:
        from nad.services.sim.node import SimNode
        from nad.services.sim.settings import SimSettings
        from nad.sim.world import World

        self.world = World.from_scenario(
            scenario, realism
        )  # realism: a profile, as nad-sim --realism
        names = self.world.scenario.robot_names
        self.buses = {r: LocalBus(r) for r in names or (robot,)}
        self.tick_s = tick
        self.sets: dict[str, dict[str, LocalNode]] = {}
        for r, bus in self.buses.items():
            own = (
                (goal, params)
                if goal or not names
                else (self.world.scenario.task_of(r).goal, self.world.scenario.task_of(r).params)
            )
            self.sets[r] = _robot_nodes(bus, _organization_argv(network, seed, *own))
        first = next(iter(self.buses))
        self.bus, self.nodes = self.buses[first], self.sets[first]
        # Commands are applied as they arrive (no --lockstep): the runner steps after motion fired.
        settings = SimSettings.from_argv(
            [
                "--scenario",
                scenario,
                "--tick",
                str(tick),
                *(["--realism", str(realism)] if realism else []),
            ]
        )
        sim_node = SimLocalNode(self.buses, first) if names else LocalNode(self.bus, SIM)
        # SimNode also sets the node's sim_time_ns and, in its own loop (not run here), polls the
        # bus: the in-process node has the part of Node it uses when stepped, so the cast is sound
        self.sim = SimNode(cast("Node", sim_node), self.world, settings)
        # each service after those whose lag-0 outputs it takes, as the dataflow declares them
        self.order = firing_order(self.nodes)
        self._previous: int | None = None

    @property
    def ticks(self) -> int:
        return self.sim.tick

    def request(self, req: GoalRequest) -> Any:
        """A goal request, as ``nad goal`` would send it between two ticks."""
        return self.nodes["organization"].queries["org/goal"](req)

    def subscribe(self, suffix: str, handler: Handler, robot: str | None = None) -> None:
        self.buses[robot or self.bus.robot].subscribers[suffix].append(handler)

    def step(self) -> None:
        sim = self.sim
        stamp = sim.stamp()
        sim.publish()
        tick = Tick(sim.tick, stamp, self.tick_s)
        # a lag-0 input is this tick's message, lag 1 the last tick's (none before: no stamp is -1)
        at = (stamp, -1 if self._previous is None else self._previous)
        for r, nodes in self.sets.items():
            held = self.buses[r].by_stamp  # what LocalBus.get reads (None: no message)
            for name in self.order:
                node = nodes[name]
                msgs = {s: held[s].get(at[lag]) for s, lag in node.tick_inputs.items()}
                if node.tick_fn is None:
                    raise RuntimeError(
                        f"service {name} registered no on_tick: it cannot run in-process"
                    )
                node.tick_fn(tick, msgs)
        self.world.step(sim.commands_of, self.tick_s)
        sim.tick += 1
        if self._previous is not None:
            for bus in self.buses.values():
                bus.forget_before(self._previous)
        self._previous = stamp


def _organization_argv(
    network: str | None, seed: int | None, goal: str | None, params: Mapping[str, str] | None
) -> list[str]:
    """nad-organization's command line for one robot: network, seed and the goal it starts on."""
    argv = [] if network is None else ["--network", str(network)]
    if seed is not None:
        argv += ["--seed", str(seed)]
    if goal:
        argv += ["--goal", goal]
        for name, value in (params or {}).items():
            argv += ["--goal-param", f"{name}={value}"]
    return argv


def _robot_nodes(bus: LocalBus, org_argv: list[str]) -> dict[str, LocalNode]:
    """One robot's organization, vision and motion, built on in-process nodes of ``bus``."""
    from nad.services.motion import node as motion_node
    from nad.services.organization import node as org_node
    from nad.services.vision import node as vision_node

    nodes: dict[str, LocalNode] = {}
    for name, module, argv in (
        ("organization", org_node, org_argv),
        ("vision", vision_node, []),
        ("motion", motion_node, []),
    ):
        node = nodes[name] = LocalNode(bus, name)
        module.build(node, service_settings(name, module, argv))
    return nodes
