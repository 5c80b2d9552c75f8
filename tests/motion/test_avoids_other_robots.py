"""A robot in the way is an obstacle like any other: the motion core, fed the simulated IR and
the vision core's detections of one robot's camera, drives around another robot standing
between it and its brick and reaches the brick without touching the other robot."""

from __future__ import annotations

import math

import pytest

from nad.bus_schemas import (
    UNSTAMPED,
    ActiveBehavior,
    Behaviors,
    Detections,
    GripperState,
    Proximity,
)
from nad.services.motion import MotionCore
from nad.services.vision.core import VisionCore
from nad.sim.scenario import parse_scenario
from nad.sim.world import Commands, World

DT = 0.045
BODY = 0.035
APPROACH = ("pursueTarget", "approachTarget", "avoidObstaclesTarget")


def _world() -> World:
    # r2's centre is 5 cm off r1's line to the brick: driving straight, r1 would touch it (two
    # radii are 7 cm); right on the line it would hide the brick from r1's camera
    return World(
        parse_scenario(
            {
                "arena": {"width": 1.2, "depth": 0.8},
                "robots": [
                    {
                        "name": "r1",
                        "x": 0.15,
                        "y": 0.4,
                        "arm": 1.0,
                    },  # arm down: the camera sees far
                    {"name": "r2", "x": 0.45, "y": 0.45, "theta": 1.0},
                ],
                "bricks": [{"name": "t", "color": "red", "x": 0.85, "y": 0.4}],
                "camera": {"tilt": 0.45},
            },
            "avoid.toml",
        )
    )


def _drive(world: World, ticks: int, labels: tuple[str, ...] = APPROACH):
    motion, vision = MotionCore(), VisionCore()
    active = Behaviors(
        header=UNSTAMPED,
        step=0,
        active=[ActiveBehavior(i, b, 1.0) for i, b in enumerate(labels)],
        target_color="red",
    )
    gap, path, out = math.inf, [], None
    for _ in range(ticks):
        image, model = world.camera("r1")
        seen = Detections(
            header=UNSTAMPED,
            image_stamp=0,
            detections=vision.process(image, model, "red"),
            target_color="red",
        )
        values, angles = world.proximity("r1")
        arm, opening, present = world.gripper("r1")
        out = motion.step(
            dt=DT,
            behaviors=active,
            detections=seen,
            proximity=Proximity(header=UNSTAMPED, values=values, angles=angles),
            odometry=world.odometry("r1"),
            gripper=GripperState(
                header=UNSTAMPED, arm=arm, opening=opening, object_present=present
            ),
        )
        world.step({"r1": Commands(*out.wheels)}, DT)
        a, b = world.robot_pose("r1"), world.robot_pose("r2")
        gap = min(gap, math.hypot(a.x - b.x, a.y - b.y) - 2 * BODY)
        path.append((a.x, a.y))
        if out.state.target_reached and out.state.speed < 1e-3:
            break
    return out, gap, path


@pytest.mark.e2e  # vision and motion drive the simulated robot to its brick: a whole run
def test_a_robot_drives_around_another_robot_in_its_way_to_the_brick():
    world = _world()
    out, gap, path = _drive(world, ticks=700)
    assert out.state.target_reached, "r1 never reached the brick"
    assert gap > 0.005, f"r1 came within {gap * 1000:.1f} mm of r2"
    beside = [y for x, y in path if abs(x - 0.45) < 0.01]
    assert beside and min(abs(y - 0.45) for y in beside) > 2 * BODY  # it went around r2
    assert world.contacts("r2") == 0


def test_without_avoidance_the_same_robot_is_hit():
    _, gap, _ = _drive(_world(), ticks=300, labels=APPROACH[:2])
    assert gap < 0.002  # the IR repellers are what kept it off
