"""``nad run``, part 2: the session. Starts the plan's processes (the router first, the services
at once while it comes up; each checks its own inputs), watches the bus until every robot's goal has settled, restarts what dies
(tools.supervise), and stops everything in the dataflow's stop stages."""

from __future__ import annotations

import functools
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from nad.services.composed.options import prefixed
from nad.services.dataflow import role, stop_stages
from nad.services.runtime import BusSettings, Node
from nad.services.runtime.config import bus_open_error
from nad.services.runtime.service import EXIT_USAGE
from nad.tools.launch.processes import Launcher, describe_exit, wait_listening
from nad.tools.launch.run_goals import GoalRecord, run_over
from nad.tools.launch.run_plan import RunPlan, UsageError
from nad.tools.launch.run_robots import RobotRun
from nad.tools.launch.supervise import Supervisor
from nad.tools.launch.system import Options, Process, clock_process, service_of


class StartError(RuntimeError):
    """The bus could not be brought up (exit 3)."""


@dataclass
class Session:
    """How a `nad run` session ended, how long it took, and the launcher and supervisor that ran it."""

    ended: str  # why the watch ended: reached, failed, cancelled, a timeout, a death
    wall_s: float
    launcher: Launcher
    supervisor: Supervisor


def run_session(plan: RunPlan) -> Session:
    """Carry out ``plan``; UsageError for inputs a service refused (the run folder, if new, is
    removed again), StartError when the bus could not be opened."""
    args, out = plan.args, plan.out
    launcher = Launcher(out / "logs", env={"NAD_CONNECT": plan.endpoint, "NAD_MODE": "client"})
    wall0 = time.monotonic()
    router, *services = plan.processes
    launcher.start(router.name, router.module, *router.args)
    # The services start at once, importing while the router comes up (a client retries its
    # connection for 10 s); the simulator's first tick waits for this process's token too, so
    # the watch hears every message.
    for old in out.glob("run*.mcap"):  # a new run in the same --out replaces its recording
        old.unlink()
    _start_services(launcher, services, out)
    _wait_router(plan, launcher)
    node = Node(
        "run",
        robot=args.robot,
        bus_log=False,
        settings=BusSettings(connect=(plan.endpoint,), zenoh_config_file=plan.configs.get("run")),
    )
    try:
        node.open()
    except Exception as err:  # zenoh raises its own ZError
        launcher.stop_all()
        raise StartError(bus_open_error(err, node.settings)) from None
    problem: str | None = None
    _announce(plan)
    try:
        _watch_robots(node, plan)
        node.announce()  # subscribed: the simulator may start ticking
        node.install_signals()  # until node.close(), after every service has stopped
        supervisor = Supervisor(
            launcher,
            {p.name: p.restarts for p in plan.processes},
            extra_args=lambda name: _restart_args(name, args, plan.robots),
        )
        ended = _watch(node, supervisor, plan, wall0)
        problem = _refused(launcher)
    finally:
        first, *rest = stop_order(plan.processes, plan.options)
        launcher.stop_stages([first])  # the clock: nothing moves any more; the rest keeps running
        node.poll(0.05)  # its last truth and goal messages, still on their way
        launcher.stop_all(rest)
        node.close()
    if problem is not None:
        if plan.made_out:
            shutil.rmtree(out, ignore_errors=True)
        raise UsageError(problem)
    return Session(ended, time.monotonic() - wall0, launcher, supervisor)


def _wait_router(plan: RunPlan, launcher: Launcher) -> None:
    """StartError, with everything stopped again, when the router does not come up."""
    if not wait_listening(plan.port):
        tail = launcher.log_tail("router")
        launcher.stop_all()
        raise StartError(f"the router did not come up on {plan.endpoint}:\n{tail}")


def _refused(launcher: Launcher) -> str | None:
    """The services' own refusals of their inputs (exit 2, their error lines), if any refused.

    The scenario, network and goals are checked by the services themselves, before their bus
    opens (the simulator builds the world, the organization the network and its goal), so this
    process, the supervisor, never holds numpy, OpenCV or pymunk."""
    errors = []
    for name, rc in launcher.exited():
        if rc == EXIT_USAGE:
            lines = [
                ln.split(": error: ", 1)[1]
                for ln in launcher.log_text(name).splitlines()
                if ": error: " in ln
            ]
            errors += [f"{name}: {ln}" for ln in lines] or [f"{name}: {launcher.log_tail(name)}"]
    return "; ".join(errors) or None


def _watch_robots(node: Node, plan: RunPlan) -> None:
    """Each robot's watch follows its behaviors, goal status and ground truth (and its network's
    state, for the pictures)."""
    for r in plan.robots:
        node.subscribe("org/behaviors", r.watch.on_behaviors, robot=r.name)
        node.subscribe("org/goal/status", r.watch.on_goal, robot=r.name)
        node.subscribe("sim/truth", r.watch.on_truth, robot=r.name)
        if not plan.args.no_plots:
            node.subscribe("org/state", r.watch.on_state, robot=r.name)


def _start_services(launcher: Launcher, services: list[Process], out: Path) -> None:
    """Start every service (the router started), in order; the bridge once the serial simulator's
    pty is there (it opens it)."""
    for p in services:
        if p.name == "bridge":
            deadline = time.monotonic() + 20
            while (
                not (out / "khepera.pty").exists()
                and time.monotonic() < deadline
                and not launcher.exited()
            ):
                time.sleep(0.05)
        launcher.start(p.name, p.module, *p.args)


def stop_order(plan: list[Process], options: Options) -> list[list[str]]:
    """The run's processes in the dataflow's stop stages (each robot's with its service's)."""
    stages = stop_stages(dict.fromkeys(service_of(p.name, options)[0] for p in plan))
    return [[p.name for p in plan if service_of(p.name, options)[0] in stage] for stage in stages]


def _announce(plan: RunPlan) -> None:
    args = plan.args
    login = ""
    if plan.configs:  # a secure bus: a tool by hand logs in as the operator
        login = f" --zenoh-config {args.secure / 'operator.json5' if args.secure else plan.configs['run']}"
    print(
        f"bus: router on {plan.endpoint} (e.g. nad echo org/behaviors --connect {plan.endpoint}{login}); "
        f"logs in {plan.out / 'logs'}",
        file=sys.stderr,
    )
    if args.console is not None:
        console_at = next(
            p.args[p.args.index("--port") + 1] for p in plan.processes if p.name == "console"
        )
        print(
            f"console: http://127.0.0.1:{console_at}/ (nad console; logs/console.log)",
            file=sys.stderr,
            flush=True,
        )


def _progress(robots: list[RobotRun]) -> None:
    """One overwritten status line on a terminal: simulated time and the active motor neurons."""
    step = max(r.watch.last_step for r in robots)
    active = " | ".join(
        ", ".join(label for _, label in sorted(r.watch.active)) or "-" for r in robots
    )
    line = f"t = {max(step, 0) * robots[0].watch.dt:6.2f} s  step {max(step, 0):5d}  {active}"
    print(f"\r{line[:110]:<110}", end="", file=sys.stderr, flush=True)


def _watch(node: Node, supervisor: Supervisor, plan: RunPlan, wall0: float) -> str:
    """Dispatch until every robot's goal has settled, the simulator ends, a service dies for
    good, a timeout or a signal; says which."""
    tty = sys.stderr.isatty()
    try:
        return _watch_until_done(node, supervisor, plan, wall0, tty)
    finally:
        # never leave the clock stopped
        supervisor.release_clock(clock_process(plan.options), lambda _name: True, force=True)
        if tty:
            print(file=sys.stderr)  # end the progress line


def _all_over(robots: list[RobotRun], scripted: int, settle: int) -> str | None:
    """Why the run is over once it is for every robot (one word if they agree), or None."""
    overs = [
        run_over(r.watch.goals, r.watch.last_step, (1 if r.goal else 0) + scripted, settle)
        for r in robots
    ]
    if any(o is None for o in overs):
        return None
    if len(set(overs)) == 1:
        return overs[0]
    return ", ".join(f"{r.name} {o}" for r, o in zip(robots, overs, strict=True))


def _watch_until_done(
    node: Node, supervisor: Supervisor, plan: RunPlan, wall0: float, tty: bool
) -> str:
    args, robots, scripted = plan.args, plan.robots, len(plan.script or [])
    launcher = supervisor.launcher
    clock = clock_process(plan.options)
    next_progress = 0.0
    stale: set[tuple[str, str, str]] = (
        set()
    )  # (robot, service, session) of tokens up when the clock was held
    while not node.stopping:
        node.poll(0.05)
        if tty and time.monotonic() >= next_progress:
            next_progress = time.monotonic() + 0.25
            _progress(robots)
        over = _all_over(robots, scripted, args.settle)
        if over is not None:
            return over
        if launcher.services[clock].proc.poll() is not None:
            rc = launcher.services[clock].proc.returncode
            node.poll(0.3)
            return (
                "simulation ended (timeout)"
                if rc == 0
                else f"simulator ({clock}) {describe_exit(rc)}:\n{launcher.log_tail(clock)}"
            )
        before = len(supervisor.restarts)
        dead = supervisor.check(max(r.watch.last_step for r in robots))
        if dead is not None:
            name, rc = dead
            return f"{name} {describe_exit(rc)} (restarts used up):\n{launcher.log_tail(name)}"
        if args.rate is None and len(supervisor.restarts) > before:
            if supervisor.held_since is None:  # the dead ones' tokens may linger
                stale = {
                    (r.name, n, zid) for r in robots for n, zid in node.live_instances(0.3, r.name)
                }
            supervisor.hold_clock(clock, [r.name for r in supervisor.restarts[before:]])
        supervisor.release_clock(clock, functools.partial(_is_back, node, plan=plan, stale=stale))
        restarted = {x.name for x in supervisor.restarts[before:]}
        for r in robots:
            goals = r.watch.goals
            if r.proc("organization") in restarted:
                goals.organization_restarted()
                r.resume = goals.current is not None and goals.cancelled_step is None
            if (
                r.resume
                and goals.current is not None
                and "organization" in node.live_services(0.3, r.name)
                and _set_current_goal(node, goals.current, r.name)
            ):
                r.resume = False
                goals.resumed()
        if time.monotonic() - wall0 > args.wall_timeout:
            return f"wall-clock timeout after {args.wall_timeout} s"
    return "interrupted"


def _restart_args(name: str, args, robots: list[RobotRun]) -> tuple[str, ...]:
    """A restarted organization goes on with its goal script where the dead one was: the
    entries that took effect (every goal change but the --goal one) are skipped."""
    r = next((r for r in robots if r.proc("organization") == name), None)
    if r is None or not args.goals:
        return ()
    skip = ("--goals-skip", str(max(0, r.watch.goals.changes - (1 if r.goal else 0))))
    return prefixed("organization", skip) if r.composed else skip


def _is_back(node: Node, name: str, *, plan: RunPlan, stale: set[tuple[str, str, str]]) -> bool:
    """A restarted service is back: the router listens again, a service has a new token up."""
    if name == "router":
        return wait_listening(plan.port, 0.05)
    service, robot = service_of(name, plan.options)
    live = node.live_instances(0.3, robot)
    # a composed process is back when each of its members has a new token up
    return all(
        any(n == s and (robot, n, zid) not in stale for n, zid in live)
        for s in role(service).hosts or (service,)
    )


def _set_current_goal(node: Node, rec: GoalRecord, robot: str) -> bool:
    """Give a restarted organization the goal it had; True once it accepted it."""
    from nad.bus_schemas import GoalRequest

    try:
        reply = node.request(
            "org/goal",
            GoalRequest(action="set", goal=rec.goal, params=rec.params),
            timeout_s=1.0,
            robot=robot,
        )
    except (TimeoutError, RuntimeError):
        return False
    print(
        f"nad run: restarted organization given its goal again: {reply.message}",
        file=sys.stderr,
        flush=True,
    )
    return reply.accepted
