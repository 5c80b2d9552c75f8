"""Rules of an arena layout: clearances, what the camera sees at the start, reachability.

Distances are measured on the scenario's own specs (boxes, cylinders, square bricks), so the
rules hold for any parsed Scenario, not only generated ones. The reachability check is a
breadth-first search over a 1 cm grid of robot-centre positions (the configuration space of a
disc robot). Functions that need a target read it from ``scenario.task.params``
(``object``: the target brick's colour, ``ground``: the goal patch's colour).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from nad.bus_schemas.robot import BODY_RADIUS, GRASP_X
from nad.sim.camera import camera_model
from nad.sim.scenario import BrickSpec, ObstacleSpec, PatchSpec, RobotSpec, Scenario

PATCH_GAP = 0.02  # between ground patches
ROBOT_R = BODY_RADIUS
ROBOT_CLEAR = 0.02  # robot start to anything
MARGIN = 0.015  # extra radius of the robot disc in the reachability grid
CELL = 0.01  # reachability grid
BRICK = 0.025
BRICK_CLEAR = 0.08  # brick centre to walls, obstacles, other bricks: the fingers fit around
GRIPPER_CLEAR = 0.005  # palm, fingers or a held brick to anything at the start


# ---- geometry: distances from points (arrays or floats) to the things in an arena -----------
def _dist_box(px, py, cx: float, cy: float, length: float, width: float, theta: float):
    c, s = math.cos(theta), math.sin(theta)
    dx, dy = np.subtract(px, cx), np.subtract(py, cy)
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return np.hypot(np.maximum(np.abs(lx) - length / 2, 0), np.maximum(np.abs(ly) - width / 2, 0))


def _dist_obstacle(px, py, o: ObstacleSpec):
    if o.shape == "box":
        return _dist_box(px, py, o.x, o.y, o.length, o.width, o.theta)
    return np.maximum(np.hypot(np.subtract(px, o.x), np.subtract(py, o.y)) - o.radius, 0)


def _dist_brick(px, py, b: BrickSpec):
    return _dist_box(px, py, b.x, b.y, b.size, b.size, b.theta)


def _dist_walls(px, py, s: Scenario):
    px, py = np.asarray(px), np.asarray(py)
    return np.minimum(np.minimum(px, s.arena.width - px), np.minimum(py, s.arena.depth - py))


def _dist_all(px, py, s: Scenario, skip: tuple[str, ...] = ()):
    """Distance to the nearest wall, obstacle or brick (bricks named in ``skip`` ignored)."""
    d = _dist_walls(px, py, s)
    for o in s.obstacles:
        d = np.minimum(d, _dist_obstacle(px, py, o))
    for b in s.bricks:
        if b.name not in skip:
            d = np.minimum(d, _dist_brick(px, py, b))
    return d


def _obstacle_radius(o: ObstacleSpec) -> float:
    return o.radius if o.shape == "cylinder" else math.hypot(o.length, o.width) / 2


def _obstacle_corners(o: ObstacleSpec) -> list[tuple[float, float]]:
    if o.shape == "cylinder":
        r = o.radius
        return [(o.x + r, o.y), (o.x - r, o.y), (o.x, o.y + r), (o.x, o.y - r)]
    c, s = math.cos(o.theta), math.sin(o.theta)
    return [
        (o.x + c * u - s * v, o.y + s * u + c * v)
        for u in (-o.length / 2, o.length / 2)
        for v in (-o.width / 2, o.width / 2)
    ]


def _patch_box(p: PatchSpec) -> tuple[float, float, float, float]:
    """(cx, cy, length, width) of an axis-aligned rectangular patch."""
    (x0, y0), (x1, y1) = p.polygon[0], p.polygon[2]
    return (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0


def point_ahead(robot: RobotSpec, forward: float, left: float = 0.0) -> tuple[float, float]:
    c, s = math.cos(robot.theta), math.sin(robot.theta)
    return robot.x + c * forward - s * left, robot.y + s * forward + c * left


def target_brick(s: Scenario) -> BrickSpec:
    return _of_task_color(s, "object", s.bricks, "brick")


def goal_patch(s: Scenario) -> PatchSpec:
    return _of_task_color(s, "ground", s.patches, "patch")


def _of_task_color(s: Scenario, param: str, items, what: str):
    """The first of ``items`` whose colour the scenario's [task] parameter ``param`` names."""
    color = s.task.params.get(param)
    for item in items:
        if item.color == color:
            return item
    raise ValueError(f"{s.source}: [task] params {param} = {color!r} names no {what} colour here")


def _gripped(s: Scenario) -> tuple[str, ...]:
    """The brick the robot starts with between its fingers (held or at the grasp point)."""
    if not s.bricks:
        return ()
    t = target_brick(s)
    gx, gy = point_ahead(s.robot, GRASP_X)
    return (t.name,) if s.robot.holding == t.name or math.hypot(t.x - gx, t.y - gy) < 1e-3 else ()


# ---- the rules: each returns True when it holds ---------------------------------------------
def patches_apart(p: PatchSpec, s: Scenario) -> bool:
    (x0, y0), (x1, y1) = p.polygon[0], p.polygon[2]
    g = PATCH_GAP
    for q in s.patches:
        (a0, b0), (a1, b1) = q.polygon[0], q.polygon[2]
        if x0 < a1 + g and a0 < x1 + g and y0 < b1 + g and b0 < y1 + g:
            return False
    return True


def robot_clear(s: Scenario) -> bool:
    r = s.robot
    return float(_dist_all(r.x, r.y, s, skip=_gripped(s))) >= ROBOT_R + ROBOT_CLEAR


def gripper_clear(s: Scenario) -> bool:
    """Palm, fingers and a held brick (up to 0.095 m ahead, 0.03 m aside) touch nothing.
    Sampled every 15 mm: thinner than that nothing is (obstacles >= 20 mm, bricks 25 mm)."""
    pts = [
        point_ahead(s.robot, f, left)
        for f in (0.04, 0.055, 0.07, 0.085, 0.095)
        for left in (-0.03, -0.015, 0.0, 0.015, 0.03)
    ]
    xs, ys = zip(*pts, strict=True)
    return bool(np.all(_dist_all(xs, ys, s, skip=_gripped(s)) >= GRIPPER_CLEAR))


def brick_clear(b: BrickSpec, s: Scenario, ignore: tuple[str, ...] = ()) -> bool:
    """Centre >= BRICK_CLEAR from walls, obstacles (but those in ``ignore``) and other bricks."""
    if float(_dist_walls(b.x, b.y, s)) < BRICK_CLEAR:
        return False
    if any(
        float(_dist_obstacle(b.x, b.y, o)) < BRICK_CLEAR
        for o in s.obstacles
        if o.name not in ignore
    ):
        return False
    return all(
        math.hypot(b.x - o.x, b.y - o.y) >= BRICK_CLEAR for o in s.bricks if o.name != b.name
    )


def off_patches(b: BrickSpec, s: Scenario) -> bool:
    """No part of the brick on any ground patch (so the target is not in its goal either)."""
    half = b.size / math.sqrt(2)
    for p in s.patches:
        (x0, y0), (x1, y1) = p.polygon[0], p.polygon[2]
        if x0 - half < b.x < x1 + half and y0 - half < b.y < y1 + half:
            return False
    return True


def obstacle_ok(o: ObstacleSpec, s: Scenario, fence: tuple[str, ...] = ()) -> bool:
    """Inside the arena, off the patches, apart from the other obstacles, clear of the robot and
    the bricks (bounding circles for patches and obstacles: simple and on the safe side).
    ``fence``: the bars walling the target in (walled-in): they touch each other and may stand
    close to the target."""
    w, d = s.arena.width, s.arena.depth
    if not all(0 <= x <= w and 0 <= y <= d for x, y in _obstacle_corners(o)):
        return False
    if any(
        float(_dist_box(o.x, o.y, *_patch_box(p), 0.0)) < _obstacle_radius(o) for p in s.patches
    ):
        return False
    if any(
        math.hypot(o.x - q.x, o.y - q.y) < _obstacle_radius(o) + _obstacle_radius(q)
        for q in s.obstacles
        if not (o.name in fence and q.name in fence)
    ):
        return False
    with_o = replace(s, obstacles=(*s.obstacles, o))
    if not (robot_clear(with_o) and gripper_clear(with_o)):
        return False
    target = target_brick(s).name
    return all(brick_clear(b, with_o, fence if b.name == target else ()) for b in s.bricks)


def _segment_blocked(
    s: Scenario, x0: float, y0: float, x1: float, y1: float, skip: tuple[str, ...]
) -> bool:
    """Does anything but the walls come within 1 mm of the segment? (sampled every 4 mm)"""
    n = max(2, math.ceil(math.hypot(x1 - x0, y1 - y0) / 0.004))
    t = np.linspace(0.0, 1.0, n)
    xs, ys = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
    d = np.full(n, np.inf)
    for o in s.obstacles:
        d = np.minimum(d, _dist_obstacle(xs, ys, o))
    for b in s.bricks:
        if b.name not in skip:
            d = np.minimum(d, _dist_brick(xs, ys, b))
    return bool(d.min() < 0.001)


# ---- camera: where the target's corners fall in the image at the start ----------------------
def _brick_pixels(s: Scenario, b: BrickSpec) -> list[tuple[float, float, float]]:
    """(u, v, Z) of the brick's 8 corners; Z <= 0 is behind the camera. README's projection."""
    cam = s.camera
    m = camera_model(cam)
    c, sn = math.cos(b.theta), math.sin(b.theta)
    out = []
    for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        px = b.x + (c * du - sn * dv) * b.size / 2
        py = b.y + (sn * du + c * dv) * b.size / 2
        dx, dy = px - s.robot.x, py - s.robot.y
        rc, rs = math.cos(s.robot.theta), math.sin(s.robot.theta)
        ahead, left = rc * dx + rs * dy - cam.forward, -rs * dx + rc * dy
        for z in (0.0, b.size):
            up = z - cam.height
            zc = ahead * math.cos(cam.tilt) - up * math.sin(cam.tilt)
            if zc <= 1e-6:
                out.append((0.0, 0.0, zc))
                continue
            rise = ahead * math.sin(cam.tilt) + up * math.cos(cam.tilt)
            out.append((m.cx - m.fx * left / zc, m.cy - m.fy * rise / zc, zc))
    return out


def in_view(s: Scenario) -> bool:
    """The whole target inside the frame (1 px margin) and no obstacle or brick in the way."""
    t = target_brick(s)
    w, h = s.camera.image_width, s.camera.image_height
    if not all(z > 0.01 and 1 <= u <= w - 2 and 1 <= v <= h - 2 for u, v, z in _brick_pixels(s, t)):
        return False
    cx, cy = point_ahead(s.robot, s.camera.forward)
    half = t.size / 2
    corners = [(t.x + dx, t.y + dy) for dx in (-half, half) for dy in (-half, half)]
    return not any(_segment_blocked(s, cx, cy, x, y, skip=(t.name,)) for x, y in corners)


def out_of_view(s: Scenario) -> bool:
    """No part of the target can fall in the frame (bounding box of its corners outside)."""
    pix = _brick_pixels(s, target_brick(s))
    if all(z <= 0 for _, _, z in pix):
        return True
    if any(z <= 0.01 for _, _, z in pix):
        return False  # straddles the camera plane: too close to call
    us, vs = [u for u, _, _ in pix], [v for _, v, _ in pix]
    w, h = s.camera.image_width, s.camera.image_height
    return max(us) < -1 or min(us) > w or max(vs) < -1 or min(vs) > h


def line_blocked(s: Scenario) -> bool:
    """An obstacle crosses the straight line from the robot's centre to the target's."""
    t = target_brick(s)
    only_obstacles = replace(s, bricks=())
    return _segment_blocked(only_obstacles, s.robot.x, s.robot.y, t.x, t.y, skip=())


# ---- reachability: breadth-first search on a 1 cm grid of robot-centre positions -----------
def free_space(
    s: Scenario, skip: tuple[str, ...] = (), cell: float = CELL, radius: float = ROBOT_R + MARGIN
) -> np.ndarray:
    """free[i, j]: a robot disc of ``radius`` centred on cell ((i + .5) cell, (j + .5) cell)
    touches no wall, obstacle or brick (but those in ``skip``)."""
    xs = (np.arange(round(s.arena.width / cell)) + 0.5) * cell
    ys = (np.arange(round(s.arena.depth / cell)) + 0.5) * cell
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return _dist_all(gx, gy, s, skip) >= radius


def reachable(free: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Cells reachable from ``starts`` through free cells, 4-connected; level by level."""
    reach = starts & free
    frontier = reach
    while frontier.any():
        grown = np.zeros_like(frontier)
        grown[1:] |= frontier[:-1]
        grown[:-1] |= frontier[1:]
        grown[:, 1:] |= frontier[:, :-1]
        grown[:, :-1] |= frontier[:, 1:]
        frontier = grown & free & ~reach
        reach = reach | frontier
    return reach


def _cells_near(shape: tuple[int, int], x: float, y: float, dist: float, cell: float = CELL):
    gx, gy = np.meshgrid(
        (np.arange(shape[0]) + 0.5) * cell, (np.arange(shape[1]) + 0.5) * cell, indexing="ij"
    )
    return np.hypot(gx - x, gy - y) <= dist, gx, gy


def task_reachable(s: Scenario) -> bool:
    """A free path for the robot disc from its start to beside the target, and from there to
    the inside of the goal patch; walls, obstacles and the other bricks are in the way."""
    t = target_brick(s)
    free = free_space(s, skip=(t.name,))
    start, gx, gy = _cells_near(free.shape, s.robot.x, s.robot.y, CELL)
    reach = reachable(free, start)
    if s.robot.holding == t.name:
        at_target = reach  # already in the gripper
    else:
        beside, _, _ = _cells_near(free.shape, t.x, t.y, GRASP_X + MARGIN)
        at_target = reach & beside
    (x0, y0), (x1, y1) = goal_patch(s).polygon[0], goal_patch(s).polygon[2]
    m = BRICK / 2
    in_goal = (gx > x0 + m) & (gx < x1 - m) & (gy > y0 + m) & (gy < y1 - m)
    return bool(at_target.any() and (reachable(free, at_target) & in_goal).any())
