"""Pictures of a world: a top-down arena view and the camera view, as BGR images / PNG files."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

import cv2
import numpy as np

from nad.bus_schemas import Pose2D
from nad.sim.colors import BGR
from nad.sim.geometry import rectangle
from nad.sim.gripper import FINGER_TIP_X, PALM_X
from nad.sim.robot import BODY_RADIUS
from nad.sim.world import RobotUnit, World

MARGIN = 24
INK = (40, 40, 40)
PATH_COLORS = ((180, 60, 160), (40, 140, 220), (60, 160, 60), (200, 120, 40))  # per robot, BGR
Poses = Iterable[Pose2D | tuple]
Trajectories = Poses | Mapping[str | None, Poses]  # the first robot's poses, or robot name -> poses


class _Canvas:
    """Arena metres -> image pixels (y up in the arena, down in the image)."""

    def __init__(self, width_m: float, depth_m: float, scale: float):
        self.scale = scale
        self.depth = depth_m
        self.img = np.full(
            (round(depth_m * scale) + 2 * MARGIN, round(width_m * scale) + 2 * MARGIN, 3),
            255,
            dtype=np.uint8,
        )

    def px(self, x: float, y: float) -> tuple[int, int]:
        return round(MARGIN + x * self.scale), round(MARGIN + (self.depth - y) * self.scale)

    def poly(self, points, color, outline=None) -> None:
        pts = np.array([self.px(x, y) for x, y in points], dtype=np.int32)
        cv2.fillPoly(self.img, [pts], color, cv2.LINE_AA)
        if outline is not None:
            cv2.polylines(self.img, [pts], True, outline, 1, cv2.LINE_AA)

    def line(self, a, b, color, width=1) -> None:
        cv2.line(self.img, self.px(*a), self.px(*b), color, width, cv2.LINE_AA)

    def text(self, x: float, y: float, label: str, color=INK, size=0.4) -> None:
        cv2.putText(
            self.img, label, self.px(x, y), cv2.FONT_HERSHEY_SIMPLEX, size, color, 1, cv2.LINE_AA
        )


def _ray_color(value: int) -> tuple[int, int, int]:
    t = min(1.0, max(0.0, (value - 50) / 500))
    return (0, round(200 * (1 - t)), round(60 + 195 * t))


def _camera_footprint(world: World, unit: RobotUnit, far: float = 1.5) -> list[tuple[float, float]]:
    """Where the image corners' rays meet the floor (clamped at ``far`` m), arena frame."""
    m = world.cam.model
    w, h = world.scenario.camera.image_width, world.scenario.camera.image_height
    p = unit.drive.body.position
    centre, rot = world.cam.pose(p.x, p.y, unit.drive.body.angle)
    out = []
    for u, v in ((-0.5, h - 0.5), (w - 0.5, h - 0.5), (w - 0.5, -0.5), (-0.5, -0.5)):
        ray = rot.T @ np.array([(u - m.cx) / m.fx, (v - m.cy) / m.fy, 1.0])
        horizontal = math.hypot(ray[0], ray[1])
        t = -centre[2] / ray[2] if ray[2] < 0 else math.inf
        t = min(t, far / horizontal)
        out.append((centre[0] + t * ray[0], centre[1] + t * ray[1]))
    return out


def top_down(
    world: World,
    scale: float = 600.0,
    trajectory: Trajectories | None = None,
    rays: bool = True,
    camera_view_area: bool = True,
) -> np.ndarray:
    """Top-down picture: floor, patches, obstacles, bricks, robots, IR rays, trajectories
    (the first robot's poses, or robot name -> poses)."""
    a = world.scenario.arena
    c = _Canvas(a.width, a.depth, scale)
    c.poly(
        [
            (-0.02, -0.02),
            (a.width + 0.02, -0.02),
            (a.width + 0.02, a.depth + 0.02),
            (-0.02, a.depth + 0.02),
        ],
        BGR["obstacle"],
    )
    c.poly(world.arena.corners, BGR["floor"])
    for patch in world.arena.patches:
        c.poly(patch.polygon, BGR[patch.color], outline=(120, 120, 120))
        x0, y1 = patch.polygon[:, 0].min(), patch.polygon[:, 1].max()
        c.text(x0 + 0.005, y1 - 0.02, patch.name, size=0.35)
    for o in world.arena.obstacles:
        c.poly(o.footprint, BGR["obstacle"], outline=INK)
    for footprint, _height in world.movers.prisms():  # scripted bodies, where they are now
        c.poly(footprint, BGR["obstacle"], outline=(255, 255, 255))
    if camera_view_area:
        _draw_camera_areas(c, world)
    if trajectory is not None:
        _draw_trajectories(c, world, trajectory)
    held = {u.gripper.held for u in world.units}
    for b in world.bricks:
        x, y, ang = b.pose
        c.poly(
            rectangle(x, y, b.size, b.size, ang),
            BGR[b.color],
            outline=(255, 255, 255) if b in held else INK,
        )
        c.text(x + b.size, y - b.size / 2, b.name, size=0.35)
    for unit in world.units:
        scan = unit.scan
        if rays and scan is not None:
            per_sensor = len(scan.rays) // len(scan.values)
            for k, (start, end) in enumerate(scan.rays):
                c.line(start, end, _ray_color(scan.values[k // per_sensor]))
        _draw_robot(c, unit)
    c.text(0.01, -0.03, f"{world.scenario.name}  t = {world.time:.2f} s", size=0.45)
    return c.img


def _draw_camera_areas(c: _Canvas, world: World) -> None:
    """Each robot's camera field of view on the floor, lightened."""
    for unit in world.units:
        pts = np.array([c.px(x, y) for x, y in _camera_footprint(world, unit)], dtype=np.int32)
        overlay = c.img.copy()
        cv2.fillPoly(overlay, [pts], (255, 255, 255), cv2.LINE_AA)
        c.img[:] = cv2.addWeighted(overlay, 0.25, c.img, 0.75, 0)


def _draw_trajectories(c: _Canvas, world: World, trajectory: Trajectories) -> None:
    """The paths driven: the first robot's poses, or robot name -> poses, a colour per robot."""
    paths = trajectory if isinstance(trajectory, Mapping) else {None: trajectory}
    for name, poses in paths.items():
        unit = world.unit(name)
        path = [(p.x, p.y) if isinstance(p, Pose2D) else (p[0], p[1]) for p in poses]
        for p, q in zip(path, path[1:], strict=False):
            c.line(p, q, PATH_COLORS[unit.index % len(PATH_COLORS)], 2)


def _draw_robot(c: _Canvas, unit: RobotUnit) -> None:
    body = unit.drive.body
    x, y, th = body.position.x, body.position.y, body.angle
    center = c.px(x, y)
    cv2.circle(c.img, center, round(BODY_RADIUS * c.scale), (60, 60, 60), -1, cv2.LINE_AA)
    cv2.circle(c.img, center, round(BODY_RADIUS * c.scale), INK, 1, cv2.LINE_AA)
    nose = (x + BODY_RADIUS * math.cos(th), y + BODY_RADIUS * math.sin(th))
    c.line((x, y), nose, (255, 255, 255), 2)
    if unit.name is not None:
        c.text(x + BODY_RADIUS, y + BODY_RADIUS, unit.name, size=0.4)
    g = unit.gripper
    color = (0, 140, 255) if g.is_down else (150, 150, 150)

    def local(lx, ly):
        return (
            x + lx * math.cos(th) - ly * math.sin(th),
            y + lx * math.sin(th) + ly * math.cos(th),
        )

    half = g.finger_half_gap()
    c.line(local(PALM_X, -half - 0.003), local(PALM_X, half + 0.003), color, 2)
    for side in (1, -1):
        c.line(
            local(PALM_X, side * (half + 0.0015)),
            local(FINGER_TIP_X, side * (half + 0.0015)),
            color,
            2,
        )


def camera_view(world: World, zoom: int = 4) -> np.ndarray:
    """The camera frame enlarged (nearest neighbour, so pixels stay visible)."""
    image, _ = world.camera()
    return cv2.resize(
        image, (image.shape[1] * zoom, image.shape[0] * zoom), interpolation=cv2.INTER_NEAREST
    )


def save_png(path: str | Path, image: np.ndarray) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), image):
        raise OSError(f"could not write image {path}")
    return path


def write_trajectory(
    world: World, poses: Trajectories, path: str | Path, scale: float = 600.0
) -> Path:
    """Top-down picture of the world now with the robots' paths, (x, y[, theta]) per pose, as PNG."""
    paths = poses if isinstance(poses, Mapping) else {None: poses}
    return save_png(
        path, top_down(world, scale=scale, trajectory={k: list(v) for k, v in paths.items()})
    )
