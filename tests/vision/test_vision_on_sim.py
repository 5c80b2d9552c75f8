"""Vision on the simulator's rendered camera, checked against the simulator's ground truth.

Sweep of brick positions 8-60 cm ahead (the shipped scenarios' camera sees the floor from 7.4 cm
on) within the field of view: angle error <= 2 deg, distance error <= 10 % or 1 cm. Truth for the
distance: the floor distance from the robot's centre, along the brick's bearing, to its near face.
"""

from __future__ import annotations

import math

import pytest

from nad.services.vision.core import VisionCore
from tests.sim.sim_testkit import brick, make_world

CAMERA = {"tilt": 0.45}  # as in the shipped scenarios
ROBOT = {"x": 0.2, "y": 0.5, "theta": 0.0}
SIDE = 0.025


def _detect(world, color="green"):
    image, model = world.camera()
    dets = VisionCore().process(image, model, color, None)
    return {d.color: d for d in dets}


def _truth(bx: float, by: float) -> tuple[float, float]:
    dx, dy = bx - ROBOT["x"], by - ROBOT["y"]
    bearing = math.atan2(dy, dx)
    return bearing, (dx - SIDE / 2) / math.cos(bearing)


SWEEP = [(d, b) for d in (0.08, 0.12, 0.2, 0.3, 0.4, 0.5, 0.6) for b in (-20, -8, 0, 8, 20)]


@pytest.mark.parametrize(("dist", "bearing_deg"), SWEEP)
def test_angle_and_distance_match_the_truth(dist, bearing_deg):
    b = math.radians(bearing_deg)
    bx, by = ROBOT["x"] + dist * math.cos(b), ROBOT["y"] + dist * math.sin(b)
    world = make_world(robot=ROBOT, bricks=[brick("g", "green", bx, by, size=SIDE)], camera=CAMERA)
    det = _detect(world)["green"]
    assert det.visible and det.role == "target"
    angle, distance = _truth(bx, by)
    assert abs(math.degrees(det.angle - angle)) <= 2.0
    if det.at_bottom:  # the near face is below the view: the distance is only an upper bound
        assert dist <= 0.08 and det.distance >= distance
    else:
        assert abs(det.distance - distance) <= max(0.10 * distance, 0.01)


def test_an_absent_colour_is_not_detected():
    world = make_world(
        robot=ROBOT, bricks=[brick("g", "green", 0.5, 0.5, size=SIDE)], camera=CAMERA
    )
    dets = _detect(world)
    assert not dets["red"].visible and not dets["blue"].visible
    assert not dets["lightblue"].visible


def test_a_distractor_of_another_colour_does_not_change_the_target():
    alone = make_world(
        robot=ROBOT, bricks=[brick("g", "green", 0.5, 0.46, size=SIDE)], camera=CAMERA
    )
    crowded = make_world(
        robot=ROBOT,
        camera=CAMERA,
        bricks=[
            brick("g", "green", 0.5, 0.46, size=SIDE),
            brick("r", "red", 0.45, 0.56, size=SIDE),
        ],
    )
    a, c = _detect(alone)["green"], _detect(crowded)["green"]
    assert c.visible and _detect(crowded)["red"].visible
    assert (a.angle, a.distance, a.area, a.bottom_row) == (
        c.angle,
        c.distance,
        c.area,
        c.bottom_row,
    )
