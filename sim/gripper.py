"""The gripper turret: an arm that lowers a palm with two parallel fingers in front of the robot.

arm 0.0 = raised, 1.0 = lowered (full stroke in ARM_STROKE s); opening 0.0 = closed,
1.0 = fully open (FINGER_STROKE s). With the arm down (> 0.9) the palm and fingers are physical,
so a brick between them is pushed along; closing on a brick whose centre is in the grasp zone
grasps it (pivot + gear joint to the robot) and the fingers stop at its width. A grasped brick
belongs to the robot's collision group; raised, it no longer touches floor bricks either.
Opening releases it where it is.
"""

from __future__ import annotations

import math

import pymunk
from pymunk._chipmunk import lib

from nad.bus_schemas.robot import GRASP_X
from nad.sim import layers
from nad.sim.bodies import body_pose
from nad.sim.bricks import Brick
from nad.sim.geometry import to_robot_frame

ARM_STROKE = 1.0
FINGER_STROKE = 0.5
ARM_DOWN = 0.9  # the perceptual neurons' thresholds: arm down above, up below
ARM_UP = 0.1
ARM_ON_FLOOR = 0.5  # a grasped brick touches floor bricks when the arm is below this height
ZONE_X = (0.040, 0.085)  # grasp zone, robot frame, m
ZONE_Y = 0.018
PALM_X = 0.046  # palm segment centre line; its face is at PALM_X + FINGER_RADIUS
FINGER_TIP_X = 0.085
FINGER_RADIUS = 0.0015
OPEN_HALF_GAP = 0.025  # inner half gap between the fingers when fully open


def opening_for_width(width: float) -> float:
    """Finger opening at which the fingers touch an object of this width."""
    return min(0.95, width / 2 / OPEN_HALF_GAP)


def in_grasp_zone(x: float, y: float) -> bool:
    """Robot-frame point between the fingers."""
    return ZONE_X[0] <= x <= ZONE_X[1] and abs(y) <= ZONE_Y


class Gripper:
    """The arm and two fingers on the robot's body: arm and finger commands move toward their
    set-points each step; a brick closed on in the grasp zone is held by a pivot joint."""

    def __init__(
        self,
        robot_body: pymunk.Body,
        space: pymunk.Space,
        arm: float,
        opening: float,
        filters: layers.RobotLayers = layers.FIRST_ROBOT,
    ):
        self.body, self.space, self.filters = robot_body, space, filters
        self.arm = self.arm_target = arm
        self.opening = opening
        self.fingers_cmd: str | None = None  # None until the first command: fingers stay put
        self.held: Brick | None = None
        self._joints: tuple[pymunk.Constraint, ...] = ()
        self.palm = pymunk.Segment(robot_body, (PALM_X, -0.02), (PALM_X, 0.02), FINGER_RADIUS)
        self.fingers = (
            pymunk.Segment(robot_body, (0, 0), (0, 0), FINGER_RADIUS),
            pymunk.Segment(robot_body, (0, 0), (0, 0), FINGER_RADIUS),
        )
        for s in (self.palm, *self.fingers):
            s.friction = 0.7
            s.elasticity = 0.0
        space.add(self.palm, *self.fingers)
        self._placed: float | None = None  # the fingers' y offset last set
        self._place_fingers()
        self._set_filters()

    # ---- commands -------------------------------------------------------------------------
    def command_arm(self, position: float) -> None:
        if math.isfinite(position):
            self.arm_target = max(0.0, min(1.0, position))

    def command_fingers(self, action: str) -> None:
        self.fingers_cmd = action

    # ---- state ----------------------------------------------------------------------------
    @property
    def is_down(self) -> bool:
        return self.arm > ARM_DOWN

    def brick_in_zone(self, bricks: list[Brick]) -> Brick | None:
        """The floor brick whose centre is between the fingers (nearest the ideal point)."""
        px, py, a = body_pose(self.body)
        best, best_d = None, math.inf
        for b in bricks:
            # a group: another robot holds it (the shape's filter by Chipmunk's own getter)
            if b is self.held or lib.cpShapeGetFilter(b.shape._shape).group:
                continue
            bx, by, _ = b.pose
            x, y = to_robot_frame(bx, by, px, py, a)
            if in_grasp_zone(x, y):
                d = abs(x - GRASP_X) + abs(y)
                if d < best_d:
                    best, best_d = b, d
        return best

    def object_present(self, bricks: list[Brick]) -> bool:
        return self.held is not None or (self.is_down and self.brick_in_zone(bricks) is not None)

    # ---- dynamics -------------------------------------------------------------------------
    def settled(self) -> bool:
        """Nothing for ``update`` to move: the arm at its target, the fingers where their
        command leaves them (fully open, closed on nothing, or on the brick held). Only a
        command or ``update`` itself changes that, so a gripper settled before a tick's
        substeps stays settled through them."""
        if self.arm != self.arm_target:
            return False
        cmd = self.fingers_cmd
        if self.held is not None:
            return cmd != "open" and self.opening == opening_for_width(self.held.size)
        # closed on nothing: a brick in the zone is grasped only while the fingers close on it
        return cmd is None or self.opening == (1.0 if cmd == "open" else 0.0)

    def update(self, h: float, bricks: list[Brick]) -> None:
        if self.settled():
            return  # every line below would leave the state as it is
        was_down, was_low = self.is_down, self.arm > ARM_ON_FLOOR
        step = h / ARM_STROKE
        self.arm += max(-step, min(step, self.arm_target - self.arm))
        if self.is_down != was_down or (self.arm > ARM_ON_FLOOR) != was_low:
            self._set_filters()
        step = h / FINGER_STROKE
        if self.held is not None:
            hold = opening_for_width(self.held.size)
            if self.fingers_cmd != "open":
                self.opening = hold
            else:
                self.opening = min(1.0, self.opening + step)
                if self.opening > hold + 0.02:
                    self.release()
        elif self.fingers_cmd == "close":
            new = max(0.0, self.opening - step)
            candidate = self.brick_in_zone(bricks) if self.is_down else None
            if (
                candidate is not None
                and new <= opening_for_width(candidate.size) <= self.opening + 1e-9
            ):
                self.opening = opening_for_width(candidate.size)
                self.grasp(candidate)
            else:
                self.opening = new
        elif self.fingers_cmd == "open":
            self.opening = min(1.0, self.opening + step)
        self._place_fingers()

    def grasp(self, brick: Brick) -> None:
        """Attach the brick to the robot where it is."""
        brick.lift()
        at = brick.body.position
        pivot = pymunk.PivotJoint(self.body, brick.body, (at.x, at.y))
        pivot.collide_bodies = False
        gear = pymunk.GearJoint(self.body, brick.body, brick.body.angle - self.body.angle, 1.0)
        gear.collide_bodies = False
        self._joints = (pivot, gear)
        self.space.add(*self._joints)
        self.held = brick
        self._set_filters()

    def hold_at_grasp_point(self, brick: Brick) -> None:
        """Start with the brick already in the gripper, centred at the ideal grasp point."""
        brick.body.position = self.body.local_to_world((GRASP_X, 0.0))
        brick.body.angle = self.body.angle
        brick.body.velocity = (0, 0)
        self.space.reindex_shapes_for_body(brick.body)
        self.fingers_cmd = "close"
        self.opening = opening_for_width(brick.size)
        self.grasp(brick)
        self._place_fingers()

    def release(self) -> None:
        if self.held is None:
            return
        self.space.remove(*self._joints)
        self._joints = ()
        self.held.body.velocity = (0, 0)
        self.held.body.angular_velocity = 0
        self.held.put_down()
        self.held = None

    def _set_filters(self) -> None:
        f = self.filters.fingers_down if self.is_down else self.filters.fingers_up
        for s in (self.palm, *self.fingers):
            s.filter = f
        if self.held is not None:
            self.held.shape.filter = (
                self.filters.held_low if self.arm > ARM_ON_FLOOR else self.filters.held_high
            )

    def finger_half_gap(self) -> float:
        return self.opening * OPEN_HALF_GAP

    def _place_fingers(self) -> None:
        y = self.finger_half_gap() + FINGER_RADIUS
        if y == self._placed:
            # where they are (every substep of a still gripper): setting a massless segment's
            # endpoints to the same values changes nothing in Chipmunk
            return
        self._placed = y
        x0 = PALM_X
        self.fingers[0].unsafe_set_endpoints((x0, y), (FINGER_TIP_X, y))
        self.fingers[1].unsafe_set_endpoints((x0, -y), (FINGER_TIP_X, -y))
