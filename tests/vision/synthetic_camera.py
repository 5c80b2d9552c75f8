"""Synthetic frames of known geometry for the vision tests.

An independent pinhole projection (rotation matrix, not the vision code's formulas; the
simulator's near-plane clip) renders a grey floor with flat floor polygons and boxes, so tests
can compare measured angle and distance with the geometry that produced the picture. Robot frame: x forward, y left, z up, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from nad.bus_schemas import CameraModel
from nad.sim.camera import clip_near

FLOOR_BGR = (128, 126, 124)  # low-saturation grey
RED = (30, 30, 220)
GREEN = (40, 200, 40)
BLUE = (220, 60, 30)
LIGHTGREEN = (150, 225, 150)
LIGHTBLUE = (235, 200, 150)
LIGHTYELLOW = (160, 235, 235)
SHIFT = 4  # fillPoly sub-pixel bits


@dataclass(frozen=True)
class FloorPolygon:
    """A flat coloured polygon on the floor (robot frame, m)."""

    corners: tuple[tuple[float, float], ...]
    bgr: tuple[int, int, int]


@dataclass(frozen=True)
class Box:
    """A coloured box standing on the floor: centre, side, colour, height (a cube if None), yaw."""

    x: float
    y: float
    side: float
    bgr: tuple[int, int, int]
    height: float | None = None  # None: a cube
    yaw: float = 0.0
    side_bgr: tuple[int, int, int] | None = None  # colour of the vertical faces (default: shaded)


def rectangle(x_near: float, y_centre: float, depth: float, width: float, bgr) -> FloorPolygon:
    """A floor rectangle whose near edge is the segment x = x_near, |y - y_centre| <= width/2."""
    x0, x1, y0, y1 = x_near, x_near + depth, y_centre - width / 2, y_centre + width / 2
    return FloorPolygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), bgr)


def _rotation(camera: CameraModel) -> np.ndarray:
    c, s = math.cos(camera.tilt), math.sin(camera.tilt)
    right = (0.0, -1.0, 0.0)
    down = (-s, 0.0, -c)
    optical = (c, 0.0, -s)
    return np.array([right, down, optical])


def _to_camera(points: np.ndarray, camera: CameraModel) -> np.ndarray:
    origin = np.array([camera.forward, 0.0, camera.height])
    return (points - origin) @ _rotation(camera).T


def project(points: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Pixel coordinates (u, v) of robot-frame 3-D points (N x 3) in front of the camera."""
    cam = _to_camera(np.asarray(points, float), camera)
    return np.column_stack(
        [
            camera.cx + camera.fx * cam[:, 0] / cam[:, 2],
            camera.cy + camera.fy * cam[:, 1] / cam[:, 2],
        ]
    )


def _fill(image: np.ndarray, points3: np.ndarray, bgr, camera: CameraModel) -> None:
    cam = clip_near(_to_camera(points3, camera))
    if len(cam) < 3:
        return
    uv = np.column_stack(
        [
            camera.cx + camera.fx * cam[:, 0] / cam[:, 2],
            camera.cy + camera.fy * cam[:, 1] / cam[:, 2],
        ]
    )
    uv = np.clip(uv, -4000, 4000)  # keep far-off vertices inside int32 after the shift
    pts = np.round(uv * (1 << SHIFT)).astype(np.int32)
    cv2.fillPoly(image, [pts], bgr, lineType=cv2.LINE_8, shift=SHIFT)


def _box_faces(box: Box) -> list[tuple[np.ndarray, tuple[int, int, int]]]:
    h = box.side if box.height is None else box.height
    c, s, r = math.cos(box.yaw), math.sin(box.yaw), box.side / 2
    base = [
        (box.x + c * dx - s * dy, box.y + s * dx + c * dy)
        for dx, dy in ((-r, -r), (r, -r), (r, r), (-r, r))
    ]
    shade = box.side_bgr or tuple(int(v * 0.8) for v in box.bgr)
    faces = [(np.array([(x, y, h) for x, y in base]), box.bgr)]
    for i in range(4):
        (xa, ya), (xb, yb) = base[i], base[(i + 1) % 4]
        faces.append((np.array([(xa, ya, 0.0), (xb, yb, 0.0), (xb, yb, h), (xa, ya, h)]), shade))
    return faces


def render(
    camera: CameraModel,
    shapes: list[FloorPolygon | Box],
    width: int = 160,
    height: int = 120,
    noise: float = 0.0,
    seed: int = 0,
) -> np.ndarray:
    """A BGR frame of the floor with ``shapes``; floor polygons first, then box faces far to near."""
    image = np.empty((height, width, 3), np.uint8)
    image[:] = FLOOR_BGR
    eye = np.array([camera.forward, 0.0, camera.height])
    faces = []
    for shape in shapes:
        if isinstance(shape, FloorPolygon):
            pts = np.array([(x, y, 0.0) for x, y in shape.corners])
            _fill(image, pts, shape.bgr, camera)
        else:
            for pts, bgr in _box_faces(shape):
                faces.append((float(np.linalg.norm(pts.mean(axis=0) - eye)), pts, bgr))
    for _, pts, bgr in sorted(faces, key=lambda f: -f[0]):
        _fill(image, pts, bgr, camera)
    if noise > 0:
        rng = np.random.default_rng(seed)
        jitter = rng.normal(0.0, noise, image.shape)
        image = np.clip(image.astype(float) + jitter, 0, 255).astype(np.uint8)
    return image


def near_edge_point(shape: FloorPolygon | Box) -> tuple[float, float]:
    """The floor point of the shape nearest to the robot along x (its lowest image point): for an
    axis-aligned shape, the midpoint of its near edge."""
    if isinstance(shape, FloorPolygon):
        xs = [p[0] for p in shape.corners]
        ys = [p[1] for p in shape.corners if abs(p[0] - min(xs)) < 1e-9]
        return min(xs), sum(ys) / len(ys)
    r = shape.side / 2
    return shape.x - r, shape.y
