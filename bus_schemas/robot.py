"""The Khepera II's geometry and control tick as every service assumes them (SI), and its odometry step.

Simulator, bridge and motion control all integrate the same differential drive; keeping the
numbers and the step here means a change of robot changes them everywhere at once.
"""

from __future__ import annotations

import math

# The control tick, s: sensors, the network's step and the commands once per 45 ms, the cycle time
# of the paper's system (its Khepera ran the dynamics at this rate).
CONTROL_TICK = 0.045
WHEEL_BASE = 0.053  # m, between the wheels' contact points
BODY_RADIUS = 0.035  # m
BODY_HEIGHT = 0.050  # m, base and gripper turret: what another robot's camera and IR see
# Encoders and speed (Khepera II manual): 0.08 mm of wheel travel per pulse; the firmware's speed
# unit is 1 pulse / 10 ms (8 mm/s), at most 127 of them.
METRES_PER_PULSE = 0.08e-3
SPEED_UNIT_MPS = 0.008
MAX_SPEED_UNITS = 127
MAX_WHEEL_SPEED = MAX_SPEED_UNITS * SPEED_UNIT_MPS  # m/s, 1.016
# Where each IR sensor looks, sensors 0..7, counter-clockwise from the heading.
IR_ANGLES_DEG: tuple[float, ...] = (90.0, 45.0, 10.0, -10.0, -45.0, -90.0, -180.0, 180.0)
IR_ANGLES_RAD: tuple[float, ...] = tuple(math.radians(a) for a in IR_ANGLES_DEG)
# IR calibration for a white surface facing a sensor: distance from the sensor (mm) -> reading
# (0-1023, larger = nearer), the range the Khepera II documents.
IR_CALIBRATION_MM: tuple[tuple[float, float], ...] = (
    (8, 1023),
    (10, 1000),
    (20, 450),
    (30, 275),
    (40, 190),
    (50, 150),
    (60, 125),
    (70, 110),
    (80, 100),
    (90, 90),
    (100, 80),
)
# The ideal grasp point: a brick centred between the fingers sits this far ahead of the centre, m.
GRASP_X = 0.060

# The default camera (the simulator's; a real camera passes its own mounting): image size (px),
# full fields of view (rad), optical centre above the floor and ahead of the robot's centre (m),
# downward pitch (rad).
CAMERA_WIDTH = 160
CAMERA_HEIGHT_PX = 120
CAMERA_HFOV = math.radians(60.0)
CAMERA_VFOV = math.radians(45.0)
CAMERA_HEIGHT = 0.060
CAMERA_FORWARD = 0.020
CAMERA_TILT = 0.61
# The largest frame a camera may send on the bus (``nad-camera --width 0`` sends a device's own
# size): full HD. A bigger frame is refused by its sender and dropped by every receiver.
CAMERA_MAX_WIDTH = 1920
CAMERA_MAX_HEIGHT_PX = 1080


def odometry_step(
    x: float, y: float, theta: float, d_left: float, d_right: float, wheel_base: float = WHEEL_BASE
) -> tuple[float, float, float]:
    """The pose after the wheels travelled ``d_left`` / ``d_right`` metres (midpoint rule)."""
    ds, dth = (d_left + d_right) / 2, (d_right - d_left) / wheel_base
    mid = theta + dth / 2
    return x + ds * math.cos(mid), y + ds * math.sin(mid), theta + dth
