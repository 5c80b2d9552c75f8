"""``nad run --composed world --world-processes N``: the robots of a composed world spread over
N processes (the simulator's and N-1 nad-robot), planned from the launch description, refused
where it means nothing, and the same run message for message over a secure bus."""

from __future__ import annotations

from pathlib import Path

import pytest

from nad.services.composed.__main__ import robot_groups
from nad.tools.launch.run_plan import UsageError, make_plan
from nad.tools.launch.run_session import stop_order
from nad.tools.launch.system import Options, RobotGoal, processes, service_of, world_shares
from nad.tools.nad import build_parser
from tests.helpers.runs import nad_run
from tests.helpers.secure_bus import make_secure_dir
from tests.replay.test_composed import _equals_the_in_process_system

THREE = tuple(RobotGoal(f"r{i}", "deliver") for i in (1, 2, 3))


def _arg(args: tuple[str, ...], flag: str) -> str:
    return args[args.index(flag) + 1]


@pytest.mark.unit
def test_the_robots_are_dealt_over_the_processes_the_first_with_the_simulator():
    o = Options(
        composed=True, composition="world", timing="lockstep", robots=THREE, world_processes=2
    )
    assert [(n, [r.name for r in rs]) for n, rs in world_shares(o)] == [
        ("world", ["r1", "r3"]),
        ("world-2", ["r2"]),
    ]
    procs = {p.name: p for p in processes(o, {"sim", "record"})}
    assert set(procs) == {"router", "recorder", "world", "world-2"}
    world, other = procs["world"].args, procs["world-2"].args
    assert _arg(world, "--composition") == "world" and _arg(other, "--composition") == "robot"
    assert "--sim-scenario" not in other  # the simulator runs once, in the world's process
    assert [g[1] for g in robot_groups(list(world))[1]] == ["r1", "r3"]
    assert [g[1] for g in robot_groups(list(other))[1]] == ["r2"]
    # the clock waits for the other process's members, by robot, and not for its own
    waits = _arg(world, "--sim-wait-for").split(",")
    assert {"r2/organization", "r2/vision", "r2/motion"} <= set(waits)
    assert not any(w.startswith(("r1/", "r3/")) for w in waits)
    # one world: its user, its stop stage (first, as the clock) and no restart for any share
    assert service_of("world-2", o) == ("world", o.robot)
    assert set(stop_order(list(procs.values()), o)[0]) == {"world", "world-2"}
    assert procs["world-2"].restarts == procs["world"].restarts == 0


@pytest.mark.unit
def test_a_share_of_the_world_logs_in_as_the_world_with_its_option_before_the_robots():
    o = Options(
        composed=True,
        composition="world",
        timing="lockstep",
        robots=THREE,
        world_processes=3,
        zenoh_configs={"world": "world.json5"},
    )
    for p in processes(o, {"sim", "record"}):
        if p.name.startswith("world"):
            shared, _groups = robot_groups(list(p.args))
            assert _arg(tuple(shared), "--zenoh-config") == "world.json5", p.name


@pytest.mark.unit
@pytest.mark.parametrize(
    ("argv", "why"),
    [
        (["--world-processes", "2"], "needs --composed world"),
        (["--composed", "--world-processes", "2", "--scenario", "duo"], "needs --composed world"),
        (["--composed", "world", "--world-processes", "2"], "a scenario of several robots"),
        (["--composed", "world", "--world-processes", "3", "--scenario", "duo"], "2 robots"),
        (["--composed", "world", "--world-processes", "0", "--scenario", "duo"], "1 or more"),
    ],
)
def test_world_processes_where_they_mean_nothing_are_a_usage_error(tmp_path, argv, why):
    args = build_parser("run").parse_args(["run", *argv, "--out", str(tmp_path / "run")])
    with pytest.raises(UsageError, match=why):
        make_plan(args)
    assert not (tmp_path / "run").exists()  # refused before anything is made


@pytest.mark.e2e
@pytest.mark.timeout(240)
def test_two_robots_in_two_world_processes_over_a_secure_bus_equal_the_in_process_system(
    tmp_path: Path,
):
    """Each robot's user exists only per robot (r1-motion, ...): the run needs no plain per-robot
    file, and the second process logs in as the world's user; the results are the in-process
    system's, robot by robot."""
    secure = make_secure_dir(tmp_path / "secure", 7447, robots=("r1", "r2"))
    run = nad_run(
        tmp_path / "run",
        "--secure",
        str(secure),
        "--composed",
        "world",
        "--world-processes",
        "2",
        "--scenario",
        "duo",
        "--timeout",
        "60",
        "--no-plots",
        timeout_s=200,
    )
    r = run.proc
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert r.stdout.count("goal deliver reached") == 2, r.stdout[-2000:]
    assert {p.stem for p in (run.out / "logs").glob("*.log")} == {
        "router",
        "recorder",
        "world",
        "world-2",
    }
    _equals_the_in_process_system(run.out / "run.mcap")
