"""What motion control reports back: its dead-reckoned view of the current targets."""

from __future__ import annotations

from typing import ClassVar

from nad.bus_schemas.header import Message

UNKNOWN_DISTANCE = -1.0  # a MotionState distance of a target or ground motion has no estimate of


class MotionState(Message, frozen=True, kw_only=True):
    """Motion control's estimate of where the target object and ground are.

    Estimates combine the last visual fix with odometry, so they hold while the object is below
    the camera's view. Distances in m (-1.0 = unknown), bearings in rad, relative to the robot.
    target_distance, target_bearing: the target object's centre (distance -1.0: unknown).
    ground_distance, ground_bearing: the ground patch (distance -1.0: unknown).
    target_reached: the target object's centre is at the grasp point between the fingers.
    ground_reached: the grasp point (and so a carried or pushed object) is inside the ground patch.
    heading_rate:   turning rate motion commands now, rad/s, counter-clockwise positive.
    speed:          path speed motion commands now, m/s, forward positive.
    modes:          labels of the active motor behaviors motion is carrying out.
    """

    SCHEMA: ClassVar[str] = "nad.MotionState"
    target_distance: float = UNKNOWN_DISTANCE
    target_bearing: float = 0.0
    ground_distance: float = UNKNOWN_DISTANCE
    ground_bearing: float = 0.0
    target_reached: bool = False
    ground_reached: bool = False
    heading_rate: float = 0.0
    speed: float = 0.0
    modes: list[str] = []
