"""The robots of a run and their goals, and the processes the launch description makes of them."""

from __future__ import annotations

import argparse

from nad.sim.scenario import load_scenario
from nad.tools.launch.run_robots import plan_robots
from nad.tools.launch.run_session import stop_order as _stop_order
from nad.tools.launch.system import Options, RobotGoal, processes, service_of
from tests.helpers.procs import nad


def _args(**kw) -> argparse.Namespace:
    base = {
        "robots": None,
        "goal": None,
        "network": None,
        "scenario": "duo",
        "robot": "khepera",
        "tick": 0.045,
    }
    return argparse.Namespace(**(base | kw))


def test_each_robot_of_a_scenario_starts_on_its_own_task_or_on_the_one_goal_given():
    duo = load_scenario("duo")
    runs = plan_robots(_args(), duo, None, {})
    assert [(r.name, r.goal, r.params, r.proc("vision")) for r in runs] == [
        ("r1", "deliver", {"object": "green", "ground": "lightblue"}, "vision-r1"),
        ("r2", "deliver", {"object": "blue", "ground": "lightyellow"}, "vision-r2"),
    ]
    pick = plan_robots(_args(goal="pick", robots="r2,r1"), duo, None, {"object": "red"})
    assert [(r.goal, r.params) for r in pick] == [
        ("pick", {"object": "red"})
    ] * 2  # pick takes no ground
    one = plan_robots(_args(scenario="task1a"), load_scenario("task1a"), None, {})
    assert [(r.name, r.process, r.proc("vision"), r.goal) for r in one] == [
        ("khepera", None, "vision", "deliver")
    ]
    options = Options(robots=(RobotGoal("r1"), RobotGoal("r2")), serial_link="/tmp/pty")
    stages = _stop_order(processes(options, {"sim", "record", "console"}), options)
    assert (
        stages[0] == ["sim"]
        and stages[1] == ["bridge"]
        and stages[-2:] == [["recorder"], ["router"]]
    )
    assert sorted(stages[2]) == sorted(
        [
            "motion-r1",
            "motion-r2",
            "vision-r1",
            "vision-r2",
            "organization-r1",
            "organization-r2",
            "console",
        ]
    )


def test_robots_that_are_not_the_scenarios_are_refused_by_name():
    duo = load_scenario("duo")
    assert "the scenario's robots are r1,r2" in plan_robots(_args(robots="r1"), duo, None, {})
    assert "has one robot ([robot])" in plan_robots(
        _args(robots="a,b", scenario="task1a"), load_scenario("task1a"), None, {}
    )
    assert "need --goal" in plan_robots(_args(), duo, [object()], {"object": "red"})
    r = nad("run", "--scenario", "duo", "--robots", "r1,r3")
    assert r.returncode == 2 and "--robots r1,r3: the scenario's robots are r1,r2" in r.stderr


def test_several_robots_get_an_organization_vision_and_motion_each_and_the_simulator_waits_for_all():
    o = Options(robots=(RobotGoal("r1", "deliver", {"object": "green"}), RobotGoal("r2")))
    plan = {p.name: p for p in processes(o, {"sim", "record"})}
    assert [n for n in plan if n.endswith("-r2")] == ["organization-r2", "vision-r2", "motion-r2"]
    assert (
        plan["organization-r1"].args[:2] == ("--robot", "r1")
        and "--goal" in plan["organization-r1"].args
    )
    assert "--goal" not in plan["organization-r2"].args and plan["motion-r2"].args[:2] == (
        "--robot",
        "r2",
    )
    waits = plan["sim"].args[plan["sim"].args.index("--wait-for") + 1].split(",")
    assert waits == [
        "recorder",
        "r1/organization",
        "r1/vision",
        "r1/motion",
        "r2/organization",
        "r2/vision",
        "r2/motion",
    ]
    assert service_of("vision-r2", o) == ("vision", "r2") and service_of("recorder", o) == (
        "recorder",
        "khepera",
    )
    assert [p.name for p in processes(Options(), {"sim"})] == [
        "router",
        "organization",
        "vision",
        "motion",
        "sim",
    ]


def test_a_goal_the_network_refuses_ends_the_run_with_its_reason_and_leaves_no_run_folder(tmp_path):
    out = tmp_path / "new-run"
    r = nad("run", "--scenario", "task1a", "--goal", "frobnicate", "--out", str(out))
    assert r.returncode == 2 and "unknown goal 'frobnicate'" in r.stderr
    assert not out.exists()  # the router it had started meanwhile is stopped, its log folder gone


def test_the_supervisor_and_the_recorder_hold_only_zenoh_not_the_simulators_libraries():
    """``nad run`` and the recorder read scenarios but never simulate: numpy, scipy, OpenCV and
    pymunk stay out of them (each would cost start-up and tens of MB per process)."""
    import subprocess
    import sys

    heavy = ("numpy", "scipy", "cv2", "pymunk")
    for modules in (
        "nad.tools.nad, nad.tools.launch.run_cli, nad.tools.launch.run_session",
        "nad.services.recorder.__main__",
    ):
        probe = (
            f"import sys, {modules}\n"
            "from nad.sim.scenario import load_scenario\n"
            "load_scenario('duo')\n"
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))"
        )
        done = subprocess.run(
            [sys.executable, "-c", probe], capture_output=True, text=True, timeout=60
        )
        assert done.returncode == 0, done.stderr[-2000:]
        assert done.stdout.strip() == "", f"{modules} imported {done.stdout.strip()}"
