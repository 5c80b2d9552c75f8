"""Dead reckoning of the target and the ground: the last visual fix, kept in the odometry frame.

A fix (vision's polar lower-edge point) becomes an *aim point*: where the grasp point should end
up — the brick's centre (half a brick beyond its lower edge) or a point ``ground_margin`` inside
the patch's near edge. Stored in the odometry frame, it stays put while the robot moves, so its
robot-frame distance and bearing remain known after the brick has left the camera's view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from nad.bus_schemas import Detection

SAME_DIRECTION = 0.15  # rad: an earlier fix this close in bearing describes the same edge


@dataclass(frozen=True)
class Pose:
    """The robot's odometry pose, with conversions between the odometry and the robot frame."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def to_robot(self, px: float, py: float) -> tuple[float, float]:
        dx, dy = px - self.x, py - self.y
        c, s = math.cos(self.theta), math.sin(self.theta)
        return c * dx + s * dy, -s * dx + c * dy

    def to_odometry(self, rx: float, ry: float) -> tuple[float, float]:
        c, s = math.cos(self.theta), math.sin(self.theta)
        return self.x + c * rx - s * ry, self.y + s * rx + c * ry

    def moved(self, v: float, omega: float, dt: float) -> Pose:
        """Pose after driving (v, omega) for dt (exact arc)."""
        if abs(omega) < 1e-9:
            return Pose(
                self.x + v * dt * math.cos(self.theta),
                self.y + v * dt * math.sin(self.theta),
                self.theta,
            )
        theta = self.theta + omega * dt
        r = v / omega
        return Pose(
            self.x + r * (math.sin(theta) - math.sin(self.theta)),
            self.y - r * (math.cos(theta) - math.cos(self.theta)),
            theta,
        )


@dataclass
class Track:
    """One subject's aim point in the odometry frame and when it was last seen."""

    color: str | None = None
    aim: tuple[float, float] | None = None
    last_fix: float = -math.inf
    facing_since: float | None = None  # exploring: when the robot began to face the aim point
    recall_given_up: float = -math.inf  # the last_fix whose memory exploring found stale

    def reset(self, color: str | None) -> None:
        self.color, self.aim, self.last_fix = color, None, -math.inf
        self.facing_since, self.recall_given_up = None, -math.inf

    def relative(self, pose: Pose) -> tuple[float, float] | None:
        return None if self.aim is None else pose.to_robot(*self.aim)

    def fix(self, detection: Detection, pose: Pose, beyond_edge: float, now: float) -> None:
        """Update from a visible detection. At the image bottom vision's distance is only an
        upper bound, so a nearer dead-reckoned range in the same direction is kept (the bearing
        is still taken); a range seen in another direction says nothing about this one."""
        reach = detection.distance + beyond_edge
        bearing = detection.angle
        previous = self.relative(pose)
        if (
            detection.at_bottom
            and previous is not None
            and abs(math.atan2(previous[1], previous[0]) - bearing) <= SAME_DIRECTION
        ):
            reach = min(reach, math.hypot(*previous))
        self.aim = pose.to_odometry(reach * math.cos(bearing), reach * math.sin(bearing))
        self.last_fix = now


def find_detection(detections: list[Detection], color: str | None, role: str) -> Detection | None:
    """The visible detection of ``color`` (or, with no colour known, the one with ``role``)."""
    for det in detections:
        if not det.visible or not (math.isfinite(det.angle) and math.isfinite(det.distance)):
            continue
        if (det.color == color) if color is not None else (det.role == role):
            return det
    return None
