"""Small geometry for the scene: quaternions, the camera's mounting, polygon triangles, colours."""

from __future__ import annotations

import math

Quat = tuple[float, float, float, float]  # x, y, z, w
Vec3 = tuple[float, float, float]


def yaw_quat(theta: float) -> Quat:
    """Rotation by ``theta`` about z (counter-clockwise seen from above)."""
    return (0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2))


def matrix_quat(m: tuple[tuple[float, float, float], ...]) -> Quat:
    """Unit quaternion of a 3x3 rotation matrix (rows), Shepperd's branch on the largest term."""
    (a, b, c), (d, e, f), (g, h, i) = m
    tr = a + e + i
    if tr > 0:
        s = 2 * math.sqrt(tr + 1)
        q = ((h - f) / s, (c - g) / s, (d - b) / s, s / 4)
    elif a > e and a > i:
        s = 2 * math.sqrt(1 + a - e - i)
        q = (s / 4, (b + d) / s, (c + g) / s, (h - f) / s)
    elif e > i:
        s = 2 * math.sqrt(1 + e - a - i)
        q = ((b + d) / s, s / 4, (f + h) / s, (c - g) / s)
    else:
        s = 2 * math.sqrt(1 + i - a - e)
        q = ((c + g) / s, (f + h) / s, s / 4, (d - b) / s)
    return q if q[3] >= 0 else (-q[0], -q[1], -q[2], -q[3])


def camera_quat(tilt: float) -> Quat:
    """Orientation of the optical frame (x right, y down, z along the view) in the robot frame
    (x forward, y left, z up) for a camera looking ahead, pitched down by ``tilt``."""
    c, s = math.cos(tilt), math.sin(tilt)
    forward = (c, 0.0, -s)  # optical z
    right = (0.0, -1.0, 0.0)  # optical x
    down = (-s, 0.0, -c)  # optical y = z cross x
    # columns are the optical axes in robot coordinates
    return matrix_quat(tuple((right[k], down[k], forward[k]) for k in range(3)))


def camera_mount(forward: float, height: float, tilt: float) -> tuple[Vec3, Quat]:
    """robot -> camera optical frame: the optical centre ``forward`` ahead of the robot's centre,
    ``height`` above the floor, and the optical frame's orientation (:func:`camera_quat`)."""
    return (forward, 0.0, height), camera_quat(tilt)


def pinhole(
    fx: float, fy: float, cx: float, cy: float
) -> tuple[list[float], list[float], list[float]]:
    """K (3x3), R (3x3) and P (3x4), row-major, of an undistorted pinhole camera (ROS's
    CameraInfo and Foxglove's CameraCalibration use the same matrices)."""
    k = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    p = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return k, r, p


def _area2(pts: list[tuple[float, float]]) -> float:
    return sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1], strict=True))


def triangulate(polygon: list[tuple[float, float]]) -> list[int]:
    """Indices of triangles covering a simple polygon (ear clipping; any orientation)."""
    pts = list(polygon)
    order = list(range(len(pts)))
    if _area2(pts) < 0:
        order.reverse()
    out: list[int] = []
    guard = len(order) ** 2 + 10
    while len(order) > 3 and guard > 0:
        guard -= 1
        n = len(order)
        for k in range(n):
            i, j, m = order[k - 1], order[k], order[(k + 1) % n]
            if _is_ear(pts, i, j, m, order):
                out += [i, j, m]
                del order[k]
                break
        else:
            break  # degenerate: give up on the rest rather than loop
    if len(order) == 3:
        out += order
    return out


def _is_ear(pts, i: int, j: int, m: int, order: list[int]) -> bool:
    (ax, ay), (bx, by), (cx, cy) = pts[i], pts[j], pts[m]
    if (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) <= 0:
        return False  # reflex or flat corner
    for k in order:
        if k in (i, j, m):
            continue
        px, py = pts[k]
        d1 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
        d2 = (cx - bx) * (py - by) - (cy - by) * (px - bx)
        d3 = (ax - cx) * (py - cy) - (ay - cy) * (px - cx)
        if d1 >= 0 and d2 >= 0 and d3 >= 0:
            return False
    return True


def rgba_from_bgr(
    bgr: tuple[int, int, int], alpha: float = 1.0
) -> tuple[float, float, float, float]:
    return (bgr[2] / 255, bgr[1] / 255, bgr[0] / 255, alpha)
