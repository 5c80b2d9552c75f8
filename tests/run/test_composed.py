"""Composed mode in the launch description: one nad-robot process per robot in place of its
organization, vision and motion, given exactly their options, waited for by the simulator under
their tokens, stopped in their stage, restarted as one unit (kill -9 mid-run: the goal is still
reached), logging in as one bus user with the union of their grants."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from nad.services.composed.__main__ import main as composed_main
from nad.services.composed.__main__ import parser, robot_groups
from nad.services.composed.options import member_args, node_module
from nad.services.dataflow import ROBOT_SET, WORLD_SET, role
from nad.services.dataflow import composition as composition_named
from nad.services.runtime import Node
from nad.services.runtime.service import make_parser
from nad.tools.launch.run_session import stop_order
from nad.tools.launch.system import Options, RobotGoal, processes, service_of
from nad.tools.security.bus_acl import allowed, users
from tests.helpers.runs import TASK_1A, nad_run
from tests.helpers.supervision import service_pids, supervised_run

TWO = (RobotGoal("r1", "deliver", {"object": "green"}), RobotGoal("r2", "push", {"object": "blue"}))


def _arg(p, flag: str) -> str:
    return p.args[p.args.index(flag) + 1]


def test_a_composed_run_has_one_robot_process_per_robot_and_the_simulator_waits_for_its_members():
    for o, names in (
        (Options(composed=True, timing="lockstep"), ["robot"]),
        (Options(composed=True, timing="lockstep", robots=TWO), ["robot-r1", "robot-r2"]),
    ):
        procs = {p.name: p for p in processes(o)}
        assert not set(procs) & {"organization", "vision", "motion", "organization-r1"}
        assert [n for n in procs if n.startswith("robot")] == names
        waits = _arg(procs["sim"], "--wait-for").split(",")
        for name in names:
            robot = name.partition("-")[2]
            assert {f"{robot}/{m}" if robot else m for m in ROBOT_SET.members} <= set(waits)
            assert procs[name].module == "nad.services.composed" and procs[name].restarts == 3
        stages = stop_order(list(procs.values()), o)
        assert stages[0] == ["sim"] and set(names) <= set(stages[2]) and stages[-1] == ["router"]


@pytest.mark.parametrize("robots", [(), TWO])
def test_each_member_gets_the_options_its_own_command_line_would(robots):
    o = Options(
        timing="lockstep", network="services/organization/networks/khepera.toml", robots=robots
    )
    separate = {p.name: p for p in processes(o)}
    composed = {p.name: p for p in processes(Options(**{**o.__dict__, "composed": True}))}
    for name, p in composed.items():
        if not name.startswith("robot"):
            assert separate[name] == p, name  # the rest of the run is the same
            continue
        args = parser().parse_args(p.args)
        for member in ROBOT_SET.members:
            own = separate[name.replace("robot", member)]
            alone = make_parser(f"nad-{member}", "")
            node_module(member).add_arguments(alone)
            assert vars(member_args(args, member)) == vars(alone.parse_args(own.args)), member


def test_the_composed_user_may_do_what_its_members_may_and_nothing_else():
    assert "robot" in users() and "r2-robot" in users(("r1", "r2"))
    scope = ("khepera",)
    union: dict[str, set[str]] = {}
    for member in ROBOT_SET.members:
        for kind, keys in allowed(role(member), scope).items():
            union.setdefault(kind, set()).update(keys)
    mine = {kind: set(keys) for kind, keys in allowed(role("robot"), scope).items()}
    assert mine == union
    assert (
        "nad/khepera/cmd/wheels" in mine["put"]
        and "nad/alive/khepera/vision/*" in mine["liveliness_token"]
    )
    assert not any("robot" in k for k in mine["liveliness_token"])  # its members' tokens, no own


def _killed_composed(folder, started):
    """A composed lockstep run with its nad-robot process killed at step 120 (tests/e2e/test_supervision.py)."""
    robot = f"supcmp{os.getpid()}"

    def kill(node, _port: int) -> None:
        step = [0]
        node.subscribe("org/behaviors", lambda m, _k: step.__setitem__(0, m.step))
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and step[0] < 120:
            node.poll(0.02)
        pids = service_pids(robot, "nad.services.composed")
        assert step[0] >= 120 and len(pids) == 1, (step, pids)
        assert not service_pids(robot, "nad.services.organization")  # nothing runs apart
        os.kill(pids[0], signal.SIGKILL)

    return supervised_run(folder, started, robot, ("--composed",), kill)


def queue_ahead(runs, items) -> None:
    """The killed composed run queued at the session's start (tests/conftest.py): it is judged by itself."""
    if any(
        item.name
        == "test_a_killed_composed_process_is_restarted_as_one_unit_and_the_goal_still_reached"
        for item in items
    ):
        runs.job(("composed", "killed"), _killed_composed)


@pytest.mark.timeout(400)
def test_a_killed_composed_process_is_restarted_as_one_unit_and_the_goal_still_reached(
    lockstep_run,
):
    run = lockstep_run.result(("composed", "killed"), _killed_composed)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    stdout, stderr = run.stdout, run.stderr
    assert (
        "robot killed by SIGKILL near step" in stderr
        and "restarted with the same command line" in stderr
    )
    assert "restarts\n  robot         killed by SIGKILL near step" in stdout
    assert "restarted organization given its goal again: deliver" in stderr
    assert (
        "held" in stderr and "gave up waiting" not in stderr
    )  # back under its members' new tokens
    assert "deliver: yes, green inside lightblue, released, arm up" in stdout
    assert (
        "--- restarted after killed by SIGKILL ---" in (run.out / "logs" / "robot.log").read_text()
    )


def test_a_restarted_composed_process_goes_on_with_its_organizations_goal_script():
    import argparse

    from nad.tools.launch.run_report import RunWatch
    from nad.tools.launch.run_robots import RobotRun
    from nad.tools.launch.run_session import _restart_args

    robot = RobotRun("khepera", "deliver", {}, RunWatch(dt=0.045), composed=True)
    assert (
        robot.proc("organization") == robot.proc("vision") == "robot" and robot.proc("sim") == "sim"
    )
    args = argparse.Namespace(goals="script.toml")
    extra = _restart_args("robot", args, [robot])
    assert extra == ("--organization-goals-skip", "0")
    parsed = parser().parse_args(["--lockstep", *extra])
    assert member_args(parsed, "organization").goals_skip == 0


def test_the_simulator_joins_the_robots_composed_process_and_its_refusal_is_nad_runs(tmp_path):
    o = Options(composed=True, composition="world", timing="lockstep")
    procs = {p.name: p for p in processes(o)}
    assert (
        "sim" not in procs and procs["world"].restarts == 0
    )  # the world and the clock: no restart
    assert (
        _arg(procs["world"], "--composition") == "world"
        and _arg(procs["world"], "--sim-scenario") == "task1a"
    )
    assert stop_order(list(procs.values()), o)[0] == ["world"]  # stopped first, as the clock
    nad = [sys.executable, "-m", "nad.tools.nad", "run", "--composed", "world", "--no-plots"]
    serial = subprocess.run(
        [*nad, "--via-serial", "--out", str(tmp_path / "serial")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert serial.returncode == 2 and "--via-serial needs the simulator's" in serial.stderr
    spread = subprocess.run(
        [*nad, "--scenario", "duo", "--world-processes", "2", "--rate", "2"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert spread.returncode == 2 and "--rate with --world-processes" in spread.stderr
    bad = subprocess.run(
        [*nad, "--goal", "frobnicate", "--out", str(tmp_path / "bad")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and "unknown goal 'frobnicate'" in bad.stderr, bad.stderr[-2000:]
    assert not (tmp_path / "bad").exists()  # the new run folder removed again


def test_a_composed_world_at_a_rate_runs_its_process_on_the_simulators_clock():
    o = Options(composed=True, composition="world", timing="sim-time", rate=2.0)
    world = {p.name: p for p in processes(o)}["world"]
    assert "--sim-time" in world.args and "--lockstep" not in world.args
    assert _arg(world, "--sim-rate") == "2.0" and "--sim-lockstep" not in world.args


@pytest.mark.parametrize("composition", ["robot", "world"])
def test_nad_run_s_low_latency_reaches_the_composed_process_for_its_warm_ups(composition):
    def args(**low) -> tuple[str, ...]:
        o = Options(composed=True, composition=composition, timing="sim-time", **low)
        return {p.name: p for p in processes(o)}[composition].args

    assert "--low-latency" in args(low_latency=True) and "--low-latency" not in args()
    given = args(low_latency=True)
    own, _members = parser(composition_named(composition)).parse_known_args(given)
    assert own.low_latency  # the composed process's own option, as its CLI parses it
    separate = Options(timing="sim-time", low_latency=True)  # no composed process to pass it to
    assert not any("--low-latency" in p.args for p in processes(separate))


@pytest.mark.e2e
@pytest.mark.timeout(200)
def test_nad_run_composes_the_world_in_real_time_and_reaches_task_1a(tmp_path):
    run = nad_run(
        tmp_path / "run",
        *("--composed", "world", "--rate", "3", *TASK_1A, "--timeout", "60", "--no-plots"),
        timeout_s=180,
    )
    r = run.proc
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    summary = json.loads((run.out / "summary.json").read_text())
    assert [robot["ok"] for robot in summary["robots"]] == [True], summary
    # paced by the simulator's clock at 3x: never faster (in lockstep it would take a tenth)
    assert summary["wall_s"] >= summary["sim_s"] / 3, summary
    assert {p.stem for p in (run.out / "logs").glob("*.log")} == {"router", "recorder", "world"}


def test_the_simulator_and_several_robots_are_one_process_each_robot_with_its_own_options():
    o = Options(
        composed=True,
        composition="world",
        timing="lockstep",
        scenario="duo",
        robots=TWO,
    )
    procs = {p.name: p for p in processes(o, {"sim", "record"})}
    assert set(procs) == {"router", "recorder", "world"}  # one process for the world and robots
    args = procs["world"].args
    first = args.index("--with-robot")
    # the simulator's options are the process's: before the first robot's group
    assert args.index("--sim-scenario") < first and args[first + 1] == "r1"
    waits = _arg(procs["world"], "--sim-wait-for").split(",")
    assert "recorder" in waits and not any("organization" in w for w in waits)  # its own
    shared, groups = robot_groups(list(args))
    assert [g[:2] for g in groups] == [["--robot", "r1"], ["--robot", "r2"]]
    parsed = [parser(WORLD_SET).parse_args([*shared, *g]) for g in groups]
    assert [member_args(a, "organization").goal for a in parsed] == ["deliver", "push"]
    assert [member_args(a, "sim").scenario for a in parsed] == ["duo", "duo"]
    assert service_of("world", o) == ("world", o.robot) and stop_order(list(procs.values()), o)[
        0
    ] == ["world"]


def test_a_robot_group_may_not_change_what_is_the_whole_processs(capsys):
    argv = ["--lockstep", "--composition", "world", "--sim-scenario", "duo"]
    with pytest.raises(SystemExit) as ended:
        composed_main([*argv, "--with-robot", "r1", "--with-robot", "r2", "--sim-tick", "0.05"])
    assert ended.value.code == 2 and "--sim-tick: given for robot r2" in capsys.readouterr().err
    with pytest.raises(SystemExit) as ended:
        composed_main([*argv, "--with-robot", "r1", "--with-robot", "r1"])
    assert ended.value.code == 2 and "each robot once" in capsys.readouterr().err


def test_the_world_composition_runs_in_real_time_on_the_simulators_clock(bus, procs, capsys):
    # neither lockstep nor real time named: refused, naming both
    with pytest.raises(SystemExit) as ended:
        composed_main(["--composition", "world", "--sim-scenario", "task1a"])
    err = capsys.readouterr().err
    assert ended.value.code == 2 and "--lockstep" in err and "--sim-time" in err
    frames: list[int] = []
    wheels: list[int] = []
    with Node("observer", alive=False, bus_log=False) as observer:
        observer.subscribe("camera/image", lambda m, _k: frames.append(m.header.stamp))
        observer.subscribe("cmd/wheels", lambda m, _k: wheels.append(m.header.stamp))
        world = procs.service(
            "composed",
            *("--composition", "world", "--sim-time", "--log-level", "warning"),
            *("--sim-scenario", "task1a", "--sim-rate", "2", "--sim-duration", "2"),
            *("--organization-goal", "deliver", "--organization-goal-param", "object=green"),
            *("--organization-goal-param", "ground=lightblue"),
        )
        deadline = time.monotonic() + 60
        while world.poll() is None and time.monotonic() < deadline:
            observer.poll(0.05)
        observer.poll(0.5)  # what is still on its way
    assert world.returncode == 0
    # a frame a tick (0.045 s) for 2 s of simulated time, each answered by a wheel command
    # stamped with it (vision -> motion in memory, then on the bus); the camera's key may drop
    # a frame under congestion on the way here (a newer one supersedes it), a loaded host's first
    assert len(frames) >= 20 and set(frames) <= set(wheels)
