"""``nad eval``: run a goal over many arenas and say, from the ground truth, how it went.

Each run wires the simulator, organization, vision and motion in one process, in the same
lockstep order as ``nad run`` (identical streams; see tools/evaluation/inprocess.py), so an
evaluation measures the real system at a fraction of the cost.

Outcomes: success (the organization said reached and the ground truth agrees), false success
(it said reached, the truth says no), failed (it reported the goal failed, with a reason),
timeout (neither before --timeout), error (the scenario or network could not run).

Runs go to one process per core unless --jobs says otherwise; the table ends with the
throughput (arenas per minute, per core, and the CPU seconds a run took).

Examples:
  nad eval bench/arenas --goal deliver                     # the committed set of 100 arenas
  nad eval bench/arenas --goal push --network my.toml      # a changed network file on the same set
  nad eval random:50 --seed 7 --goal deliver --out runs/eval-7
  nad eval task1a task2b --goal deliver --object blue --ground lightyellow
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from nad.services.runtime.subcommands import add_documented
from nad.sim.realism.spec import profile_choices
from nad.tools.commands.goal_cli import add_goal_arguments, add_network_argument, goal_params

if TYPE_CHECKING:  # the commands import these when they run: `nad --help` stays light
    from nad.tools.evaluation.batch import Summary, Throughput
    from nad.tools.evaluation.runner import RunResult


def register(sub: argparse._SubParsersAction) -> None:
    p = add_documented(
        sub, "eval", "run a goal over many arenas; ground-truth success table", __doc__
    )
    p.add_argument(
        "scenarios",
        nargs="+",
        metavar="SCENARIO",
        help="scenario files, folders of them, .txt lists, shipped names, or random:N",
    )
    p.add_argument("--goal", required=True, help="goal to evaluate (deliver, push, grasp, ...)")
    add_goal_arguments(p)
    p.add_argument("--seed", type=int, default=0, help="seed for random:N arenas (default 0)")
    add_network_argument(p)
    p.add_argument(
        "--realism",
        metavar="PROFILE",
        help=f"every run under this realism profile ({profile_choices()}, or a TOML file), "
        "drawn from each scenario's seed (default: each scenario's [realism], ideal if none)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=0,
        metavar="N",
        help="parallel runs in N local processes (default 0: one per core; never more "
        "processes than runs, and one run runs in this process)",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on an existing Dask distributed scheduler instead (extra 'dask')",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=180.0,
        metavar="S",
        help="simulated seconds per run before it counts as a timeout (default 180)",
    )
    p.add_argument(
        "--out",
        type=Path,
        help="folder for results.csv, results.json and pictures (default runs/eval-GOAL-TIME)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the pictures")
    p.add_argument(
        "--min-success",
        type=float,
        default=0.0,
        metavar="RATE",
        help="exit 1 when the success rate is below RATE (0..1; default 0)",
    )
    p.set_defaults(func=cmd_eval)


def processes_for(jobs: int, runs: int) -> int:
    """The local processes of ``--jobs`` for ``runs`` runs: 0 is one per core; never more than
    runs (one run runs in this process)."""
    return max(1, min(jobs or os.cpu_count() or 1, runs))


def _error(message: str) -> int:
    print(f"nad eval: error: {message}", file=sys.stderr)
    return 2


def cmd_eval(args: argparse.Namespace) -> int:
    from nad.tools.evaluation.batch import (
        Interrupted,
        Job,
        ProgressBar,
        ScenarioListError,
        Throughput,
        expand_scenarios,
        run_jobs,
        summarize,
    )

    try:
        params = goal_params(args)
    except ValueError as err:
        return _error(str(err))
    problem = _check_options(args, params)
    if problem:
        return _error(problem)
    out: Path = args.out or Path("runs") / f"eval-{args.goal}-{time.strftime('%Y%m%d-%H%M%S')}"
    try:
        scenarios = expand_scenarios(args.scenarios, seed=args.seed, generated_dir=out / "arenas")
    except (ScenarioListError, ValueError, OSError) as err:
        return _error(str(err))
    out.mkdir(parents=True, exist_ok=True)
    network = str(args.network) if args.network else None
    realism = str(args.realism) if args.realism else None
    jobs = [Job(s, args.goal, params, network, args.timeout, realism) for s in scenarios]
    workers = processes_for(args.jobs, len(jobs))
    where = f"on {args.scheduler}" if args.scheduler else f"in {workers} process(es)"
    print(
        f"nad eval: {len(jobs)} runs of {args.goal} {where}"
        + (f", realism {args.realism}" if args.realism else ""),
        file=sys.stderr,
    )
    wall0 = time.monotonic()
    interrupted = False
    try:
        results = run_jobs(jobs, workers, args.scheduler, ProgressBar(len(jobs)))
    except ScenarioListError as err:
        return _error(str(err))
    except Interrupted as stop:  # Ctrl-C: the runs that ended are kept and written
        interrupted, results = True, stop.done
        print(f"\nnad eval: {stop}; the table and files hold those", file=sys.stderr)
        if not results:
            return 130
    wall = time.monotonic() - wall0
    summary = summarize(results)
    speed = Throughput.of(results, wall, workers, args.scheduler)

    _print_table(results, summary, args.goal, speed)
    _write_tables(out, results, summary, args, speed, len(jobs))
    if not args.no_plots:
        _write_pictures(results, out, args.goal)
    print(f"results in {out}/ (results.csv, results.json)")
    if interrupted:
        return 130
    failed_honesty = summary.counts["false_success"] or summary.counts["error"]
    return 1 if failed_honesty or summary.success_rate < args.min_success else 0


def _print_table(results: list[RunResult], summary: Summary, goal: str, speed: Throughput) -> None:
    """The evaluation table, the wall time and throughput, and a line for each run that did
    not succeed."""
    from nad.tools.evaluation.batch import table_lines

    print("\n".join(table_lines(summary, goal)))
    print(f"  wall time                   {speed.wall:.1f} s")
    print(speed.line())
    bad = [r for r in results if r.outcome != "success"]
    if bad:
        print("\nruns that did not succeed")
        for r in bad:
            print(f"  {Path(r.scenario).stem:24s} {r.outcome:14s} {r.reason.splitlines()[0][:110]}")


def _write_pictures(results: list[RunResult], out: Path, goal: str) -> None:
    from nad.tools.evaluation.pictures import write_failure_grid, write_histogram

    for path in (
        write_histogram(results, out / "time_to_goal.png", goal),
        write_failure_grid(results, out / "failed_runs.png"),
    ):
        if path is not None:
            print(f"wrote {path}")


def _check_options(args: argparse.Namespace, params: dict[str, str]) -> str | None:
    """The first bad option of ``nad eval``, named, before any run."""
    if args.jobs < 0:
        return "--jobs must be >= 0"
    if not 0.0 <= args.min_success <= 1.0:
        return "--min-success must be between 0 and 1"
    if args.timeout <= 0:
        return "--timeout must be > 0"
    return _check_goal(args.goal, params, args.network) or _check_realism(args.realism)


def _check_realism(realism: str | None) -> str | None:
    """A bad --realism profile is named once, before any run."""
    if realism is None:
        return None
    from nad.sim.realism.spec import RealismError, load_realism

    try:
        load_realism(realism)
    except RealismError as err:
        return f"--realism: {err}"
    return None


def _check_goal(goal: str, params: dict[str, str], network: Path | None) -> str | None:
    """The goal and the network are checked once, before any run (parameters may come from the
    scenarios' own [task] tables, so only the goal name is checked here)."""
    from nad.services.organization.core import OrganizationCore
    from nad.tools.evaluation.judge import RULES

    try:
        core = OrganizationCore.from_file(network) if network else OrganizationCore.from_file()
    except (ValueError, OSError) as err:
        return str(err)
    if goal not in core.goal_names():
        return f"unknown goal {goal!r}; the network's goals: {', '.join(core.goal_names())}"
    if goal not in RULES:
        return f"goal {goal!r} has no ground-truth rule; judged goals: {', '.join(sorted(RULES))}"
    return None


def _write_tables(out: Path, results, summary, args, speed: Throughput, asked: int) -> None:
    """results.csv and results.json of the runs that ended (fewer than ``asked`` after Ctrl-C)."""
    rows = [r.as_row() for r in results]
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    doc = {
        "goal": args.goal,
        "network": str(args.network) if args.network else "khepera (shipped)",
        "realism": args.realism or "the scenarios' own",
        "timeout": args.timeout,
        "runs_asked": asked,
        "complete": len(results) == asked,
        "wall_time": speed.wall,
        "throughput": speed.as_dict(),
        "counts": summary.counts,
        "success_rate": summary.success_rate,
        "median_time_to_goal": summary.median_time,
        "p90_time_to_goal": summary.p90_time,
        "runs": rows,
    }
    (out / "results.json").write_text(json.dumps(doc, indent=1))
