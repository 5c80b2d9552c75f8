"""The system's dataflow, declared once: what every service and bus tool reads, writes and asks.

Like a dora dataflow in the project's own form: one :class:`Role` per service (and per tool that
joins the bus by hand), naming registry keys by suffix (``bus_schemas/registry.py``). Derived
from it, never written again: the nodes' lockstep input tables (``INPUTS``), the registry's
producers and consumers (``nad keys``, the bus tables), the in-process firing order of ``nad
eval``, ``nad run``'s stop stages, and the secure bus's access control (``nad secure-bus``: each
user may do exactly what its role declares, nothing else).

Keys are per robot (``nad/<robot>/<suffix>``) unless the registry says shared (``nad/clock``).
A ``per_robot`` role runs once per robot and touches only its robot's keys; a shared one (the
simulator, the recorder, the console, the tools) serves every robot of a run.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from nad.services.ros2 import topics as ros2_topics

# Restarts allowed per process when it dies mid-run. The simulator is the world and the clock:
# a new one would start the world again, so its death ends the run.
RESTARTS = 3
# The bus roles of the secure bus: ``full`` gets all its role declares; ``read-only`` only what
# it reads (no put, delete, query or liveliness token): a console or observer that cannot act.
Grant = str
FULL, READ_ONLY = "full", "read-only"


def _frozen(m: Mapping[str, int] | None = None) -> Mapping[str, int]:
    return MappingProxyType(dict(m or {}))


@dataclass(frozen=True)
class Role:
    """One service's (or bus tool's) place in the dataflow."""

    name: str
    description: str
    per_robot: bool
    # lockstep inputs: registry suffix -> lag in ticks (0: this tick's message, 1: the previous)
    inputs: Mapping[str, int] = field(default_factory=_frozen)
    reads: tuple[str, ...] = ()  # further subscriptions (suffixes), besides the inputs
    reads_all: bool = False  # every key under nad/** (the recorder, an observer)
    publishes: tuple[str, ...] = ()
    asks: tuple[str, ...] = ()  # queries it sends (suffixes)
    answers: tuple[str, ...] = ()  # queryables it declares (suffixes)
    # publishes only where the bus's owner grants it (nad secure-bus --grant ROLE=SUFFIX)
    publishes_if_granted: tuple[str, ...] = ()
    # keys outside the registry (the ROS 2 mirror), ``{robot}`` for the robot's name
    foreign_publishes: tuple[str, ...] = ()
    foreign_reads: tuple[str, ...] = ()
    announces: bool = True  # declares its liveliness token nad/alive/<robot>/<name>/<id>
    watches: bool = False  # follows other roles' liveliness tokens (waits for them, shows them)
    grant: Grant = FULL
    service: bool = True  # a process of a run (else a tool a user runs by hand)
    restarts: int = RESTARTS
    stop_stage: int | None = None  # nad run stops stage 0 first, then 1, ... (None: not in a run)
    hosts: tuple[str, ...] = ()  # a composed process: the roles it runs (their tokens are its own)

    @property
    def subscribes(self) -> tuple[str, ...]:
        """Every suffix the role subscribes to (inputs first, in their declared order)."""
        return (*self.inputs, *(s for s in self.reads if s not in self.inputs))


def _role(name: str, description: str, per_robot: bool, **kw) -> Role:
    if "inputs" in kw:
        kw["inputs"] = _frozen(kw["inputs"])
    if kw.get("service", True):  # every service publishes its log lines (a tool says so)
        kw["publishes"] = (*kw.get("publishes", ()), "log")
    return Role(name, description, per_robot, **kw)


# The ROS 2 mirror's keys: the topic names without their leading slash, the robot's under /<robot>.
_ROS2_MIRROR = (
    *(f"{{robot}}/{name}" for name in ros2_topics.ROBOT_TOPICS if name != ros2_topics.CMD_VEL),
    *(name.lstrip("/") for name in ros2_topics.GLOBAL_TOPICS),
)
# Every service publishes its log lines on ``log`` (``_role`` adds it to its publishes) and, in
# sim-time or lockstep, reads ``clock``.
_COMMANDS = ("cmd/wheels", "cmd/arm", "cmd/gripper")
_SENSORS = ("sensors/proximity", "sensors/odometry", "sensors/gripper")
_NETWORK = ("org/state", "org/behaviors", "org/goal/status")  # what the organization says

ROLES: tuple[Role, ...] = (
    _role(
        "sim",
        "the simulated arena: the clock, every robot's sensors, camera and ground truth",
        per_robot=False,
        inputs=dict.fromkeys(_COMMANDS, 0),
        reads=("org/goal/status",),
        publishes=("clock", *_SENSORS, "camera/image", "sim/truth"),
        watches=True,
        restarts=0,
        stop_stage=0,
    ),
    _role(
        "bridge",
        "a real Khepera II over its serial port (or the simulator's pty)",
        per_robot=True,
        reads=(*_COMMANDS, "clock"),
        publishes=(*_SENSORS, "bridge/status"),
        stop_stage=1,
    ),
    _role(
        "camera",
        "a camera, video file or stream as the robot's camera",
        per_robot=True,
        publishes=("camera/image",),
        stop_stage=1,
    ),
    _role(
        "organization",
        "the neural dynamics: goals in, behaviors out",
        per_robot=True,
        inputs={
            "sensors/gripper": 0,
            "vision/detections": 0,
            "sensors/proximity": 0,
            "motion/state": 1,
        },
        reads=("clock",),
        publishes=_NETWORK,
        answers=("org/goal",),
        stop_stage=2,
    ),
    # org/behaviors at lag 1: the organization itself waits for this tick's detections
    _role(
        "vision",
        "colour segmentation: camera frames in, detections out",
        per_robot=True,
        inputs={"camera/image": 0, "org/behaviors": 1},
        reads=("clock",),
        publishes=("vision/detections", "vision/fields"),
        stop_stage=2,
    ),
    _role(
        "motion",
        "heading and path velocity dynamics: behaviors and perception in, commands out",
        per_robot=True,
        inputs={
            "org/behaviors": 0,
            "vision/detections": 0,
            "sensors/proximity": 0,
            "sensors/odometry": 0,
            "sensors/gripper": 0,
        },
        reads=("clock",),
        publishes=(*_COMMANDS, "motion/state", "motion/memory"),
        stop_stage=2,
    ),
    _role(
        "console",
        "the operator's web page: the network, camera, arena and bus health",
        per_robot=False,
        reads=(
            *_NETWORK,
            "camera/image",
            "vision/detections",
            "vision/fields",
            "sim/truth",
            "sensors/odometry",
            "bridge/status",
            "motion/memory",
            "clock",
        ),
        asks=("org/goal",),
        watches=True,
        grant=READ_ONLY,
        stop_stage=2,
    ),
    _role(
        "recorder",
        "every message into MCAP",
        per_robot=False,
        reads_all=True,
        stop_stage=3,
    ),
    # The ROS 2 adapter mirrors the bus under ROS 2 topic names (keys outside nad/**) and may take
    # cmd_vel in as wheel commands: on a secure bus only if granted (nad secure-bus --grant ros2=cmd/wheels).
    _role(
        "ros2",
        "the ROS 2 adapter: the bus as CDR under ROS 2 topic names, cmd_vel in",
        per_robot=True,
        reads=(
            "camera/image",
            "sensors/proximity",
            "sensors/odometry",
            "cmd/wheels",
            *_NETWORK,
            "vision/detections",
            "sim/truth",
            "clock",
            "log",
        ),
        publishes_if_granted=("cmd/wheels",),
        foreign_publishes=_ROS2_MIRROR,
        foreign_reads=(f"{{robot}}/{ros2_topics.CMD_VEL}",),
        stop_stage=2,
    ),
    # zenoh-bridge-ros2dds, the ROS 2 graph's side: it reads the mirror and says cmd_vel (its own
    # discovery keys are not declared here: see docs/ros2.md)
    _role(
        "ros2-bridge",
        "zenoh-bridge-ros2dds: the ROS 2 graph on the bus",
        per_robot=False,
        foreign_publishes=(f"{{robot}}/{ros2_topics.CMD_VEL}",),
        foreign_reads=tuple(k for k in _ROS2_MIRROR),
        announces=False,
        service=False,
    ),
    _role(
        "run",
        "nad run's monitor: sequence, goal status and ground truth of every robot",
        per_robot=False,
        reads=("org/behaviors", "org/goal/status", "sim/truth", "org/state"),
        asks=("org/goal",),
        watches=True,
        service=False,
    ),  # its token: the simulator waits for it
    _role(
        "operator",
        "a person's tools: nad goal, echo, hz, status, foxglove",
        per_robot=False,
        reads_all=True,
        publishes=("log",),
        asks=("org/goal",),
        announces=False,
        watches=True,
        service=False,
    ),
    _role(
        "observer",
        "read-only: everything on the bus, nothing said",
        per_robot=False,
        reads_all=True,
        announces=False,
        watches=True,
        grant=READ_ONLY,
        service=False,
    ),
)

BY_NAME: Mapping[str, Role] = MappingProxyType({r.name: r for r in ROLES})
PER_ROBOT: tuple[str, ...] = tuple(r.name for r in ROLES if r.per_robot)


@dataclass(frozen=True)
class Composition:
    """Roles of one robot run in one process (``nad run --composed``, ``nad-robot``): one bus
    session, one dispatch thread, and what one member publishes for another handed over in
    memory (every message still goes on the bus, under the same key)."""

    name: str  # the process's name and its bus user (``<robot>-<name>`` in a run of several robots)
    description: str
    members: tuple[str, ...]
    # a member whose own loop drives the process (the simulator, the lockstep clock): the others
    # are dispatched while it waits; a composition with one runs in lockstep
    clock: str | None = None

    @property
    def local(self) -> frozenset[str]:
        """The suffixes a member publishes and another member reads: handed over in memory."""
        out = {
            s
            for m in self.members
            for s in role(m).publishes
            for other in self.members
            if other != m and s in role(other).subscribes
        }
        return frozenset(out - {"log"})


# The robot's own services: the per-robot core of every run (a bridge and a camera stay apart:
# they hold the robot's devices).
ROBOT_SET = Composition(
    "robot",
    "organization, vision and motion of one robot in one process",
    ("organization", "vision", "motion"),
)
# The simulator and the robots' services in one process (lockstep): the tick's whole loop,
# sim -> vision -> organization -> motion -> sim, in memory, for every robot of the scenario; the
# recorder and console apart.
WORLD_SET = Composition(
    "world",
    "the simulator and every robot's organization, vision and motion in one process (lockstep)",
    ("sim", *ROBOT_SET.members),
    clock="sim",
)
COMPOSITIONS: tuple[Composition, ...] = (ROBOT_SET, WORLD_SET)


def _union(c: Composition) -> Role:
    """A composed process's role: the union of its members' (what its one bus user may do)."""
    members = [BY_NAME[m] for m in c.members]

    def joined(field_name: str) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s for m in members for s in getattr(m, field_name)))

    stages = {m.stop_stage for m in members}
    if len(stages) != 1 and c.clock is None:
        raise ValueError(f"composition {c.name}: its members stop in different stages {stages}")
    # the process stops as one, in its clock's stage (the first: nothing ticks any more)
    stage = BY_NAME[c.clock].stop_stage if c.clock else stages.pop()
    return Role(
        c.name,
        c.description,
        # with the simulator in it, the process serves every robot of the run, as the simulator does
        per_robot=all(m.per_robot for m in members),
        reads=tuple(dict.fromkeys(s for m in members for s in m.subscribes)),
        reads_all=any(m.reads_all for m in members),
        publishes=joined("publishes"),
        asks=joined("asks"),
        answers=joined("answers"),
        foreign_publishes=joined("foreign_publishes"),
        foreign_reads=joined("foreign_reads"),
        announces=False,
        watches=any(m.watches for m in members),
        restarts=min(m.restarts for m in members),
        stop_stage=stage,
        hosts=c.members,
    )


COMPOSED: Mapping[str, Role] = MappingProxyType({c.name: _union(c) for c in COMPOSITIONS})
# The router joins no role: it is the bus. Its stop stage comes after every other's.
ROUTER_STOP_STAGE = 1 + max(r.stop_stage for r in ROLES if r.stop_stage is not None)


def role(name: str) -> Role:
    """A role of the dataflow, or a composed process's union role."""
    try:
        return BY_NAME[name] if name in BY_NAME else COMPOSED[name]
    except KeyError:
        raise KeyError(
            f"unknown role {name!r}; known: {', '.join((*BY_NAME, *COMPOSED))}"
        ) from None


def composition(name: str) -> Composition | None:
    return next((c for c in COMPOSITIONS if c.name == name), None)


def inputs(name: str) -> Mapping[str, int]:
    """A service's lockstep input table (suffix -> lag), as its node fires on."""
    return role(name).inputs


def producers(suffix: str) -> tuple[str, ...]:
    """The roles that publish (or answer) ``suffix``; one that may only if granted is not counted."""
    return tuple(r.name for r in ROLES if suffix in r.publishes or suffix in r.answers)


def consumers(suffix: str) -> tuple[str, ...]:
    """The roles that read (or ask) ``suffix``; a reader of every key counts for every suffix."""
    return tuple(r.name for r in ROLES if suffix in r.subscribes or suffix in r.asks or r.reads_all)


def firing_order(names: Iterable[str]) -> list[str]:
    """``names`` in an order where each one's lag-0 inputs are published by one before it (or by
    a role outside ``names``, such as the simulator, which publishes first in every tick)."""
    import graphlib

    chosen = list(names)
    graph = {
        n: {
            p
            for s, lag in inputs(n).items()
            if lag == 0
            for p in producers(s)
            if p in chosen and p != n
        }
        for n in chosen
    }
    return list(graphlib.TopologicalSorter(graph).static_order())


def stop_stages(names: Iterable[str]) -> list[list[str]]:
    """The services of ``names`` (plus the router) grouped by stop stage, first stage first."""
    stages: dict[int, list[str]] = {}
    for n in names:
        stage = ROUTER_STOP_STAGE if n == "router" else role(n).stop_stage
        if stage is not None:
            stages.setdefault(stage, []).append(n)
    return [stages[k] for k in sorted(stages)]


def flow(suffix: str) -> str:
    """``producers -> consumers`` of ``suffix`` among the services (the bus tables, ``nad keys``)."""
    services = {r.name for r in ROLES if r.service}
    return (
        ", ".join(p for p in producers(suffix) if p in services)
        + " -> "
        + ", ".join(c for c in consumers(suffix) if c in services)
    )
