"""Approaching a target against a wall, in a corner or beside a post (services/motion/approach.py),
closed loop in the kinematic world: a wall is the rim of a circle 10 m in radius."""

from __future__ import annotations

import math

import pytest

from nad.services.motion import MotionConfig, MotionCore
from nad.services.motion.approach import WallApproach
from nad.services.motion.obstacles import Obstacle
from nad.services.motion.tracking import Pose
from tests.motion.kinematic_world import DT, Circle, World, behaviors, gripper
from tests.motion.test_closed_loop import APPROACH, _run

pytestmark = pytest.mark.unit

R = 10.0  # m: a wall's circle
WALL_Y = 0.2  # the wall along y = 0.2, the robot below it
GAP = 0.002  # between the brick and what it lies against
HALF = 0.0125


def _reach(world: World, on: bool) -> tuple[bool, World]:
    core = MotionCore(MotionConfig(approach_walls=on))
    _, outputs, _ = _run(world, APPROACH, 600, core=core, until=lambda o: o.state.target_reached)
    return outputs[-1].state.target_reached, world


@pytest.mark.parametrize(
    "start", [(-0.15, 0.141, 0.0), (-0.15, 0.10, 0.3), (-0.15, 0.15, 0.0), (-0.15, 0.0, 0.8)]
)
def test_a_brick_against_a_wall_is_reached_coming_along_the_wall(start):
    # Coming along the wall, the side sensors on it: before, the wall's repellers held the
    # heading off the brick beside the robot at the grasp distance, and it stood there.
    def world() -> World:
        x, y, theta = start
        wall = Circle(0.0, WALL_Y + R, R)
        brick = (0.1, WALL_Y - HALF - GAP)
        return World(x=x, y=y, theta=theta, obstacles=[wall], brick=brick)

    before, _ = _reach(world(), on=False)
    assert not before
    reached, w = _reach(world(), on=True)
    assert reached
    rel = w.brick_relative()
    assert abs(rel[1]) <= 0.015 and 0.05 <= rel[0] <= 0.075  # between the fingers
    assert w.min_clearance > 0.01  # the body never touched the wall


@pytest.mark.parametrize("side", [0.5, -1.0])
def test_a_brick_beside_a_post_is_reached(side):
    def world() -> World:
        post = Circle(0.2, 0.0, 0.03)
        d = post.r + HALF + GAP
        brick = (post.x + d * math.cos(side), post.y + d * math.sin(side))
        return World(x=-0.15, obstacles=[post], brick=brick, half_fov=math.radians(40))

    before, _ = _reach(world(), on=False)
    assert not before
    reached, w = _reach(world(), on=True)
    assert reached and w.min_clearance > 0.005


def test_a_brick_in_a_corner_is_reached_along_the_bisector():
    walls = [Circle(0.0, WALL_Y + R, R), Circle(WALL_Y + R, 0.0, R)]
    brick = (WALL_Y - HALF - GAP, WALL_Y - HALF - GAP)
    w = World(x=0.0, y=0.15, obstacles=walls, brick=brick)
    reached, w = _reach(w, on=True)
    assert reached
    assert abs(w.brick_relative()[1]) <= 0.006  # centred: came in along the diagonal
    assert math.degrees(w.theta) == pytest.approx(45, abs=15)


def test_the_normal_of_a_wall_is_found_from_its_hits():
    c = MotionConfig()
    walls = WallApproach(c)
    walls.active = True
    pose = Pose(0.0, 0.0, 0.0)
    target = (0.09, 0.05)  # ahead left; the wall y = 0.07 runs along x
    # hits on the wall from the left sensor (90 deg) as the robot passed it, not the target
    for i, x in enumerate((0.0, 0.01, 0.02, 0.03, 0.04)):
        ob = Obstacle(0, math.pi / 2, 0.07 - c.robot_radius)
        walls.feel(Pose(x, 0.0, 0.0), [ob], (target[0] - x, target[1]), float(i))
    n = walls.normal(pose, target)
    assert n is not None
    assert n[0] == pytest.approx(0.0, abs=0.05) and n[1] == pytest.approx(-1.0, abs=0.01)
    assert walls.normal(pose, (0.5, 0.5)) is None  # far from every hit: nothing known
    free = WallApproach(c)  # a brick 8 cm from the wall, as the generator keeps them
    free.active = True
    for i, x in enumerate((0.0, 0.01, 0.02, 0.03, 0.04)):
        ob = Obstacle(0, math.pi / 2, 0.13 - c.robot_radius)
        free.feel(Pose(x, 0.0, 0.0), [ob], (target[0] - x, target[1]), float(i))
    assert free.normal(pose, target) is None  # the fingers fit round it: no line-up


def test_hits_in_the_targets_own_direction_are_relaxed_not_those_nearer():
    c = MotionConfig(approach_relax_target=True)
    walls = WallApproach(c)
    walls.active = True
    target = (0.10, 0.0)
    beyond = Obstacle(2, 0.17, 0.06)  # a dark brick read farther than it is
    nearer = Obstacle(3, -0.17, 0.01)  # something between the robot and the target
    side = Obstacle(0, math.pi / 2, 0.02)
    out = {ob.sensor: ob.weight for ob in walls.relaxed([beyond, nearer, side], target)}
    assert out[2] < 0.2 and out[3] == 1.0 and out[0] > 0.99
    far = walls.relaxed([beyond], (0.5, 0.0))  # not near the target: all as they were
    assert far[0].weight == 1.0


def test_a_stuck_approach_is_told_after_its_window():
    c = MotionConfig()
    walls = WallApproach(c)
    told = [walls.stuck((0.06, 0.03), False, k * DT) for k in range(int(4.0 / DT))]
    first = told.index(True)
    assert first * DT == pytest.approx(c.approach_stuck_window, abs=2 * DT)
    assert not any(walls.stuck((0.06, 0.03), True, k * DT) for k in range(200))  # reached


def test_the_wheels_are_held_still_while_the_arm_lowers_with_nothing_driving():
    def last_wheels(config: MotionConfig) -> tuple[float, float]:
        world = World(brick=(0.4, 0.0))
        core, _, _ = _run(world, APPROACH, 20, core=MotionCore(config))  # driving at it
        assert core.speed > 0.05
        # the approach ends and the arm lowers a held brick (dropTarget): nothing drives
        held = gripper(arm=0.5, opening=0.5, present=True)
        return core.step(dt=DT, behaviors=behaviors("dropTarget"), gripper=held).wheels

    assert last_wheels(MotionConfig()) == (0.0, 0.0)
    assert min(last_wheels(MotionConfig(hold_still=False))) > 0.01  # speed_tau's tail
