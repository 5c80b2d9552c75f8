"""The whole system (in-process lockstep wiring of the real nodes) on arenas nobody hand-placed.

Each case is a scenario file in tests/data/scenarios/ for a failure seen on random arenas: the
outcome is judged by the ground truth, and every run must end as reached or as a reported
failure, never by running into the timeout. (tests/evaluation/test_inprocess_equivalence.py
shows that the in-process wiring gives the same streams as ``nad run``.)
"""

from __future__ import annotations

from pathlib import Path

import pytest

from nad.bus_schemas import GoalRequest
from nad.tools.evaluation.inprocess import InProcessSystem
from nad.tools.evaluation.runner import run_one, scenario_params

SCENARIOS = Path(__file__).resolve().parents[1] / "data" / "scenarios"
TICK = 0.045
PAPERS = ["task1a", "task1b", "task2a", "task2b"]
NEAR_WALLS = ["push_from_corner", "push_along_wall", "push_along_patch_edge"]
# test -> the run_one calls it judges (scenario, goal), each computed ahead in a process of its
# own (an in-process run is deterministic: the same wherever it runs)
RUNS = {
    "test_push_with_a_sharp_turn_to_the_ground_keeps_or_reacquires_the_brick": [
        ("push_sharp_turn", "push")
    ],
    "test_a_target_hidden_behind_a_box_is_found_and_delivered": [("target_behind_box", "deliver")],
    "test_pick_with_the_brick_at_the_grasp_point_grasps_it_without_an_approach": [
        ("pick_at_gripper", "pick")
    ],
    "test_an_unreachable_target_ends_as_a_reported_failure_with_a_reason": [
        ("target_walled_in", "deliver")
    ],
    "test_the_papers_tasks_still_reach_their_goals": [
        (s, "push" if s == "task2a" else "deliver") for s in PAPERS
    ],
    "test_a_brick_pushed_near_walls_still_reaches_the_ground": [(n, "push") for n in NEAR_WALLS],
}


def _scenario(name: str) -> str:
    return name if name in PAPERS else str(SCENARIOS / f"{name}.toml")


def queue_ahead(runs, items) -> None:
    """Every selected test's runs queued at the session's start (tests/conftest.py)."""
    for item in items:
        for name, goal in RUNS.get(item.originalname, []):
            if not hasattr(item, "callspec") or name in item.callspec.params.values():
                runs.call(("run_one", name, goal), run_one, _scenario(name), goal)


@pytest.fixture
def result(lockstep_run):
    """``result(name, goal)``: ``run_one`` of that scenario, computed ahead (or now)."""

    def get(name: str, goal: str):
        key = ("run_one", name, goal)
        lockstep_run.call(key, run_one, _scenario(name), goal)
        return lockstep_run.result(key)

    return get


def test_push_with_a_sharp_turn_to_the_ground_keeps_or_reacquires_the_brick(result):
    result = result("push_sharp_turn", "push")
    assert result.outcome == "success", result.reason
    assert result.bricks["blue"][0] < 0.33  # in the yellow patch behind the start


def test_a_target_hidden_behind_a_box_is_found_and_delivered(result):
    scenario = SCENARIOS / "target_behind_box.toml"
    # At the start the camera does not see the target: the box is in the way.
    system = InProcessSystem(str(scenario), "deliver", scenario_params(scenario))
    seen = []
    system.subscribe(
        "vision/detections",
        lambda m, _k: seen.append(any(d.visible and d.role == "target" for d in m.detections)),
    )
    for _ in range(60):
        system.step()
    assert seen and not any(seen[:10])
    result = result("target_behind_box", "deliver")
    assert result.outcome == "success", result.reason


def test_pick_with_the_brick_at_the_grasp_point_grasps_it_without_an_approach(result):
    result = result("pick_at_gripper", "pick")
    assert result.outcome == "success", result.reason
    assert result.time_to_goal is not None and result.time_to_goal < 10.0
    # The robot hardly moved: the brick was taken where it stood.
    (x0, y0), (x1, y1) = result.trajectory[0], result.trajectory[-1]
    assert abs(x1 - x0) + abs(y1 - y0) < 0.03


def test_an_unreachable_target_ends_as_a_reported_failure_with_a_reason(result):
    result = result("target_walled_in", "deliver")
    assert result.outcome == "failed"
    assert "made no progress" in result.reason and "regeneration" in result.reason
    assert result.sim_time < 180.0  # ended by the organization, not by the timeout


def test_wheels_are_exactly_zero_within_a_second_of_a_cancel():
    system = InProcessSystem("task1a", "deliver", {"object": "green", "ground": "lightblue"})
    wheels = []
    system.subscribe("cmd/wheels", lambda m, _k: wheels.append((m.left, m.right)))
    for _ in range(150):  # approaching the green brick
        system.step()
    assert any(abs(left) > 0.01 for left, _ in wheels[-20:])
    assert system.request(GoalRequest(action="cancel")).accepted
    wheels.clear()
    for _ in range(round(1.0 / TICK)):
        system.step()
    assert wheels[-1] == (0.0, 0.0)
    for _ in range(20):
        system.step()
    assert all(w == (0.0, 0.0) for w in wheels[-20:])


def test_a_brick_lost_while_pushing_withdraws_its_successes_and_the_sequence_regenerates():
    """The brick vanishes from between the fingers during the ground search: the successes
    that needed it are withdrawn, the target is searched and approached again, and the goal is
    reached with the brick really in the patch (not claimed without it)."""
    system = InProcessSystem("task2a", "push", {"object": "blue", "ground": "lightyellow"})
    active: list[set[str]] = []
    status = []
    system.subscribe("org/behaviors", lambda m, _k: active.append({a.label for a in m.active}))
    system.subscribe("org/goal/status", lambda m, _k: status.append(m.state))
    for _ in range(400):
        system.step()
        if active and {"searchGround", "exploreGround"} & active[-1]:
            break
    assert "searchGround" in active[-1] or "exploreGround" in active[-1]
    blue = next(b for b in system.world.bricks if b.name == "blue")
    x, y = blue.body.position
    blue.body.position = (x - 0.12, y + 0.12)  # knocked out of the gripper, still in the arena
    lost_at = len(active)
    for _ in range(2500):
        system.step()
        if status and status[-1] in ("reached", "failed"):
            break
    after = active[lost_at:]
    assert any("searchTarget" in a or "approachTarget" in a for a in after)  # regenerated
    assert status[-1] == "reached" and "regenerated" not in status  # by the loss, not by patience
    truth_patch = next(b.patch for b in system.world.truth()[1] if b.name == "blue")
    assert truth_patch == "lightyellow"


@pytest.mark.parametrize("scenario", PAPERS)
def test_the_papers_tasks_still_reach_their_goals(scenario, result):
    result = result(scenario, "push" if scenario == "task2a" else "deliver")
    assert result.outcome == "success", result.reason


@pytest.mark.parametrize("name", NEAR_WALLS)
def test_a_brick_pushed_near_walls_still_reaches_the_ground(name, result):
    # push_from_corner: the search turns the brick away from the walls, not into them;
    # push_along_wall: a spot passed to the side is replaced by the ground strip ahead;
    # push_along_patch_edge: the strip half off the patch steers the robot back in.
    result = result(name, "push")
    assert result.outcome == "success", result.reason
    assert result.sim_time < 60.0
