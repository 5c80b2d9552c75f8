"""A tiny kinematic world for closed-loop motion tests.

A unicycle robot in a plane with circular obstacles and one target brick (a circle to the IR
sensors). Synthetic sensors: IR readings from the calibration curve (motion config) along each sensor's cone,
perfect odometry, and an idealised camera that reports the brick's lower edge (distance, bearing)
while it is inside the field of view and farther than the view's lower limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nad.bus_schemas import (
    ActiveBehavior,
    Behaviors,
    Detection,
    Detections,
    GripperState,
    Header,
    Odometry,
    Proximity,
)
from tests.helpers.messages import seen_target

DT = 0.045
ROBOT_RADIUS = 0.035
WHEEL_BASE = 0.053
SENSOR_ANGLES = [math.radians(a) for a in (90, 45, 10, -10, -45, -90, -180, 180)]
CURVE_MM = np.array([8, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100], float)
CURVE_VALUE = np.array([1023, 1000, 450, 275, 190, 150, 125, 110, 100, 90, 80], float)
BACKGROUND = 30
SENSOR_CONE = 0.3  # rad half-angle of an IR sensor's view
HEADER = Header(stamp=0, seq=0, source="test")
# the rays each sensor casts across its cone (made once: a closed-loop test reads them 10^5 times)
_CONE_OFFSETS = tuple(float(o) for o in np.linspace(-SENSOR_CONE, SENSOR_CONE, 9))


@dataclass
class Circle:
    """A round obstacle: centre and radius (m)."""

    x: float
    y: float
    r: float


@dataclass
class World:
    """A kinematic arena for the motion tests: the robot's pose, obstacles and the target brick."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    obstacles: list[Circle] = field(default_factory=list)
    brick: tuple[float, float] | None = None  # target brick centre
    brick_color: str = "red"
    brick_side: float = 0.025
    brick_in_ir: bool = True
    view_near: float = 0.07  # m: lower edges nearer than this are below the camera's view
    view_far: float = 0.60
    half_fov: float = math.radians(30)
    left_travel: float = 0.0
    right_travel: float = 0.0
    min_clearance: float = math.inf  # smallest body-to-obstacle gap seen so far

    # -- motion --------------------------------------------------------------------------
    def drive(self, left: float, right: float, dt: float = DT, substeps: int = 5) -> None:
        v, omega = (left + right) / 2, (right - left) / WHEEL_BASE
        h = dt / substeps
        for _ in range(substeps):
            self.x += v * h * math.cos(self.theta + omega * h / 2)
            self.y += v * h * math.sin(self.theta + omega * h / 2)
            self.theta += omega * h
        self.left_travel += left * dt
        self.right_travel += right * dt
        for ob in self.obstacles:
            gap = math.hypot(ob.x - self.x, ob.y - self.y) - ob.r - ROBOT_RADIUS
            self.min_clearance = min(self.min_clearance, gap)

    def to_robot(self, px: float, py: float) -> tuple[float, float]:
        dx, dy = px - self.x, py - self.y
        c, s = math.cos(self.theta), math.sin(self.theta)
        return c * dx + s * dy, -s * dx + c * dy

    # -- sensors -------------------------------------------------------------------------
    def odometry(self) -> Odometry:
        return Odometry(
            header=HEADER,
            left=self.left_travel,
            right=self.right_travel,
            x=self.x,
            y=self.y,
            theta=self.theta,
        )

    def _ir_circles(self) -> list[Circle]:
        circles = list(self.obstacles)
        if self.brick is not None and self.brick_in_ir:
            circles.append(Circle(*self.brick, self.brick_side / 2))
        return circles

    def proximity(self) -> Proximity:
        values = []
        circles = self._ir_circles()
        for psi in SENSOR_ANGLES:
            a = self.theta + psi
            sx, sy = self.x + ROBOT_RADIUS * math.cos(a), self.y + ROBOT_RADIUS * math.sin(a)
            nearest = math.inf
            for offset in _CONE_OFFSETS:
                dx, dy = math.cos(a + offset), math.sin(a + offset)
                for c in circles:
                    nearest = min(nearest, _ray_circle(sx, sy, dx, dy, c))
            mm = nearest * 1000
            value = BACKGROUND if mm > CURVE_MM[-1] else float(np.interp(mm, CURVE_MM, CURVE_VALUE))
            values.append(int(round(max(value, BACKGROUND))))
        return Proximity(header=HEADER, values=values, angles=SENSOR_ANGLES)

    def brick_relative(self) -> tuple[float, float] | None:
        return None if self.brick is None else self.to_robot(*self.brick)

    def detections(self) -> Detections:
        det = Detection(color=self.brick_color, kind="object", visible=False, role="target")
        rel = self.brick_relative()
        if rel is not None:
            bearing = math.atan2(rel[1], rel[0])
            edge = math.hypot(*rel) - self.brick_side / 2
            if abs(bearing) <= self.half_fov and self.view_near <= edge <= self.view_far:
                det = seen_target(
                    self.brick_color,
                    angle=bearing,
                    distance=edge,
                    area=0.01,
                    bottom_row=100,
                    at_bottom=edge < self.view_near + 0.01,
                )
        return Detections(
            header=HEADER, image_stamp=0, detections=[det], target_color=self.brick_color
        )


def _ray_circle(sx, sy, dx, dy, c: Circle) -> float:
    """Distance along the unit ray (sx, sy) + t (dx, dy) to circle c, inf if missed."""
    fx, fy = sx - c.x, sy - c.y
    b = fx * dx + fy * dy
    disc = b * b - (fx * fx + fy * fy - c.r * c.r)
    if disc < 0:
        return math.inf
    t = -b - math.sqrt(disc)
    return t if t >= 0 else math.inf


def behaviors(*labels: str, target: str | None = "red", ground: str | None = None) -> Behaviors:
    return Behaviors(
        header=HEADER,
        step=0,
        active=[ActiveBehavior(i, label, 1.0) for i, label in enumerate(labels)],
        target_color=target,
        ground_color=ground,
    )


def gripper(arm: float = 0.0, opening: float = 0.0, present: bool = False) -> GripperState:
    return GripperState(header=HEADER, arm=arm, opening=opening, object_present=present)
