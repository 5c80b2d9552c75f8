"""``nad run``, part 1: the plan. Every check of the command line, the scenario, the goal script,
the robots and the bus configs, before any process starts; one :class:`UsageError` for whatever
is refused (exit 2), else the :class:`RunPlan` the session carries out."""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from nad.services.dataflow import ROBOT_SET, ROLES, WORLD_SET, composition, role
from nad.services.organization import DEFAULT_NETWORK
from nad.services.runtime import BusSettings
from nad.services.runtime.config import BusConfigError, load_zenoh_file
from nad.services.sim.settings import SimSettings
from nad.tools.commands.goal_cli import goal_params
from nad.tools.launch.processes import free_port
from nad.tools.launch.run_robots import RobotRun, plan_robots
from nad.tools.launch.system import PER_ROBOT, Options, Process, RobotGoal, processes, world_shares
from nad.tools.security.bus_acl import user_name
from nad.tools.security.secure_bus import CERT_FILES, exposed_secrets

if TYPE_CHECKING:
    from nad.sim.scenario import Scenario


class UsageError(ValueError):
    """What ``nad run`` refuses before it starts anything."""


@dataclass
class RunPlan:
    """Everything `nad run` decided before starting anything: robots, goal script, run folder, ports
    and Zenoh configs."""

    args: argparse.Namespace  # the parsed command line
    scenario: Scenario
    robots: list[RobotRun]
    script: list | None  # the goal script's entries
    out: Path
    made_out: bool  # the folder is new (removed again if the run never starts)
    configs: dict[str, str]  # process name -> Zenoh config file
    port: int
    endpoint: str
    options: Options
    processes: list[Process]


def make_plan(args) -> RunPlan:
    """The run's plan, or UsageError. Makes the output folder (nothing else is touched)."""
    try:
        params = goal_params(args)
    except ValueError as err:
        raise UsageError(str(err)) from None
    scenario = _scenario(args.scenario)
    script = _load_goal_script(args)
    robots = plan_robots(args, scenario, script, params)
    if isinstance(robots, str):
        raise UsageError(robots)
    if len(robots) == 1:  # one robot: the goal and parameters are the run's own
        args.goal, params = robots[0].goal, robots[0].params
    if len(robots) > 1 and args.via_serial:
        raise UsageError("--via-serial drives one robot; the scenario has several")
    _check_composition(args, robots)
    try:  # the simulator's own rules for the options nad run passes it
        SimSettings(
            args.scenario,
            lockstep=args.rate is None,
            rate=1.0 if args.rate is None else args.rate,
            tick=args.tick,
            camera_every=args.camera_every,
        )
    except ValueError as err:
        raise UsageError(str(err)) from None
    try:
        configs = _zenoh_configs(args, robots)
    except BusConfigError as err:
        raise UsageError(str(err)) from None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    name = args.goal or (Path(args.goals).stem if args.goals else "tasks")
    out: Path = args.out or Path("runs") / f"{Path(args.scenario).stem}-{name}-{stamp}"
    made_out = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    port = args.port or free_port()
    endpoint = f"{_bus_scheme(configs)}/127.0.0.1:{port}"
    if args.via_serial and args.rate is None:
        args.rate = 1.0  # the serial robot runs on the wall clock
    options = _options(args, params, endpoint, out, configs, robots)
    host = {r.name: name for name, rs in world_shares(options) for r in rs}
    for run in robots:  # which process of a composed world hosts each robot
        run.host = host.get(run.name)
    return RunPlan(
        args,
        scenario,
        robots,
        script,
        out,
        made_out,
        configs,
        port,
        endpoint,
        options,
        processes(options, profiles(args)),
    )


def _check_composition(args, robots: list[RobotRun]) -> None:
    """A composition with the simulator as its clock: in lockstep, or in real time at --rate (the
    world process with --sim-time: camera -> wheels with no bus hop) when it is one process."""
    chosen = composition(args.composed) if args.composed else None
    if args.world_processes < 1:
        raise UsageError(f"--world-processes {args.world_processes}: give 1 or more")
    if args.world_processes > 1 and (chosen is None or chosen.clock is None or len(robots) < 2):
        raise UsageError(
            f"--world-processes {args.world_processes}: spreads the robots of --composed "
            f"{WORLD_SET.name} over processes; it needs --composed {WORLD_SET.name} and a "
            "scenario of several robots"
        )
    if args.world_processes > len(robots) >= 2:
        raise UsageError(
            f"--world-processes {args.world_processes}: the scenario has {len(robots)} robots; "
            "give at most one process per robot"
        )
    if chosen is None or chosen.clock is None:
        return
    why = (
        "--via-serial needs the simulator's serial line"
        if args.via_serial
        else "--rate with --world-processes: the shares wait for each other's robots in lockstep"
        if args.rate is not None and args.world_processes > 1
        else None
    )
    if why:
        raise UsageError(
            f"--composed {chosen.name}: the simulator joins the robots' process; {why} "
            f"(use --composed {ROBOT_SET.name})"
        )


def profiles(args) -> set[str]:
    return {"sim", "record", *(["console"] if args.console is not None else [])}


def _load_goal_script(args):
    """``--goals FILE`` checked against the network: its entries, or None."""
    if args.goals is None:
        return None
    from nad.services.organization.network import load_network
    from nad.services.organization.script import ScriptError, load_script

    try:
        return load_script(args.goals, load_network(args.network or DEFAULT_NETWORK))
    except (ScriptError, ValueError, OSError) as err:
        raise UsageError(str(err)) from None


def _scenario(scenario: str):
    from nad.sim.scenario import ScenarioError, load_scenario

    try:
        return load_scenario(scenario)
    except (ScenarioError, OSError, ValueError) as err:
        raise UsageError(str(err)) from None


def _zenoh_configs(args, robots: list[RobotRun]) -> dict[str, str]:
    """Process name -> Zenoh config file: ``--secure DIR`` gives each its own (nad secure-bus;
    with several robots each robot's services their robot's user, ``DIR/r1-motion.json5``),
    ``--zenoh-config FILE`` one for all; each is checked before anything starts, and the secure
    folder's secrets must be private."""
    names = ["router", *(r.name for r in ROLES if r.service or r.name == "run")]
    chosen = (composition(args.composed) or ROBOT_SET) if args.composed else None
    if chosen is not None:  # the composed process logs in as its own user: its members' grants
        names = [n for n in names if n not in chosen.members] + [chosen.name]
    if args.secure is not None:
        configs = {n: str(args.secure / f"{n}.json5") for n in names}
        for r in robots:  # (the simulator's composition is one process, one user, for all)
            if r.process is not None and (chosen is None or chosen.clock is None):
                for service in (ROBOT_SET.name,) if args.composed else PER_ROBOT:
                    configs[r.proc(service)] = str(
                        args.secure / f"{user_name(role(service), r.name)}.json5"
                    )
        problems = exposed_secrets(
            args.secure,
            [Path(c).name for c in _used(configs, robots)] + ["users.txt", CERT_FILES[2]],
        )
        if problems:
            raise BusConfigError("the secure folder: " + "; ".join(problems))
    elif args.zenoh_config is not None:
        configs = dict.fromkeys(names, str(args.zenoh_config))
    else:
        return {}
    for path in _used(configs, robots):
        load_zenoh_file(path)
    return configs


def _used(configs: dict[str, str], robots: list[RobotRun]) -> list[str]:
    """The config files a run gives its processes (a robot of several uses its own, not the
    plain service's)."""
    several = any(r.process is not None for r in robots)
    # with named robots a per-robot role's user is each robot's (r1-bridge): no plain file
    plain = {r.name for r in ROLES if r.per_robot} | {*PER_ROBOT, ROBOT_SET.name}
    return sorted({c for n, c in configs.items() if not (several and n in plain)})


def _bus_scheme(configs: dict[str, str]) -> str:
    """``tls`` where the router's config listens on TLS (its listener is the run's free port)."""
    if "router" not in configs:
        return "tcp"
    settings = BusSettings.for_router(zenoh_config_file=configs["router"])
    return "tls" if any(ep.startswith("tls/") for ep in settings.listen) else "tcp"


def _options(
    args,
    params: dict[str, str],
    endpoint: str,
    out: Path,
    configs: dict[str, str],
    robots: list[RobotRun],
) -> Options:
    """The launch description's options for this run (tools.launch.system builds the command lines)."""
    several = tuple(RobotGoal(r.name, r.goal, r.params) for r in robots if r.process is not None)
    meta = [
        f"scenario={args.scenario}",
        f"network_file={args.network or DEFAULT_NETWORK}",
        *(
            [f"goal={args.goal} {json.dumps(params, sort_keys=True)}"]
            if args.goal and not several
            else []
        ),
        *[
            f"goal.{r.name}={r.goal} {json.dumps(r.params, sort_keys=True)}"
            for r in several
            if r.goal
        ],
        *([f"goal_script={args.goals}"] if args.goals else []),
        *([f"realism={args.realism}"] if args.realism else []),
    ]
    return Options(
        robot=args.robot,
        log_level=args.log_level,
        timing="lockstep" if args.rate is None else "sim-time",
        rate=args.rate or 1.0,
        router_listen=endpoint,
        scenario=args.scenario,
        goal=args.goal,
        goal_params=params,
        goal_script=str(args.goals) if args.goals else None,
        network=str(args.network) if args.network else None,
        recording=str(out / "run.mcap"),
        record_meta=tuple(meta),
        epoch_time=args.epoch_time,
        tick=args.tick,
        duration=args.timeout,
        until_goal=False,  # the run decides when it is over (a goal script may go on)
        camera_every=args.camera_every,
        trajectory=None if args.no_plots else str(out / "trajectory.png"),
        serial_link=str(out / "khepera.pty") if args.via_serial else None,
        console_port=(args.console or free_port()) if args.console is not None else 8080,
        console_calibration=str(out / "calibration") if args.console is not None else None,
        zenoh_configs=configs,
        robots=several,
        realism=args.realism,
        composed=bool(args.composed),
        composition=args.composed or ROBOT_SET.name,
        world_processes=args.world_processes,
        low_latency=args.low_latency,
        watched=True,
    )
