"""``nad run``: the whole system in simulation on one goal, as separate processes, recorded to MCAP.

In three parts: the plan (tools.run_plan: every check, one usage error), the session
(tools.run_session: start, supervise, stop in the dataflow's stages) and the report (here, from
tools.run_report: the human summary and ``--summary-json``).

Starts the processes of the launch description (tools.launch.system) on a free loopback port: router,
recorder, organization, vision, motion and the simulator; the goal (``--goal``) and a goal script
(``--goals``) go to the organization. Restarts a process that dies (tools.supervise). Runs until
the last goal has settled (reached, failed or cancelled), a timeout or a signal; stops everything
in order; prints the behavioral sequence, the goals, the outcome from the ground truth, wall time
and ticks, restarts and losses; writes the recording and pictures into ``--out``.

A scenario with ``[[robots]]`` runs every robot it lists: one router, recorder and simulator,
and an organization, vision and motion per robot (``organization-r1``, ...), each robot on its
own goal (tools.run_robots); the summary has a section per robot and the run succeeds only if
every robot's last goal was reached.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

from nad.services.console.settings import DEFAULT_PORT as DEFAULT_CONSOLE_PORT
from nad.services.console.settings import port_number as console_port
from nad.services.dataflow import COMPOSITIONS, ROBOT_SET, WORLD_SET
from nad.services.runtime.awake import CpuAwake
from nad.services.runtime.log import LOG_LEVELS, setup_logging
from nad.services.runtime.option_fields import add_field_options
from nad.services.runtime.service import add_low_latency_argument
from nad.services.runtime.subcommands import add_documented
from nad.services.sim.settings import UNTIL_GOAL_SETTLE, SimSettings
from nad.sim.realism.spec import profile_choices
from nad.tools.commands.goal_cli import add_goal_arguments, add_network_argument
from nad.tools.launch.processes import CLEAN_EXITS, describe_exit
from nad.tools.launch.run_plan import RunPlan, UsageError, make_plan
from nad.tools.launch.run_report import (
    goal_records,
    health,
    health_lines,
    outcome,
    recorder_loss,
    recording_lines,
    sequence,
    sequence_lines,
    verdict_line,
)
from nad.tools.launch.run_robots import RobotRun
from nad.tools.launch.run_session import Session, StartError, run_session


def cmd_run(args: argparse.Namespace) -> int:
    with contextlib.ExitStack() as held:
        if args.low_latency:  # system-wide: held here, it serves every process of the run
            print(held.enter_context(CpuAwake()).describe(), file=sys.stderr)
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    try:
        plan = make_plan(args)
        session = run_session(plan)
    except UsageError as err:
        print(f"nad run: error: {err}", file=sys.stderr)
        return 2
    except StartError as err:
        print(f"nad run: {err}")
        return 3
    return _report(plan, session)


def _report(plan: RunPlan, session: Session) -> int:
    """The human summary on stdout (and with ``--summary-json`` every field of it as JSON); the
    exit code: 0 only if every robot's last goal was reached, as the ground truth says."""
    args, robots, out = plan.args, plan.robots, plan.out
    per_robot = [_report_robot(r, args.scenario, session.ended) for r in robots]
    ticks = max((r.watch.truth.tick + 1 for r in robots if r.watch.truth), default=0)
    sim_s = ticks * args.tick
    launcher, supervisor = session.launcher, session.supervisor
    print(
        f"wall time {session.wall_s:.1f} s, {ticks} ticks = {sim_s:.1f} s simulated "
        f"({sim_s / session.wall_s:.1f}x real time)"
    )
    realism = args.realism or (
        None if plan.scenario.realism.is_ideal() else plan.scenario.realism.profile
    )
    if realism:
        print(f"realism: {realism} (drawn from the scenario's seed {plan.scenario.seed})")
    print("\n".join(supervisor.lines()))
    print("\n".join(health_lines(launcher)))
    for line in recording_lines(out):
        print(line)
    pictures = _write_pictures(out, robots, args)
    print(f"recording, logs and pictures in {out}/")
    warnings = [
        f"{name} {describe_exit(rc)}; see {out}/logs/{name}.log"
        for name, rc in launcher.exited()
        if rc not in CLEAN_EXITS
    ]
    for w in warnings:
        print(f"warning: {w}")
    code = 0 if all(r["ok"] for r in per_robot) else 1
    if args.summary_json is not None:
        summary = {
            "scenario": args.scenario,
            "realism": realism,
            "out": str(out),
            "exit_code": code,
            "ended": session.ended,
            "wall_s": session.wall_s,
            "ticks": ticks,
            "sim_s": sim_s,
            "robots": per_robot,
            **_session_record(session),
            "recordings": sorted(p.name for p in out.glob("run*.mcap")),
            "pictures": [str(p) for p in pictures],
            "warnings": warnings,
        }
        args.summary_json.write_text(json.dumps(summary, indent=2) + "\n")
    return code


def _report_robot(r: RobotRun, scenario: str, ended: str) -> dict:
    """One robot's part of the summary printed (sequence, goals, outcome, verdict); its record."""
    of = "" if r.process is None else f" of robot {r.name}"
    watch, last = r.watch, r.watch.goals.current
    result = outcome(watch, last, scenario)
    verdict = verdict_line(watch, last, result.ok, ended)
    print(f"\nbehavioral sequence (motor neurons){of}")
    print("\n".join(sequence_lines(watch)))
    print(f"\ngoals{of}")
    print("\n".join(watch.goals.lines()))
    print(f"\noutcome (ground truth, judged for the last goal){of}")
    print("\n".join(result.lines()))
    print(f"\n{'' if r.process is None else f'{r.name}: '}{verdict}")
    return {
        "name": r.name,
        "sequence": sequence(watch),
        "goals": goal_records(watch),
        "cancelled_step": watch.goals.cancelled_step,
        "ok": result.ok,
        "verdict": verdict,
        "outcome": {
            "goal": result.goal,
            "truth_agrees": result.truth_agrees,
            "reason": result.reason,
            "bricks": result.bricks,
        },
    }


def _session_record(session: Session) -> dict:
    """The supervisor's and launcher's part of the summary: restarts, clock holds, losses."""
    supervisor, launcher = session.supervisor, session.launcher
    return {
        "restarts": [
            {"process": x.name, "how": x.how, "step": x.step, "attempt": x.attempt}
            for x in supervisor.restarts
        ],
        "clock_holds": [{"processes": names, "s": s} for names, s in supervisor.holds],
        "dropped_input": health(launcher),
        "recorder_loss": recorder_loss(launcher),
    }


def _write_pictures(out: Path, robots: list[RobotRun], args) -> list[Path]:
    if args.no_plots:
        return []
    from nad.tools.launch.run_plots import write_run_pictures

    written = [
        path for r in robots for path in write_run_pictures(out, r.watch, args.scenario, r.process)
    ]
    for path in written:
        print(f"wrote {path}")
    if (out / "trajectory.png").exists():
        written.append(out / "trajectory.png")
        print(f"wrote {out / 'trajectory.png'}")
    return written


def _add_process_arguments(p: argparse.ArgumentParser) -> None:
    """How the processes meet on the bus (secure or a Zenoh config) and whether composed."""
    bus = p.add_mutually_exclusive_group()
    bus.add_argument(
        "--secure",
        type=Path,
        metavar="DIR",
        help="a secure bus: TLS, a user per process, access control, from DIR as "
        "`nad secure-bus DIR` wrote it (DIR/router.json5, DIR/motion.json5, ...)",
    )
    bus.add_argument(
        "--zenoh-config",
        type=Path,
        metavar="FILE",
        help="one Zenoh JSON5 config for the router and every process (see docs/security.md)",
    )
    add_composed_argument(p)
    p.add_argument(
        "--world-processes",
        type=int,
        default=1,
        metavar="N",
        help=f"with --composed {WORLD_SET.name} and several robots: spread the robots over N "
        "processes, the simulator's and N-1 more nad-robot processes (world-2, ...), so that "
        "several cores share the tick's work (default 1: all in one process)",
    )


_COMPOSED_HELP = (
    "organization, vision and motion of each robot in one process (nad-robot), "
    "handing each other their messages in memory: fewer processes, less memory "
    "and latency, one unit to restart; every message is still on the bus "
    f"(default: a process per service, each isolated). SET {ROBOT_SET.name} (the default) "
    f"or {WORLD_SET.name}: the simulator joins the process too, with every robot's "
    "services (in lockstep, or in real time with --rate; it is the clock and the world, so "
    "the process is not restarted)"
)


def add_composed_argument(p: argparse.ArgumentParser, help: str = _COMPOSED_HELP) -> None:
    """``--composed [SET]``: a composition's name, robot when bare (also a bench's, passed on
    to ``nad run``, with its own ``help``)."""
    p.add_argument(
        "--composed",
        nargs="?",
        const=ROBOT_SET.name,
        choices=[c.name for c in COMPOSITIONS],
        metavar="SET",
        help=help,
    )


def _add_task_arguments(p: argparse.ArgumentParser) -> None:
    """What to run: the scenario and its goals."""
    p.add_argument(
        "--scenario",
        default="task1a",
        help="scenario name (task1a, task1b, task2a, task2b) or TOML file",
    )
    p.add_argument(
        "--goal",
        help="goal (deliver, push, grasp, ...); default: the goal the scenario's [task] "
        "names, with its parameters (task1a/1b: deliver green to lightblue, "
        "task2a: push blue to lightyellow, task2b: deliver blue to lightyellow); "
        "with several robots: every robot's goal (default: each robot's own task)",
    )
    add_goal_arguments(p)
    p.add_argument(
        "--goals",
        type=Path,
        metavar="FILE",
        help="goal script (TOML [[goal]] entries: set a goal or cancel at_step, at_time, or "
        "when a neuron goes on/off); the organization applies it, after --goal if given",
    )


def _add_timing_arguments(p: argparse.ArgumentParser) -> None:
    """The clock: lockstep or a rate, the tick, the camera's period and the time limits."""
    timing = p.add_mutually_exclusive_group()
    timing.add_argument(
        "--lockstep",
        action="store_true",
        default=True,
        help="deterministic, as fast as the machine allows (default)",
    )
    timing.add_argument(
        "--rate", type=float, default=None, help="real time times R instead of lockstep"
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=180.0,
        metavar="S",
        help="simulated seconds before giving up (default 180)",
    )
    p.add_argument(
        "--wall-timeout",
        type=float,
        default=600.0,
        metavar="S",
        help="wall seconds before giving up (default 600)",
    )
    p.add_argument(
        "--settle",
        type=int,
        default=UNTIL_GOAL_SETTLE,
        metavar="TICKS",
        help=f"ticks to keep running after the goal (default {UNTIL_GOAL_SETTLE})",
    )
    # the simulator's own options, with its defaults
    add_field_options(
        p,
        SimSettings,
        ("tick", "camera_every"),
        help={"camera_every": "camera frame every N ticks (default 1; >1 needs --rate)"},
    )


def _add_world_arguments(p: argparse.ArgumentParser) -> None:
    """The simulated world: serial link, network, realism and which robots."""
    p.add_argument(
        "--via-serial",
        action="store_true",
        help="drive the simulated robot through its emulated serial line and nad-bridge, "
        "as a real Khepera II (real time, --rate 1 unless given)",
    )
    add_network_argument(p)
    p.add_argument(
        "--realism",
        metavar="PROFILE",
        help="simulate a real camera, light, IR, wheels and link: a profile "
        f"({profile_choices()}; sim/realism/profiles/) or a TOML file, drawn from the scenario's seed "
        "(default: the scenario's [realism] table, ideal if none)",
    )
    p.add_argument(
        "--robot",
        default="khepera",
        help="robot name in the keys (default khepera) of a scenario's one [robot]",
    )
    p.add_argument(
        "--robots",
        metavar="NAME,NAME",
        help="the scenario's [[robots]], named to be sure of them (the default runs every robot the "
        "scenario lists: one organization, vision and motion each, one router, recorder and "
        "simulator); --goal then applies to every robot, else each its own task",
    )


def _add_output_arguments(p: argparse.ArgumentParser) -> None:
    """What the run leaves behind (the output folder, pictures, summary, recording clock) and its log."""
    p.add_argument(
        "--out", type=Path, help="directory for the recording, logs and pictures (default runs/...)"
    )
    p.add_argument("--no-plots", action="store_true", help="skip the pictures")
    p.add_argument(
        "--summary-json",
        type=Path,
        metavar="FILE",
        help="also write every field of the summary as JSON: sequence, goals, outcome, "
        "ticks, restarts, dropped input, recorder loss, files",
    )
    add_low_latency_argument(p)
    p.add_argument(
        "--epoch-time",
        action="store_true",
        help="recording's log times on an epoch base (the run's start), so Foxglove shows a date; "
        "default: the simulation clock from 0",
    )
    p.add_argument("--log-level", default="warning", choices=LOG_LEVELS)


def register(sub: argparse._SubParsersAction) -> None:
    p = add_documented(
        sub, "run", "run the whole system in simulation on one goal, recording to MCAP", __doc__
    )
    _add_task_arguments(p)
    _add_timing_arguments(p)
    _add_world_arguments(p)
    p.add_argument(
        "--port", type=int, default=0, help="router port on 127.0.0.1 (default: a free one)"
    )
    p.add_argument(
        "--console",
        nargs="?",
        type=console_port,
        const=DEFAULT_CONSOLE_PORT,
        metavar="PORT",
        help=f"also serve the web console on http://127.0.0.1:PORT (default {DEFAULT_CONSOLE_PORT}; "
        "0 = a free one); --rate 1 to watch in real time; its camera panel's colour "
        "calibration keeps frames and marks in OUT/calibration",
    )
    _add_process_arguments(p)
    _add_output_arguments(p)
    p.set_defaults(func=cmd_run)
