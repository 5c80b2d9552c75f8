"""The end-of-run lines of `nad run`: where each brick ended, as the ground truth says."""

from __future__ import annotations

from nad.bus_schemas import Header, SimTruth
from nad.sim.world import World
from nad.tools.launch.run_goals import GoalRecord
from nad.tools.launch.run_report import RunWatch, outcome


def test_a_grasped_brick_is_said_to_be_in_the_gripper_only():
    world = World.from_scenario("task1b")  # starts with the red brick in the gripper
    robot, bricks, grasped = world.truth()
    arm, opening, _ = world.gripper()
    truth = SimTruth(
        header=Header(stamp=0, seq=0, source="sim"),
        tick=0,
        robot=robot,
        bricks=list(bricks),
        arm=arm,
        opening=opening,
        grasped=grasped,
    )
    watch = RunWatch(truth=truth)
    goal = GoalRecord("deliver", {"object": "green", "ground": "lightblue"}, set_step=0)
    result = outcome(watch, goal, "task1b")
    lines = result.lines()
    assert {b["name"]: b["where"] for b in result.bricks}["red"] == "in the gripper"
    assert not result.ok  # the organization never said it reached the goal
    (red,) = [line for line in lines if line.startswith("  red ")]
    assert red.endswith(", in the gripper") and "floor" not in red
    (green,) = [line for line in lines if line.startswith("  green ")]
    assert green.endswith(", on the floor")
