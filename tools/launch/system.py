"""The whole system's processes, declared once: command lines, profiles, dependencies, restarts.

``nad run`` starts its processes from :func:`processes`; ``compose.yaml`` is generated from the
same declaration (``python -m nad.tools.launch.system > compose.yaml``) and a test requires the committed
file to equal the generated one, so the two cannot disagree. Profiles: the core (router,
organization, vision, motion) always; ``sim`` the simulator; ``robot`` a real Khepera II through
the bridge and a camera; ``record`` the recorder; ``console`` the operator's web page; ``ros2``
the ROS 2 adapter (for zenoh-bridge-ros2dds).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field, replace

from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.composed.options import WITH_ROBOT, prefixed
from nad.services.dataflow import RESTARTS, ROBOT_SET, Composition, composition, role

# composed: the robot's services as one process (nad-robot) in place of organization, vision and
# motion (compose: with --scale organization=0 --scale vision=0 --scale motion=0)
PROFILES = ("sim", "robot", "record", "console", "ros2", "composed")


PER_ROBOT = ROBOT_SET.members  # one of each per robot of a run (one nad-robot each, composed)


@dataclass(frozen=True)
class RobotGoal:
    """One robot of a run with several (``Options.robots``) and the goal its organization starts on."""

    name: str
    goal: str | None = None
    params: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Options:
    """What a run chooses; the defaults are the containers' (compose.yaml)."""

    robot: str = "khepera"
    log_level: str = "info"
    # lockstep: deterministic, the simulator waits for every tick's commands; sim-time: services
    # follow the simulator's clock; wall: services on their own clock (as on a real robot)
    timing: str = "wall"
    rate: float = 1.0  # the simulator's speed unless in lockstep
    router_listen: str = "tcp/127.0.0.1:7447"
    scenario: str = "task1a"
    goal: str | None = "deliver"
    goal_params: dict[str, str] = field(
        default_factory=lambda: {"object": "green", "ground": "lightblue"}
    )
    goal_script: str | None = None
    network: str | None = None
    recording: str = "runs/run.mcap"
    record_meta: tuple[str, ...] = ()
    epoch_time: bool = False
    tick: float = CONTROL_TICK
    duration: float = 180.0
    until_goal: bool = True  # the simulator ends once the goal is reached or failed
    camera_every: int = 1
    trajectory: str | None = None
    serial_link: str | None = None  # the simulator as a serial robot on this pty, for the bridge
    realism: str | None = (
        None  # the simulator's realism profile (name or path); None: the scenario's
    )
    robot_port: str = "/dev/ttyUSB0"
    camera_device: str = "0"
    console_port: int = 8080
    console_listen: str = "127.0.0.1"
    console_calibration: str | None = None  # the console's --calibration-dir (None: a temp folder)
    # process name -> Zenoh config file (TLS, user/password, access control), as --zenoh-config
    zenoh_configs: dict[str, str] = field(default_factory=dict)
    # several robots in one simulated arena: an organization, vision and motion each (named
    # organization-<robot>, ...), with its own goal; empty: the one robot ``robot``
    robots: tuple[RobotGoal, ...] = ()
    # organization, vision and motion of each robot in one process (the dataflow's ROBOT_SET)
    composed: bool = False
    # which composition (services/dataflow.py): ``robot``, or ``world`` (the simulator joins the
    # robot's process in lockstep: one robot, no simulator process of its own)
    composition: str = ROBOT_SET.name
    # a composition with the simulator and several robots spread over this many processes: the
    # first (the composition's name) runs the simulator and some robots, each other one
    # (``world-2``, ...) a nad-robot of the rest (on two cores one thread of all falls behind)
    world_processes: int = 1
    # --low-latency: a composed process also runs its members' warm-ups before each frame in
    # real time (nad run itself holds the CPUs awake for every process of the run)
    low_latency: bool = False
    # the simulator also waits for nad run's own token (it starts the services before its watch is up)
    watched: bool = False


def composed_set(o: Options) -> Composition | None:
    """The composition of a composed run (None: a process per service)."""
    return (composition(o.composition) or ROBOT_SET) if o.composed else None


def clock_process(o: Options) -> str:
    """The process that is the run's clock: the simulator's, or the composed one it joined."""
    c = composed_set(o)
    return c.name if c is not None and c.clock == "sim" else "sim"


def world_shares(o: Options) -> list[tuple[str, tuple[RobotGoal, ...]]]:
    """The processes of a composition with the simulator and several robots, each with the
    robots it hosts (empty for any other run): the first (the composition's name) also runs
    the simulator; the robots are dealt in turn, in the scenario's order. (An even deal: on a
    loaded 2-core host it ran 12 robots faster than one that gave the simulator's process fewer
    robots for its share of the work.)"""
    c = composed_set(o)
    if c is None or c.clock is None or not o.robots:
        return []
    count = max(1, min(o.world_processes, len(o.robots)))
    names = [c.name, *(f"{c.name}-{k}" for k in range(2, count + 1))]
    return [(n, o.robots[i::count]) for i, n in enumerate(names)]


def process_name(service: str, robot: str | None) -> str:
    """A per-robot process's name in a run of several robots: ``organization-r2``."""
    return service if robot is None else f"{service}-{robot}"


def service_of(name: str, o: Options) -> tuple[str, str]:
    """(service, robot) a process name stands for: what its liveliness token says (a composed
    process's: its role, whose ``hosts`` declare the tokens)."""
    c = composed_set(o)
    if c is not None and c.clock is not None and (name == c.name or name in dict(world_shares(o))):
        return c.name, o.robot  # a share of the world logs in as the world's user
    for r in o.robots:
        for service in (*PER_ROBOT, ROBOT_SET.name):
            if name == process_name(service, r.name):
                return service, r.name
    return name, o.robot


@dataclass(frozen=True)
class Process:
    """One process of the system: its console script, arguments, profile, restart allowance and
    dependencies."""

    name: str
    command: str  # the console script; ``module`` runs the same as ``python -m``
    module: str
    args: tuple[str, ...]
    profile: str | None = None  # None: part of every run
    restarts: int = RESTARTS
    depends_on: tuple[str, ...] = ("router",)

    @property
    def argv(self) -> list[str]:
        return [self.command, *self.args]


def processes(
    o: Options,
    profiles: set[str] | frozenset[str] = frozenset(PROFILES),
    sim_waits: set[str] | frozenset[str] | None = None,
) -> list[Process]:
    """The processes of a run with ``profiles``, in start order. The simulator waits for every
    other service of the run (of the ``sim_waits`` profiles only, if given) before its first tick."""
    common = ("--robot", o.robot, "--log-level", o.log_level)
    timing = {"lockstep": ("--lockstep",), "sim-time": ("--sim-time",), "wall": ()}[o.timing]
    network = ("--network", o.network) if o.network else ()
    sim_serial = o.serial_link is not None
    # several robots: a set each, named after its robot; one robot: the set under plain names
    sets = o.robots or (RobotGoal(o.robot, o.goal, o.goal_params),)
    world = composed_set(o)
    if shares := world_shares(o):  # every robot in one process, or spread over world_processes
        assert world is not None
        per_robot = [_world_process(o, world, name, rs, timing, network) for name, rs in shares]
    else:
        per_robot = [
            p for r in sets for p in _robot_set(o, r, timing, network, named=bool(o.robots))
        ]
    router, recorder, *others = _shared_processes(o, common, network)
    procs = [router, recorder, *per_robot, *others]
    chosen = [p for p in procs if p.profile is None or p.profile in profiles]
    if world is not None and world.clock == "sim":  # the simulator runs in the composed process
        at = next(i for i, p in enumerate(chosen) if p.name == world.name)
        waits = [
            w
            for p in chosen
            if p.name not in ("router", "camera", world.name)
            and (sim_waits is None or p.profile is None or p.profile in sim_waits)
            for w in _wait_names(p.name, o)
        ] + (["run"] if o.watched else [])
        sim_args = prefixed("sim", _sim_args(o, waits))
        chosen[at] = replace(chosen[at], args=_before_robots(chosen[at].args, sim_args))
    elif "sim" in profiles:
        # the bridge of a serial simulator comes up after it (it opens the simulator's pty)
        waits = [
            w
            for p in chosen
            if p.name not in ("router", "camera")
            and (sim_waits is None or p.profile is None or p.profile in sim_waits)
            for w in _wait_names(p.name, o)
        ] + (["run"] if o.watched else [])
        sim = _sim_process(o, common, waits)
        bridge = [p for p in chosen if p.name == "bridge" and sim_serial]
        chosen = [p for p in chosen if p not in bridge] + [sim, *bridge]
    # a process's own config (a robot's of several: organization-r1), else its service's
    return [
        _with_config(
            p, o.zenoh_configs.get(p.name) or o.zenoh_configs.get(service_of(p.name, o)[0])
        )
        for p in chosen
    ]


def _shared_processes(
    o: Options, common: tuple[str, ...], network: tuple[str, ...]
) -> list[Process]:
    """The processes a run has one of, for all its robots (but the simulator): router and recorder
    first, then the console, camera, ROS 2 adapter and bridge."""
    return [
        Process(
            "router",
            "nad-router",
            "nad.services.router",
            ("--listen", o.router_listen, "--log-level", "warning"),
            depends_on=(),
        ),
        Process(
            "recorder",
            "nad-recorder",
            "nad.services.recorder",
            (
                *common,
                "-o",
                o.recording,
                "--next-free",
                "--no-progress",
                *_pairs("--meta", o.record_meta),
                *(("--epoch-time",) if o.epoch_time else ()),
            ),
            profile="record",
        ),
        _console_process(o, common, network),
        Process(
            "camera",
            "nad-camera",
            "nad.services.camera",
            (*common, "--device", o.camera_device),
            profile="robot",
        ),
        # the bus as ROS 2 topics (CDR) for zenoh-bridge-ros2dds; it only watches (no --accept-cmd-vel)
        Process(
            "ros2",
            "nad-ros2",
            "nad.services.ros2",
            (*common, *(("--sim-time",) if o.timing != "wall" else ())),
            profile="ros2",
        ),
        _bridge_process(o, common),
    ]


def _console_process(o: Options, common: tuple[str, ...], network: tuple[str, ...]) -> Process:
    # the console shows one robot: the first of several
    console_robot = ("--robot", o.robots[0].name, *common[2:]) if o.robots else common
    return Process(
        "console",
        "nad-console",
        "nad.services.console",
        (
            *console_robot,
            "--port",
            str(o.console_port),
            "--listen",
            o.console_listen,
            "--scenario",
            o.scenario,
            *network,
            *(("--calibration-dir", o.console_calibration) if o.console_calibration else ()),
        ),
        profile="console",
    )


def _bridge_process(o: Options, common: tuple[str, ...]) -> Process:
    """The bridge: to a real robot's serial port, or to the serial simulator's pty (sim profile)."""
    if o.serial_link is not None:
        return Process(
            "bridge",
            "nad-bridge",
            "nad.services.bridge",
            (*common, "--port", o.serial_link, "--sim-time"),
            profile="sim",
        )
    return Process(
        "bridge",
        "nad-bridge",
        "nad.services.bridge",
        (*common, "--port", o.robot_port),
        profile="robot",
    )


def _sim_process(o: Options, common: tuple[str, ...], waits: list[str]) -> Process:
    """The simulator, waiting for ``waits`` (its --wait-for) before its first tick."""
    return Process(
        "sim",
        "nad-sim",
        "nad.services.sim",
        (*common, *_sim_args(o, waits)),
        profile="sim",
        restarts=role("sim").restarts,
    )


def _sim_args(o: Options, waits: list[str]) -> tuple[str, ...]:
    """The simulator's own options (``--wait-for``: the processes it waits for)."""
    return (
        "--scenario",
        o.scenario,
        *(("--lockstep",) if o.timing == "lockstep" else ("--rate", str(o.rate))),
        "--tick",
        str(o.tick),
        "--duration",
        str(o.duration),
        *(("--until-goal",) if o.until_goal else ()),
        "--camera-every",
        str(o.camera_every),
        *(("--trajectory", o.trajectory) if o.trajectory else ()),
        *(("--realism", o.realism) if o.realism else ()),
        *(("--serial-pty", "--serial-link", o.serial_link) if o.serial_link is not None else ()),
        "--wait-for",
        ",".join(waits),
    )


def _robot_set(
    o: Options, r: RobotGoal, timing: tuple[str, ...], network: tuple[str, ...], named: bool
) -> list[Process]:
    """Organization, vision and motion of one robot (process names with its name if ``named``),
    or with ``o.composed`` the one nad-robot process that runs them."""
    common = ("--robot", r.name, "--log-level", o.log_level)
    name = (lambda service: process_name(service, r.name)) if named else (lambda service: service)
    c = composed_set(o)
    if c is not None:  # the simulator's options, for a composition it joins, come with the rest
        chosen = () if c is ROBOT_SET else ("--composition", c.name)
        return [
            Process(
                name(c.name),
                "nad-robot",
                "nad.services.composed",
                (*common, *chosen, *timing, *_low_latency(o), *_robot_args(o, r, network)),
                restarts=role(c.name).restarts,
            )
        ]
    own = _own_args(o, r, network)
    return [
        Process(name(m), f"nad-{m}", f"nad.services.{m}", (*common, *timing, *own[m]))
        for m in ROBOT_SET.members
    ]


def _low_latency(o: Options) -> tuple[str, ...]:
    """A composed process's ``--low-latency`` (its members' warm-ups), when the run asks for it."""
    return ("--low-latency",) if o.composed and o.low_latency else ()


def _own_args(o: Options, r: RobotGoal, network: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
    """Each of a robot's services' own options (the organization's goal and network)."""
    goal = (("--goal", r.goal, *_pairs("--goal-param", r.params)) if r.goal else ()) + (
        ("--goals", o.goal_script) if o.goal_script else ()
    )
    return {m: () for m in ROBOT_SET.members} | {"organization": (*goal, *network)}


def _robot_args(o: Options, r: RobotGoal, network: tuple[str, ...]) -> tuple[str, ...]:
    """A robot's own member options in a composed process (``--organization-goal`` ...)."""
    own = _own_args(o, r, network)
    return tuple(a for m in ROBOT_SET.members for a in prefixed(m, own[m]))


def _world_process(
    o: Options,
    c: Composition,
    name: str,
    robots: tuple[RobotGoal, ...],
    timing: tuple[str, ...],
    network: tuple[str, ...],
) -> Process:
    """A process of a composition with the simulator and several robots: the members of
    ``robots`` in it, each robot's options after its ``--with-robot`` (the simulator's come
    before the first, with the rest of the process's). The composition's own process (``name``
    is its name) holds the simulator; another share of its robots is a nad-robot of the robot
    composition. Neither is restarted: the world's lockstep clock waits for every member."""
    chosen = c if name == c.name else ROBOT_SET
    return Process(
        name,
        "nad-robot",
        "nad.services.composed",
        (
            "--robot",
            o.robot,
            "--log-level",
            o.log_level,
            "--composition",
            chosen.name,
            *timing,
            *_low_latency(o),
            *(a for r in robots for a in (WITH_ROBOT, r.name, *_robot_args(o, r, network))),
        ),
        restarts=role(c.name).restarts,
    )


def _before_robots(args: tuple[str, ...], more: tuple[str, ...]) -> tuple[str, ...]:
    """``more`` added to a composed process's own options: before its first ``--with-robot``."""
    at = args.index(WITH_ROBOT) if WITH_ROBOT in args else len(args)
    return (*args[:at], *more, *args[at:])


def _wait_names(name: str, o: Options) -> list[str]:
    """What the simulator's --wait-for names for a process: its service (a composed process's
    members), as robot/service for another robot."""
    shares = dict(world_shares(o))
    if name in shares:  # a share of a composed world other than the simulator's: its robots'
        return [f"{r.name}/{s}" for r in shares[name] for s in ROBOT_SET.members]
    service, robot = service_of(name, o)
    return [s if robot == o.robot else f"{robot}/{s}" for s in role(service).hosts or (service,)]


def _with_config(p: Process, path: str | None) -> Process:
    # a process's own option: before a composed process's robot groups
    return p if path is None else replace(p, args=_before_robots(p.args, ("--zenoh-config", path)))


def _pairs(flag: str, items) -> tuple[str, ...]:
    pairs = [f"{k}={v}" for k, v in items.items()] if isinstance(items, dict) else list(items)
    return tuple(x for item in pairs for x in (flag, item))


# ---- compose.yaml --------------------------------------------------------------------------------

COMPOSE_HEADER = """\
# GENERATED from tools/launch/system.py (python -m nad.tools.launch.system > compose.yaml); a test keeps them equal.
# The system in containers: a router and every service as its client, from one image (Dockerfile).
#
#   docker compose --profile sim --profile record up --exit-code-from sim
#
# The simulator ends when the goal is reached or failed (--until-goal) or after 180 s simulated;
# --exit-code-from then stops the rest, and the recorder finishes runs/run.mcap (a second run, or
# a restarted recorder, writes run-1.mcap: it never overwrites). A service that dies is restarted
# up to 3 times (on-failure:3); the simulator is not restarted. Profiles: sim, robot (bridge +
# camera on the robot's machine), record, console (http://127.0.0.1:8080/?token=$NAD_WEB_TOKEN),
# ros2 (the bus as ROS 2 topics, for zenoh-bridge-ros2dds), composed (organization, vision and
# motion in one process, nad-robot: add --scale organization=0 --scale vision=0 --scale motion=0).
# The router and the console are published on 127.0.0.1 only; to spread the system over machines, publish the
# router where the others reach it and set NAD_CONNECT=tcp/<router-host>:7447 for their services.
"""

COMPOSE_OPTIONS = Options(
    router_listen="tcp/0.0.0.0:7447", recording="/data/run.mcap", console_listen="0.0.0.0"
)
EXTRA = {  # what only containers need
    "router": {"ports": ["127.0.0.1:7447:7447"]},
    "recorder": {"volumes": ["./runs:/data"]},
    "console": {"ports": ["127.0.0.1:8080:8080"]},
    "bridge": {"devices": ["/dev/ttyUSB0:/dev/ttyUSB0"]},
    "camera": {"devices": ["/dev/video0:/dev/video0"]},
}


def compose_document(o: Options = COMPOSE_OPTIONS) -> dict:
    services = {}
    sim = {p.name: p for p in processes(o, sim_waits={"sim", "record"})}["sim"]
    for p in _with_composed(processes(o), o):
        p = sim if p.name == "sim" else p
        svc: dict = {"image": "nad:latest"}
        if p.name == "router":
            svc["build"] = "."
        if p.profile:
            svc["profiles"] = [p.profile]
        svc["command"] = p.argv
        if p.name != "router":
            svc["environment"] = {"NAD_CONNECT": "tcp/router:7447", "NAD_MODE": "client"}
        if (
            p.name == "console"
        ):  # it listens beyond loopback inside its container: a token is a must
            svc["environment"]["NAD_WEB_TOKEN"] = (
                "${NAD_WEB_TOKEN:?set NAD_WEB_TOKEN (16+ characters) for the console}"
            )
        if p.depends_on:
            svc["depends_on"] = list(p.depends_on)
        svc["restart"] = f"on-failure:{p.restarts}" if p.restarts else "no"
        services[p.name] = svc | EXTRA.get(p.name, {})
    return {"name": "nad", "services": services}


def _with_composed(procs: list[Process], o: Options) -> list[Process]:
    """``procs`` and, after the robot's services, the composed process under the ``composed``
    profile (the same tokens: the simulator's --wait-for holds for either)."""
    robot = next(p for p in processes(replace(o, composed=True)) if p.name == ROBOT_SET.name)
    at = max(i for i, p in enumerate(procs) if p.name in ROBOT_SET.members) + 1
    return [*procs[:at], replace(robot, profile="composed"), *procs[at:]]


def compose_text(o: Options = COMPOSE_OPTIONS) -> str:
    import yaml  # only the generator needs it

    body = yaml.safe_dump(compose_document(o), sort_keys=False, default_flow_style=None, width=100)
    return COMPOSE_HEADER + "\n" + body


# ---- compose.secure.yaml: the secure profile ----------------------------------------------------

SECURE_HEADER = """\
# GENERATED from tools/launch/system.py (python -m nad.tools.launch.system --secure > compose.secure.yaml); a test
# keeps them equal. The secure profile, over compose.yaml: the router listens on mutual TLS only,
# with user/password authentication and access control (deny by default: each user may do exactly
# what its service declares, e.g. only motion puts on nad/khepera/cmd/*; the console is read-only);
# every service shows its own certificate and logs in as its own user, and each container mounts
# its own files only. Make ./secure first (docs/security.md):
#
#   nad secure-bus secure --mtls --files-at /secure --connect tls/router:7447 --listen tls/0.0.0.0:7447
#   # + ca.pem, router.pem (for the names router, localhost, 127.0.0.1), router-key.pem,
#   #   and each user's <user>.pem / <user>-key.pem
#   docker compose -f compose.yaml -f compose.secure.yaml --profile sim up --exit-code-from sim
"""

SECURE_ROUTER = "tls/0.0.0.0:7447"
SECURE_ROUTER_FILES = ("router.json5", "users.txt", "ca.pem", "router.pem", "router-key.pem")


def compose_secure_document(o: Options = COMPOSE_OPTIONS) -> dict:
    services = {}
    for p in _with_composed(processes(replace(o, router_listen=SECURE_ROUTER)), o):
        # each container gets its own files only, never another user's password or key
        own = (
            SECURE_ROUTER_FILES
            if p.name == "router"
            else (f"{p.name}.json5", "ca.pem", f"{p.name}.pem", f"{p.name}-key.pem")
        )
        svc: dict = {"volumes": [f"./secure/{f}:/secure/{f}:ro" for f in own]}
        if p.name == "router":
            svc["command"] = p.argv
            svc["environment"] = {"NAD_ZENOH_CONFIG": "/secure/router.json5"}
        else:
            svc["environment"] = {
                "NAD_CONNECT": "tls/router:7447",
                "NAD_ZENOH_CONFIG": f"/secure/{p.name}.json5",
            }
        services[p.name] = svc
    return {"services": services}


def compose_secure_text(o: Options = COMPOSE_OPTIONS) -> str:
    import yaml

    body = yaml.safe_dump(
        compose_secure_document(o), sort_keys=False, default_flow_style=None, width=100
    )
    return SECURE_HEADER + "\n" + body


if __name__ == "__main__":
    sys.stdout.write(compose_secure_text() if sys.argv[1:] == ["--secure"] else compose_text())
