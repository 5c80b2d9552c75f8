"""Small 2-D helpers shared by physics, camera and pictures."""

from __future__ import annotations

import math

import numpy as np


def rectangle(cx: float, cy: float, length: float, width: float, theta: float) -> np.ndarray:
    """Corners (4, 2), counter-clockwise, of a rectangle centred at (cx, cy) rotated by theta."""
    c, s = math.cos(theta), math.sin(theta)
    hl, hw = length / 2, width / 2
    local = ((hl, -hw), (hl, hw), (-hl, hw), (-hl, -hw))
    return np.array([(cx + c * x - s * y, cy + s * x + c * y) for x, y in local])


def circle_polygon(cx: float, cy: float, radius: float, sides: int = 16) -> np.ndarray:
    """A regular polygon (sides, 2), counter-clockwise, whose edges touch the circle from outside."""
    r = radius / math.cos(math.pi / sides)
    a = np.arange(sides) * (2 * math.pi / sides)
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)


def point_in_polygon(x: float, y: float, polygon) -> bool:
    """Even-odd rule; works for any simple polygon."""
    inside = False
    n = len(polygon)
    for i in range(n):
        x1, y1 = polygon[i]
        x2, y2 = polygon[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def to_robot_frame(
    px: float, py: float, rx: float, ry: float, rtheta: float
) -> tuple[float, float]:
    """Arena point -> robot frame (x forward, y left)."""
    dx, dy = px - rx, py - ry
    c, s = math.cos(rtheta), math.sin(rtheta)
    return c * dx + s * dy, -s * dx + c * dy


def to_arena_frame(
    lx: float, ly: float, rx: float, ry: float, rtheta: float
) -> tuple[float, float]:
    c, s = math.cos(rtheta), math.sin(rtheta)
    return rx + c * lx - s * ly, ry + s * lx + c * ly


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
