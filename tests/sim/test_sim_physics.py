"""Drive, turn, encoders, odometry, walls and pushing."""

from __future__ import annotations

import math

import pytest

from nad.bus_schemas.robot import MAX_WHEEL_SPEED
from nad.sim.robot import BODY_RADIUS, METRES_PER_PULSE, WHEEL_BASE
from nad.sim.world import Commands
from tests.sim.sim_testkit import brick, make_world, robot_frame, run


@pytest.mark.parametrize("v, seconds", [(0.1, 3.0), (0.05, 4.0), (-0.08, 2.5)])
def test_straight_drive_covers_v_times_t(v, seconds):
    w = make_world(robot={"x": 0.5, "y": 0.5, "theta": math.pi / 2})
    run(w, Commands(v, v), seconds)
    p = w.robot_pose()
    travelled = p.y - 0.5
    assert travelled == pytest.approx(v * seconds, rel=0.02)
    assert p.x == pytest.approx(0.5, abs=1e-6)


def test_cruise_speed_is_exact_after_the_ramp():
    w = make_world(robot={"x": 0.1, "y": 0.5})
    run(w, Commands(0.5, 0.5), 0.2)
    x0, t0 = w.robot_pose().x, w.time
    run(w, Commands(0.5, 0.5), 1.0)
    assert (w.robot_pose().x - x0) / (w.time - t0) == pytest.approx(0.5, rel=0.005)


def test_acceleration_is_finite_and_speed_is_limited():
    w = make_world()
    w.step(Commands(1.0, 1.0), 0.01)
    assert 0.0 < w.odometry().v < 0.1  # 4 m/s^2 * 10 ms
    w = make_world(robot={"x": 0.05, "y": 0.5})
    run(w, Commands(3.0, 3.0), 0.5)
    assert w.odometry().v == pytest.approx(MAX_WHEEL_SPEED)  # 127 speed units of 8 mm/s


def test_opposite_speeds_turn_on_the_spot_at_the_wheel_base_rate():
    v = 0.05
    w = make_world()
    run(w, Commands(-v, v), 0.1)  # ramp up
    a0, t0 = w.robot.body.angle, w.time
    run(w, Commands(-v, v), 1.0)
    rate = (w.robot.body.angle - a0) / (w.time - t0)
    assert rate == pytest.approx(2 * v / WHEEL_BASE, rel=0.01)
    p = w.robot_pose()
    assert math.hypot(p.x - 0.5, p.y - 0.5) < 1e-6


def test_encoders_count_whole_pulses_of_0_08_mm():
    w = make_world(robot={"x": 0.2, "y": 0.5})
    run(w, Commands(0.1, 0.05), 1.5)
    odo, (left_pulses, right_pulses) = w.odometry(), w.encoder_pulses()
    assert isinstance(left_pulses, int) and isinstance(right_pulses, int)
    assert odo.left == pytest.approx(left_pulses * 0.08e-3, abs=1e-12)
    assert odo.right == pytest.approx(right_pulses * 0.08e-3, abs=1e-12)
    # the wheel ramps at 4 m/s^2 in 5 ms substeps, then cruises; its travel in pulses,
    # rounded down, is the count
    for speed, pulses in ((0.1, left_pulses), (0.05, right_pulses)):
        wheel, travel = 0.0, 0.0
        for _ in range(300):
            travel += wheel * 0.005
            wheel = min(speed, wheel + 4.0 * 0.005)
        assert pulses == math.floor(travel / METRES_PER_PULSE + 1e-6)


def test_odometry_follows_truth_when_nothing_slips():
    w = make_world(robot={"x": 0.3, "y": 0.3, "theta": 0.3})
    for left, right in ((0.1, 0.1), (0.12, 0.06), (0.05, 0.1), (-0.05, 0.05)):
        run(w, Commands(left, right), 1.0)
    odo, p = w.odometry(), w.robot_pose()
    c, s = math.cos(0.3), math.sin(0.3)
    x, y = 0.3 + c * odo.x - s * odo.y, 0.3 + s * odo.x + c * odo.y
    assert math.hypot(x - p.x, y - p.y) < 0.002
    assert math.remainder(odo.theta + 0.3 - p.theta, 2 * math.pi) == pytest.approx(0.0, abs=0.005)


def test_robot_stops_at_a_wall_and_its_wheels_slip():
    w = make_world(robot={"x": 0.8, "y": 0.5})
    run(w, Commands(0.2, 0.2), 3.0)
    x1 = w.robot_pose().x
    run(w, Commands(0.2, 0.2), 1.0)
    x2 = w.robot_pose().x
    assert x2 <= 1.0 - BODY_RADIUS + 0.001
    assert x2 >= 1.0 - BODY_RADIUS - 0.002
    assert abs(x2 - x1) < 0.001
    assert w.contacts() >= 1
    assert w.odometry().x > (x2 - 0.8) + 0.3  # the encoders kept counting while blocked


def test_robot_stops_at_an_obstacle():
    box = {"shape": "box", "x": 0.7, "y": 0.5, "length": 0.05, "width": 0.2}
    w = make_world(robot={"x": 0.4, "y": 0.5}, obstacles=[box])
    run(w, Commands(0.2, 0.2), 3.0)
    assert w.robot_pose().x == pytest.approx(0.675 - BODY_RADIUS, abs=0.002)


def test_a_brick_is_pushed_ahead_when_driven_into():
    w = make_world(robot={"x": 0.3, "y": 0.5}, bricks=[brick(x=0.45, y=0.5)])
    run(w, Commands(0.1, 0.1), 3.0)
    bx, by, _ = w.brick("b").pose
    assert bx > 0.55
    fx, fy = robot_frame(w, "b")
    assert fx == pytest.approx(BODY_RADIUS + 0.0125, abs=0.003)  # touching the body's front
    assert abs(fy) < 0.01


def test_a_brick_that_is_not_touched_stays_put():
    w = make_world(robot={"x": 0.3, "y": 0.3}, bricks=[brick(x=0.7, y=0.7, theta=0.4)])
    run(w, Commands(0.1, 0.12), 2.0)
    assert w.brick("b").pose == pytest.approx((0.7, 0.7, 0.4))


def test_floor_friction_stops_a_pushed_brick():
    w = make_world(robot={"x": 0.3, "y": 0.5}, bricks=[brick(x=0.36, y=0.5)])
    run(w, Commands(0.3, 0.3), 0.3)
    run(w, Commands(-0.3, -0.3), 0.3)
    b1 = w.brick("b").pose
    run(w, Commands(0.0, 0.0), 0.5)
    assert w.brick("b").pose[0] == pytest.approx(b1[0], abs=0.001)
    assert w.brick("b").body.velocity.length < 1e-3


def test_non_finite_wheel_commands_stop_the_wheels_instead_of_crashing():
    w = make_world()
    run(w, Commands(float("nan"), float("inf")), 0.5)
    p = w.robot_pose()
    assert (p.x, p.y) == pytest.approx((0.5, 0.5))


def test_step_rejects_a_bad_dt_and_bad_gripper_action():
    w = make_world()
    with pytest.raises(ValueError, match="dt"):
        w.step(Commands(), 0.0)
    with pytest.raises(ValueError, match="open, close, hold"):
        Commands(gripper="squeeze")


def test_time_advances_by_dt_exactly():
    w = make_world()
    for _ in range(1000):
        w.step(Commands(), 0.045)
    assert w.time_ns == 45_000_000_000
    assert w.time == pytest.approx(45.0)


def test_truth_names_the_patch_under_each_brick():
    patch = {"name": "home", "color": "lightblue", "rect": [0.6, 0.6, 0.85, 0.85]}
    w = make_world(bricks=[brick("in", x=0.7, y=0.8), brick("out", x=0.3, y=0.8)], patches=[patch])
    pose, bricks, grasped = w.truth()
    assert {b.name: b.patch for b in bricks} == {"in": "home", "out": None}
    assert (pose.x, pose.y, pose.theta, grasped) == (0.5, 0.5, 0.0, None)
