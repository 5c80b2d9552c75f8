"""The robots of a ``nad run`` and the goal each starts on.

A scenario with one ``[robot]`` is run as the robot ``--robot`` (default khepera); one with
``[[robots]]`` runs every robot it lists, each under its own name with an organization, vision
and motion of its own. ``--goal`` (with its parameters) applies to every robot; without it each
robot starts on its own ``task`` or else the file's ``[task]``; a goal script goes to every
robot's organization.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from nad.services.dataflow import ROBOT_SET, composition
from nad.sim.scenario import Scenario
from nad.tools.evaluation.runner import params_the_goal_takes
from nad.tools.launch.run_report import RunWatch


@dataclass
class RobotRun:
    """One robot of the run: its name on the bus, the goal it starts on, what the run saw of it."""

    name: str
    goal: str | None
    params: dict[str, str]
    watch: RunWatch
    process: str | None = (
        None  # the suffix of its processes' names (organization-<process>); None: one robot
    )
    resume: bool = False  # its restarted organization is to get the current goal again
    stale: set[tuple[str, str]] = field(default_factory=set)  # tokens up when the clock was held
    composed: bool = False  # its organization, vision and motion run in one process (nad-robot)
    composition: str = ROBOT_SET.name  # which composition (the dataflow's), when composed
    host: str | None = None  # the process of a composed world that hosts it (world, world-2)

    def proc(self, service: str) -> str:
        """The name of the process that runs ``service`` for this robot (composed: nad-robot's)."""
        c = composition(self.composition) or ROBOT_SET
        if self.composed and service in c.members:
            if c.clock is not None:  # the simulator's composition: its process, or its share
                return self.host or c.name
            service = c.name
        return service if self.process is None else f"{service}-{self.process}"


def plan_robots(
    args, scenario: Scenario, script: list | None, cli_params: dict[str, str]
) -> list[RobotRun] | str:
    """Every robot of the run with its starting goal, or the error why there is none."""
    names = scenario.robot_names
    if args.robots is not None:
        wanted = [n for n in args.robots.split(",") if n]
        if not names:
            return (
                f"--robots: scenario {args.scenario!r} has one robot ([robot]); several robots "
                "need a scenario with [[robots]] entries (e.g. duo)"
            )
        if sorted(wanted) != sorted(names):
            return f"--robots {args.robots}: the scenario's robots are {','.join(names)}; name every one of them"
    runs = []
    for name in names or (None,):
        task = scenario.task_of(name)
        goal = args.goal
        if goal is None and script is None:
            if task.goal is None:
                of = "" if name is None else f" (none for robot {name!r} either)"
                return f"--goal is needed: scenario {args.scenario!r} names no goal in its [task] table{of}"
            goal = task.goal
        if goal is None and cli_params:
            return "--object/--ground/--param need --goal (a script gives each goal's params)"
        params = (
            {**params_the_goal_takes(task.params, goal, args.network), **cli_params} if goal else {}
        )
        runs.append(
            RobotRun(
                name or args.robot,
                goal,
                params,
                RunWatch(dt=args.tick),
                process=name,
                composed=bool(getattr(args, "composed", None)),
                composition=getattr(args, "composed", None) or ROBOT_SET.name,
            )
        )
    return runs
