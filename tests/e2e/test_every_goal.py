"""Every goal of the Khepera network reaches its intention in the whole system (task 1A's arena)."""

from __future__ import annotations

import pytest

GOALS = [
    ["grasp", "--object", "green"],
    ["pick", "--object", "green"],
    ["put", "--object", "green", "--ground", "lightblue"],
    ["deposit", "--object", "green", "--ground", "lightblue"],
    ["find_target", "--object", "green"],
    ["approach_target", "--object", "green"],
    ["find_ground", "--object", "green", "--ground", "lightblue"],
    ["approach_ground", "--object", "green", "--ground", "lightblue"],
    ["raise_arm"],
    ["lower_arm"],
    ["determine_target", "--object", "red"],
    ["determine_ground", "--ground", "lightgreen"],
    ["open_gripper", "--object", "green", "--ground", "lightblue"],
    ["close_gripper", "--object", "green"],
]


def _args(goal: list[str]) -> tuple[str, ...]:
    return ("--scenario", "task1a", "--goal", *goal, "--no-plots", "--timeout", "90")


def queue_ahead(runs, items) -> None:
    """The lockstep run of every goal selected, queued at the session's start in the tests'
    order (tests/conftest.py, tests/helpers/runs.py): each test waits for its own."""
    for item in items:
        if hasattr(item, "callspec"):
            runs.ahead(*_args(item.callspec.params["goal"]))


@pytest.mark.timeout(300)
@pytest.mark.parametrize("goal", GOALS, ids=[g[0] for g in GOALS])
def test_goal_is_reached(goal, lockstep_run):
    r = lockstep_run(*_args(goal)).proc
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-1000:]
    assert f"goal {goal[0]} reached" in r.stdout
