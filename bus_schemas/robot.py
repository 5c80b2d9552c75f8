"""The Khepera II's geometry as every service assumes it (SI), and its odometry step.

Simulator, bridge and motion control all integrate the same differential drive; keeping the
numbers and the step here means a change of robot changes them everywhere at once.
"""

from __future__ import annotations

import dataclasses
import math

WHEEL_BASE = 0.053       # m, between the wheels' contact points
BODY_RADIUS = 0.035      # m
MAX_WHEEL_SPEED = 1.0    # m/s (127 pulses / 10 ms)
IR_ANGLES_DEG = (90.0, 45.0, 10.0, -10.0, -45.0, -90.0, -180.0, 180.0)  # sensors 0..7, CCW from heading


@dataclasses.dataclass(frozen=True)
class OdometryFields:
    """The body of a bus Odometry message (SI), as the simulator and the bridge compute it."""

    left: float
    right: float
    x: float
    y: float
    theta: float
    v: float
    omega: float

    def as_dict(self) -> dict[str, float]:
        """The Odometry message fields only (a subclass's extras stay out)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(OdometryFields)}


def odometry_step(x: float, y: float, theta: float, d_left: float, d_right: float,
                  wheel_base: float = WHEEL_BASE) -> tuple[float, float, float]:
    """The pose after the wheels travelled ``d_left`` / ``d_right`` metres (midpoint rule)."""
    ds, dth = (d_left + d_right) / 2, (d_right - d_left) / wheel_base
    mid = theta + dth / 2
    return x + ds * math.cos(mid), y + ds * math.sin(mid), theta + dth
