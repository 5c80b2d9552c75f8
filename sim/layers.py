"""Collision categories and filters shared by the physics modules.

The robot's own shapes (body, palm, fingers) and a grasped brick share ``ROBOT_GROUP``, so they
never collide with each other and the IR rays (cast with that group) skip them.
"""

from __future__ import annotations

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
FINGERS_DOWN = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=FINGERS, mask=SCENERY | BRICK)
# raised gripper: above everything on the floor
FINGERS_UP = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=FINGERS, mask=0)
# a grasped brick: part of the robot; on the floor it still pushes other bricks, raised it does not
HELD_LOW = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=BRICK, mask=SCENERY | BRICK)
HELD_HIGH = pymunk.ShapeFilter(group=ROBOT_GROUP, categories=BRICK, mask=SCENERY)
# what an IR ray sees: everything except the robot itself
IR_QUERY = pymunk.ShapeFilter(group=ROBOT_GROUP, mask=SCENERY | BRICK | ROBOT)
