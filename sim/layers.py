"""Collision categories and filters shared by the physics modules.

A robot's own shapes (body, palm, fingers) and the brick it grasps share that robot's group
(``ROBOT_GROUP`` for the first, one more for each further robot), so they never collide with
each other and its IR rays (cast with that group) skip them, but see every other robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import pymunk

WALL = 0b00001
OBSTACLE = 0b00010
ROBOT = 0b00100
BRICK = 0b01000
FINGERS = 0b10000
ROBOT_GROUP = 1

SCENERY = WALL | OBSTACLE
EVERYTHING = WALL | OBSTACLE | ROBOT | BRICK | FINGERS

WALL_FILTER = pymunk.ShapeFilter(categories=WALL, mask=EVERYTHING)
OBSTACLE_FILTER = pymunk.ShapeFilter(categories=OBSTACLE, mask=EVERYTHING)
ROBOT_FILTER = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=ROBOT, mask=EVERYTHING)
BRICK_FILTER = pymunk.ShapeFilter(categories=BRICK, mask=EVERYTHING)
# lowered gripper: palm and fingers touch bricks and scenery
FINGERS_DOWN = pymunk.ShapeFilter(
    group=ROBOT_GROUP, categories=FINGERS, mask=SCENERY | BRICK | ROBOT
)
# raised gripper: above everything on the floor
FINGERS_UP = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=FINGERS, mask=0)
# a grasped brick: part of the robot; on the floor it still pushes other bricks, raised it does not
HELD_LOW = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=BRICK, mask=SCENERY | BRICK | ROBOT)
HELD_HIGH = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=BRICK, mask=SCENERY)
# what an IR ray sees: everything except the robot itself
IR_QUERY = pymunk.ShapeFilter(group=ROBOT_GROUP, mask=SCENERY | BRICK | ROBOT)


@dataclass(frozen=True)
class RobotLayers:
    """The filters above for the robot of one collision group (another robot's shapes are
    bodies like any other to it). Group ROBOT_GROUP gives exactly the constants above."""

    body: pymunk.ShapeFilter
    fingers_down: pymunk.ShapeFilter
    fingers_up: pymunk.ShapeFilter
    held_low: pymunk.ShapeFilter
    held_high: pymunk.ShapeFilter
    ir_query: pymunk.ShapeFilter

    @classmethod
    def of_group(cls, group: int) -> RobotLayers:
        return cls(
            *(
                f._replace(group=group)
                for f in (ROBOT_FILTER, FINGERS_DOWN, FINGERS_UP, HELD_LOW, HELD_HIGH, IR_QUERY)
            )
        )


FIRST_ROBOT = RobotLayers.of_group(ROBOT_GROUP)
