"""Arm and finger motion, object presence, grasp / carry / release, pushing with the arm down."""

from __future__ import annotations

import math

import pytest

from nad.sim.world import Commands
from tests.sim.sim_testkit import brick, make_world, robot_frame, run

STOP = Commands(0.0, 0.0)


def test_arm_moves_at_finite_speed_about_one_second_per_stroke():
    w = make_world(robot={"arm": 0.0})
    run(w, Commands(arm=1.0), 0.5)
    arm = w.gripper()[0]
    assert 0.4 < arm < 0.6
    run(w, STOP, 0.55)  # the arm command is sticky
    assert w.gripper()[0] == pytest.approx(1.0)
    run(w, Commands(arm=0.3), 2.0)
    assert w.gripper()[0] == pytest.approx(0.3)


def test_fingers_close_and_open_in_about_half_a_second():
    w = make_world(robot={"arm": 0.0, "opening": 1.0})
    run(w, Commands(gripper="close"), 0.25)
    assert 0.4 < w.gripper()[1] < 0.6
    run(w, Commands(gripper="hold"), 0.3)  # 'hold' keeps closing
    assert w.gripper()[1] == 0.0
    run(w, Commands(gripper="open"), 0.6)
    assert w.gripper()[1] == 1.0


def test_object_present_only_with_the_arm_down_and_a_brick_in_the_zone():
    w = make_world(robot={"arm": 0.0}, bricks=[brick(x=0.56, y=0.505)])
    assert w.gripper()[2] is False  # arm up: the optical barrier is above the brick
    run(w, Commands(arm=1.0), 1.1)
    assert w.gripper()[2] is True
    w2 = make_world(robot={"arm": 1.0}, bricks=[brick(x=0.62, y=0.5)])  # 0.12 m ahead
    assert w2.gripper()[2] is False


def test_closing_on_nothing_grasps_nothing():
    w = make_world(robot={"arm": 1.0, "opening": 1.0}, bricks=[brick(x=0.62, y=0.5)])
    run(w, Commands(gripper="close"), 1.0)
    arm, opening, present = w.gripper()
    assert (opening, present) == (0.0, False)
    assert w.truth()[2] is None


def _grasped_world():
    w = make_world(
        robot={"x": 0.3, "y": 0.5, "arm": 1.0, "opening": 1.0},
        bricks=[brick("g", "green", x=0.40, y=0.505), brick("r", "red", x=0.5, y=0.2)],
    )
    run(w, Commands(0.05, 0.05), 0.8)  # the palm pushes the brick to the grasp point
    run(w, Commands(0.0, 0.0, gripper="close"), 0.8)
    return w


def test_grasp_stops_the_fingers_at_the_brick_width():
    w = _grasped_world()
    arm, opening, present = w.gripper()
    assert 0.1 < opening < 0.9
    assert present is True
    assert w.truth()[2] == "g"
    assert [b.grasped for b in w.truth()[1]] == [True, False]
    x, y = robot_frame(w, "g")
    assert x == pytest.approx(0.060, abs=0.004)
    assert abs(y) < 0.01


def test_a_grasped_brick_is_carried_and_released_where_it_is():
    w = _grasped_world()
    run(w, Commands(arm=0.0), 1.1)
    assert w.gripper()[0] == 0.0
    held_at = robot_frame(w, "g")
    # turn and drive: the brick keeps its place between the fingers
    run(w, Commands(0.08, 0.02), 2.0)
    run(w, Commands(0.06, 0.06), 1.0)
    assert robot_frame(w, "g") == pytest.approx(held_at, abs=0.002)
    assert w.truth()[2] == "g"
    run(w, Commands(arm=1.0), 1.1)
    run(w, Commands(gripper="open"), 0.6)
    assert w.truth()[2] is None
    put_down = w.brick("g").pose
    run(w, Commands(-0.05, -0.05), 1.0)
    assert w.brick("g").pose == pytest.approx(put_down, abs=1e-6)
    assert w.gripper()[2] is False


def test_a_raised_brick_passes_over_floor_bricks():
    w = make_world(
        robot={"x": 0.3, "y": 0.5, "arm": 0.0, "holding": "g"},
        bricks=[brick("g", "green", x=0.3, y=0.5), brick("r", "red", x=0.45, y=0.5)],
    )
    run(w, Commands(0.05, 0.05), 1.0)  # the carried brick's centre passes over the red one
    assert w.brick("r").pose == pytest.approx((0.45, 0.5, 0.0), abs=1e-9)
    assert w.truth()[2] == "g"


def test_scenario_can_start_with_a_brick_in_the_gripper():
    w = make_world(robot={"arm": 0.0, "holding": "g"}, bricks=[brick("g", "red", x=0.2, y=0.2)])
    assert robot_frame(w, "g") == pytest.approx((0.060, 0.0), abs=1e-9)
    arm, opening, present = w.gripper()
    assert (arm, present) == (0.0, True) and 0.1 < opening < 0.9


def test_arm_down_pushes_the_brick_between_the_fingers():
    w = make_world(robot={"x": 0.3, "y": 0.5, "arm": 1.0}, bricks=[brick(x=0.40, y=0.505)])
    run(w, Commands(0.08, 0.08), 1.0)
    run(w, Commands(0.08, 0.06), 2.0)  # a gentle right turn while pushing
    x, y = robot_frame(w, "b")
    assert x == pytest.approx(0.060, abs=0.004)
    assert abs(y) <= 0.018
    assert w.gripper()[2] is True
    assert math.hypot(w.brick("b").pose[0] - 0.40, w.brick("b").pose[1] - 0.505) > 0.15


def test_arm_up_brick_bumps_the_body_not_the_fingers():
    w = make_world(robot={"x": 0.3, "y": 0.5, "arm": 0.0}, bricks=[brick(x=0.40, y=0.5)])
    run(w, Commands(0.08, 0.08), 1.5)
    x, _ = robot_frame(w, "b")
    assert x == pytest.approx(0.035 + 0.0125, abs=0.003)


def test_fingers_stay_where_the_scenario_put_them_until_commanded():
    w = make_world(robot={"opening": 0.3})
    run(w, STOP, 1.0)
    assert w.gripper()[1] == pytest.approx(0.3)
    run(w, Commands(gripper="open"), 0.1)
    assert w.gripper()[1] == pytest.approx(0.5)
