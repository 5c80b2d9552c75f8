"""Ground-truth rules, one per goal: what counts as reached, from SimTruth alone."""

from __future__ import annotations

import pytest

from nad.bus_schemas import BrickTruth, Header, Pose2D, SimTruth
from nad.services.organization.core import OrganizationCore
from nad.tools.evaluation.judge import RULES, Evidence, judge

PATCHES = {
    "lightblue": ("lightblue", [(0.6, 0.6), (0.9, 0.6), (0.9, 0.9), (0.6, 0.9)]),
    "lightyellow": ("lightyellow", [(0.6, 0.1), (0.9, 0.1), (0.9, 0.35), (0.6, 0.35)]),
}
DELIVER = {"object": "green", "ground": "lightblue"}


def truth(green=(0.2, 0.2), patch=None, grasped=False, arm=0.0, opening=1.0, robot=(0.1, 0.2, 0.0)):
    bricks = [
        BrickTruth(
            name="green",
            color="green",
            pose=Pose2D(x=green[0], y=green[1], theta=0.0),
            grasped=grasped,
            patch=patch,
        ),
        BrickTruth(
            name="red", color="red", pose=Pose2D(x=0.75, y=0.75, theta=0.0), patch="lightblue"
        ),
    ]
    return SimTruth(
        header=Header(stamp=0, seq=0, source="sim"),
        tick=0,
        robot=Pose2D(x=robot[0], y=robot[1], theta=robot[2]),
        bricks=bricks,
        arm=arm,
        opening=opening,
        grasped="green" if grasped else None,
    )


def verdict(goal, t, params=DELIVER, **kw):
    return judge(goal, Evidence(t, params, PATCHES, **kw))


def test_deliver_needs_the_target_released_inside_the_ground_with_the_arm_up():
    assert verdict("deliver", truth((0.7, 0.7), "lightblue")).ok
    assert not verdict("deliver", truth((0.7, 0.7), "lightblue", arm=0.5)).ok  # arm not up
    assert not verdict("deliver", truth((0.7, 0.7), "lightblue", grasped=True)).ok  # still held
    assert not verdict("deliver", truth((0.55, 0.7), None)).ok  # 5 cm outside the edge
    # Another brick (red) inside the ground does not count for a green goal.
    assert "no green brick inside lightblue" in verdict("deliver", truth()).reason


def test_push_needs_the_target_inside_the_ground_only():
    assert verdict("push", truth((0.7, 0.7), "lightblue", arm=1.0)).ok
    assert not verdict("push", truth((0.7, 0.7), "lightyellow", arm=1.0)).ok  # wrong ground


def test_grasp_needs_the_target_held_and_lifted():
    assert verdict("pick", truth(grasped=True, arm=0.0, opening=0.5), {"object": "green"}).ok
    assert not verdict("pick", truth(grasped=True, arm=1.0), {"object": "green"}).ok
    assert not verdict("grasp", truth(), {"object": "green"}).ok


def test_approach_and_find_use_the_robot_frame():
    at_grasp = truth(green=(0.16, 0.2))  # 0.06 m ahead of the robot at (0.1, 0.2) heading 0
    assert verdict("approach_target", at_grasp, {"object": "green"}).ok
    assert not verdict("approach_target", truth(green=(0.3, 0.2)), {"object": "green"}).ok
    assert verdict("find_target", truth(green=(0.4, 0.25)), {"object": "green"}).ok
    behind = truth(green=(0.4, 0.25), robot=(0.1, 0.2, 3.14))
    assert not verdict("find_target", behind, {"object": "green"}).ok
    assert verdict("find_ground", truth(robot=(0.4, 0.7, 0.0)), DELIVER).ok
    assert not verdict("find_ground", truth(robot=(0.4, 0.7, 3.14)), DELIVER).ok


def test_arm_gripper_and_determine_goals():
    assert (
        verdict("raise_arm", truth(arm=0.05), {}).ok
        and not verdict("raise_arm", truth(arm=0.5), {}).ok
    )
    assert verdict("lower_arm", truth(arm=0.95), {}).ok
    assert verdict("open_gripper", truth(opening=0.95), DELIVER).ok
    assert verdict("close_gripper", truth(opening=0.05), {"object": "green"}).ok
    assert verdict("close_gripper", truth(opening=0.5, grasped=True), {"object": "green"}).ok
    assert verdict("determine_target", truth(), {"object": "green"}, target_color="green").ok
    assert not verdict("determine_target", truth(), {"object": "green"}, target_color="red").ok


def test_every_goal_of_the_khepera_network_has_a_rule_and_unknown_goals_are_never_reached():
    assert set(OrganizationCore.from_file().goal_names()) <= set(RULES)
    v = verdict("fly", truth())
    assert not v.ok and "no ground-truth rule" in v.reason


@pytest.mark.parametrize("obj", ["any", "green"])
def test_any_object_accepts_whichever_brick_is_inside(obj):
    t = truth((0.7, 0.7), "lightblue")
    assert verdict("push", t, {"object": obj, "ground": "lightblue"}).ok
