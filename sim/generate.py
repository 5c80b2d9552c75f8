"""Random scenario files: arenas nobody drew by hand, for testing the whole system.

``generate(seed, count, knobs)`` is pure and deterministic (the same seed and knobs give
byte-identical TOML); ``write_scenarios`` is the only function that touches the disk. An arena
is drawn item by item (patches, robot, target, obstacles, distractors), each item by rejection
sampling against the rules below; then the whole arena is checked (placement property,
reachability). A failure redraws the arena, a bounded number of times. Every text is parsed
back and built into a ``World`` (which also refuses overlaps) before it is returned.
"""

from __future__ import annotations

import json
import math
import random
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sim.camera import camera_model
from sim.colors import BRICK_COLORS, PATCH_COLORS
from sim.gripper import opening_for_width
from sim.scenario import (
    BrickSpec,
    CameraSpec,
    ObstacleSpec,
    PatchSpec,
    RobotSpec,
    Scenario,
    TaskSpec,
    parse_scenario,
)

PLACEMENTS = ("anywhere", "in-view", "out-of-view", "behind-obstacle", "at-gripper",
              "in-gripper", "walled-in")
TILT = 0.45              # like the shipped tasks: the camera sees the floor to the far wall
PATCH_SIDE = 0.25
PATCH_GAP = 0.02
ROBOT_R = 0.035
ROBOT_CLEAR = 0.02       # robot start to anything
MARGIN = 0.015           # extra radius of the robot disc in the reachability grid
CELL = 0.01              # reachability grid
BRICK = 0.025
BRICK_CLEAR = 0.08       # brick centre to walls, obstacles, other bricks: the fingers fit around
GRASP_X = 0.060          # ideal grasp point ahead of the robot's centre
GRIPPER_CLEAR = 0.005    # palm, fingers or a held brick to anything at the start
IN_VIEW_RANGE = (0.15, 0.55)  # far enough to fit the frame, near enough to cover some pixels
ITEM_TRIES = 300
ARENA_TRIES = 200


class GenerateError(ValueError):
    """No valid arena could be drawn; or ``option`` names the knob that is wrong."""

    def __init__(self, message: str, option: str | None = None):
        super().__init__(message)
        self.option = option


@dataclass(frozen=True)
class Knobs:
    obstacles: int = 1           # free-standing obstacles (walled-in adds its fence on top)
    distractors: int = 2         # bricks besides the target, colours cycling
    target: str = "random"       # red | green | blue | random
    ground: str = "random"       # lightgreen | lightblue | lightyellow | random
    placement: str = "anywhere"  # one of PLACEMENTS
    arm: str | None = None       # up | down | random; None: down (up for in-gripper)

    def check(self) -> None:
        def bad(option: str, problem: str) -> GenerateError:
            return GenerateError(problem, option)

        if not 0 <= self.obstacles <= 10:
            raise bad("obstacles", f"must be 0..10, got {self.obstacles}")
        if not 0 <= self.distractors <= 10:
            raise bad("distractors", f"must be 0..10, got {self.distractors}")
        for option, value, allowed in (("target", self.target, (*BRICK_COLORS, "random")),
                                       ("ground", self.ground, (*PATCH_COLORS, "random")),
                                       ("placement", self.placement, PLACEMENTS),
                                       ("arm", self.arm, ("up", "down", "random", None))):
            if value not in allowed:
                raise bad(option, f"must be one of {', '.join(map(str, allowed))}, got {value!r}")
        if self.placement == "behind-obstacle" and self.obstacles < 1:
            raise bad("obstacles", "behind-obstacle needs at least 1 obstacle (the blocking box)")
        forced = {"at-gripper": "down", "in-gripper": "up"}.get(self.placement)
        if forced and self.arm not in (None, "random", forced):
            raise bad("arm", f"--placement {self.placement} starts with the arm {forced}, "
                             f"got --arm {self.arm}")


@dataclass(frozen=True)
class Generated:
    file_name: str
    text: str
    scenario: Scenario      # parsed back from ``text``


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
    return [(o.x + c * u - s * v, o.y + s * u + c * v)
            for u in (-o.length / 2, o.length / 2) for v in (-o.width / 2, o.width / 2)]


def _patch_box(p: PatchSpec) -> tuple[float, float, float, float]:
    """(cx, cy, length, width) of an axis-aligned rectangular patch."""
    (x0, y0), (x1, y1) = p.polygon[0], p.polygon[2]
    return (x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0


def _ahead(robot: RobotSpec, forward: float, left: float = 0.0) -> tuple[float, float]:
    c, s = math.cos(robot.theta), math.sin(robot.theta)
    return robot.x + c * forward - s * left, robot.y + s * forward + c * left


def _target(s: Scenario) -> BrickSpec:
    color = s.task.params.get("object")
    for b in s.bricks:
        if b.color == color:
            return b
    raise ValueError(f"{s.source}: [task] params object = {color!r} names no brick colour here")


def _goal_patch(s: Scenario) -> PatchSpec:
    ground = s.task.params.get("ground")
    for p in s.patches:
        if p.color == ground:
            return p
    raise ValueError(f"{s.source}: [task] params ground = {ground!r} names no patch colour here")


def _gripped(s: Scenario) -> tuple[str, ...]:
    """The brick the robot starts with between its fingers (held or at the grasp point)."""
    if not s.bricks:
        return ()
    t = _target(s)
    gx, gy = _ahead(s.robot, GRASP_X)
    return (t.name,) if s.robot.holding == t.name or math.hypot(t.x - gx, t.y - gy) < 1e-3 else ()


# ---- the rules: each returns True when it holds ---------------------------------------------
def _patches_apart(p: PatchSpec, s: Scenario) -> bool:
    (x0, y0), (x1, y1) = p.polygon[0], p.polygon[2]
    g = PATCH_GAP
    for q in s.patches:
        (a0, b0), (a1, b1) = q.polygon[0], q.polygon[2]
        if x0 < a1 + g and a0 < x1 + g and y0 < b1 + g and b0 < y1 + g:
            return False
    return True


def _robot_clear(s: Scenario) -> bool:
    r = s.robot
    return float(_dist_all(r.x, r.y, s, skip=_gripped(s))) >= ROBOT_R + ROBOT_CLEAR


def _gripper_clear(s: Scenario) -> bool:
    """Palm, fingers and a held brick (up to 0.095 m ahead, 0.03 m aside) touch nothing.
    Sampled every 15 mm: thinner than that nothing is (obstacles >= 20 mm, bricks 25 mm)."""
    pts = [_ahead(s.robot, f, left) for f in (0.04, 0.055, 0.07, 0.085, 0.095)
           for left in (-0.03, -0.015, 0.0, 0.015, 0.03)]
    xs, ys = zip(*pts, strict=True)
    return bool(np.all(_dist_all(xs, ys, s, skip=_gripped(s)) >= GRIPPER_CLEAR))


def _brick_clear(b: BrickSpec, s: Scenario, ignore: tuple[str, ...] = ()) -> bool:
    """Centre >= BRICK_CLEAR from walls, obstacles (but those in ``ignore``) and other bricks."""
    if float(_dist_walls(b.x, b.y, s)) < BRICK_CLEAR:
        return False
    if any(float(_dist_obstacle(b.x, b.y, o)) < BRICK_CLEAR
           for o in s.obstacles if o.name not in ignore):
        return False
    return all(math.hypot(b.x - o.x, b.y - o.y) >= BRICK_CLEAR
               for o in s.bricks if o.name != b.name)


def _off_patches(b: BrickSpec, s: Scenario) -> bool:
    """No part of the brick on any ground patch (so the target is not in its goal either)."""
    half = b.size / math.sqrt(2)
    for p in s.patches:
        (x0, y0), (x1, y1) = p.polygon[0], p.polygon[2]
        if x0 - half < b.x < x1 + half and y0 - half < b.y < y1 + half:
            return False
    return True


def _obstacle_ok(o: ObstacleSpec, s: Scenario, fence: tuple[str, ...] = ()) -> bool:
    """Inside the arena, off the patches, apart from the other obstacles, clear of the robot and
    the bricks (bounding circles for patches and obstacles: simple and on the safe side).
    ``fence``: the bars walling the target in (walled-in): they touch each other and may stand
    close to the target."""
    w, d = s.arena.width, s.arena.depth
    if not all(0 <= x <= w and 0 <= y <= d for x, y in _obstacle_corners(o)):
        return False
    if any(float(_dist_box(o.x, o.y, *_patch_box(p), 0.0)) < _obstacle_radius(o)
           for p in s.patches):
        return False
    if any(math.hypot(o.x - q.x, o.y - q.y) < _obstacle_radius(o) + _obstacle_radius(q)
           for q in s.obstacles if not (o.name in fence and q.name in fence)):
        return False
    with_o = replace(s, obstacles=(*s.obstacles, o))
    if not (_robot_clear(with_o) and _gripper_clear(with_o)):
        return False
    target = _target(s).name
    return all(_brick_clear(b, with_o, fence if b.name == target else ()) for b in s.bricks)


def _segment_blocked(s: Scenario, x0: float, y0: float, x1: float, y1: float,
                     skip: tuple[str, ...]) -> bool:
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
    t = _target(s)
    w, h = s.camera.image_width, s.camera.image_height
    if not all(z > 0.01 and 1 <= u <= w - 2 and 1 <= v <= h - 2 for u, v, z in _brick_pixels(s, t)):
        return False
    cx, cy = _ahead(s.robot, s.camera.forward)
    h = t.size / 2
    corners = [(t.x + dx, t.y + dy) for dx in (-h, h) for dy in (-h, h)]
    return not any(_segment_blocked(s, cx, cy, x, y, skip=(t.name,)) for x, y in corners)


def out_of_view(s: Scenario) -> bool:
    """No part of the target can fall in the frame (bounding box of its corners outside)."""
    pix = _brick_pixels(s, _target(s))
    if all(z <= 0 for _, _, z in pix):
        return True
    if any(z <= 0.01 for _, _, z in pix):
        return False  # straddles the camera plane: too close to call
    us, vs = [u for u, _, _ in pix], [v for _, v, _ in pix]
    w, h = s.camera.image_width, s.camera.image_height
    return max(us) < -1 or min(us) > w or max(vs) < -1 or min(vs) > h


def line_blocked(s: Scenario) -> bool:
    """An obstacle crosses the straight line from the robot's centre to the target's."""
    t = _target(s)
    only_obstacles = replace(s, bricks=())
    return _segment_blocked(only_obstacles, s.robot.x, s.robot.y, t.x, t.y, skip=())


# ---- reachability: breadth-first search on a 1 cm grid of robot-centre positions -----------
def free_space(s: Scenario, skip: tuple[str, ...] = (), cell: float = CELL,
               radius: float = ROBOT_R + MARGIN) -> np.ndarray:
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
    gx, gy = np.meshgrid((np.arange(shape[0]) + 0.5) * cell, (np.arange(shape[1]) + 0.5) * cell,
                         indexing="ij")
    return np.hypot(gx - x, gy - y) <= dist, gx, gy


def task_reachable(s: Scenario) -> bool:
    """A free path for the robot disc from its start to beside the target, and from there to
    the inside of the goal patch; walls, obstacles and the other bricks are in the way."""
    t = _target(s)
    free = free_space(s, skip=(t.name,))
    start, gx, gy = _cells_near(free.shape, s.robot.x, s.robot.y, CELL)
    reach = reachable(free, start)
    if s.robot.holding == t.name:
        at_target = reach  # already in the gripper
    else:
        beside, _, _ = _cells_near(free.shape, t.x, t.y, GRASP_X + MARGIN)
        at_target = reach & beside
    (x0, y0), (x1, y1) = _goal_patch(s).polygon[0], _goal_patch(s).polygon[2]
    m = BRICK / 2
    in_goal = (gx > x0 + m) & (gx < x1 - m) & (gy > y0 + m) & (gy < y1 - m)
    return bool(at_target.any() and (reachable(free, at_target) & in_goal).any())


# ---- drawing -------------------------------------------------------------------------------
def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def _r(v: float) -> float:
    return round(v, 4) + 0.0  # + 0.0: no '-0.0' in the files


def _try(draw: Callable[[], object | None]):
    for _ in range(ITEM_TRIES):
        item = draw()
        if item is not None:
            return item
    return None


def _draw_patch(rng: random.Random, s: Scenario, color: str) -> Scenario | None:
    def one() -> Scenario | None:
        x0 = round(rng.uniform(0, s.arena.width - PATCH_SIDE), 2)
        y0 = round(rng.uniform(0, s.arena.depth - PATCH_SIDE), 2)
        x1, y1 = _r(x0 + PATCH_SIDE), _r(y0 + PATCH_SIDE)
        p = PatchSpec(color, color, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))
        return replace(s, patches=(*s.patches, p)) if _patches_apart(p, s) else None
    return _try(one)


def _draw_robot(rng: random.Random, s: Scenario, arm: str, holding: str | None) -> Scenario | None:
    lo = ROBOT_R + ROBOT_CLEAR
    def one() -> Scenario | None:
        r = replace(s.robot, x=_r(rng.uniform(lo, s.arena.width - lo)),
                    y=_r(rng.uniform(lo, s.arena.depth - lo)),
                    theta=_r(rng.uniform(-math.pi, math.pi)),
                    arm=1.0 if arm == "down" else 0.0,
                    opening=opening_for_width(BRICK) if holding else 1.0, holding=holding)
        c = replace(s, robot=r)
        return c if _robot_clear(c) and _gripper_clear(c) else None
    return _try(one)


def _polar(rng: random.Random, s: Scenario, dist: tuple[float, float], bearing: float):
    d, b = rng.uniform(*dist), rng.uniform(-bearing, bearing)
    return _ahead(s.robot, d * math.cos(b), d * math.sin(b))


def _fence(t: BrickSpec, phi: float) -> tuple[ObstacleSpec, ...]:
    """Four bars closing a square ring 0.12 m inside around the brick."""
    inner, wide = 0.06, 0.02
    out = []
    for k in range(4):
        a = phi + k * math.pi / 2
        out.append(ObstacleSpec(f"fence-{k + 1}", "box", _r(t.x + (inner + wide / 2) * math.cos(a)),
                                _r(t.y + (inner + wide / 2) * math.sin(a)), 0.05,
                                theta=_r(_wrap(a + math.pi / 2)),
                                length=2 * (inner + wide), width=wide))
    return tuple(out)


def _blocker(rng: random.Random, s: Scenario, t: BrickSpec) -> ObstacleSpec:
    """A box across the line robot -> target, somewhere in its middle."""
    f = rng.uniform(0.45, 0.6)
    x, y = s.robot.x + f * (t.x - s.robot.x), s.robot.y + f * (t.y - s.robot.y)
    a = math.atan2(t.y - s.robot.y, t.x - s.robot.x) + math.pi / 2
    return ObstacleSpec("blocker", "box", _r(x), _r(y), 0.05, theta=_r(_wrap(a)),
                        length=_r(rng.uniform(0.12, 0.2)), width=0.03)


def _draw_target(rng: random.Random, s: Scenario, color: str, placement: str) -> Scenario | None:
    w, d, r = s.arena.width, s.arena.depth, s.robot

    def one() -> Scenario | None:
        theta = _r(rng.uniform(-math.pi / 2, math.pi / 2))
        if placement == "in-view":
            x, y = _polar(rng, s, IN_VIEW_RANGE, s.camera.hfov / 2)
        elif placement == "behind-obstacle":
            x, y = _polar(rng, s, (0.3, 0.6), math.pi)
        elif placement in ("at-gripper", "in-gripper"):
            (x, y), theta = _ahead(r, GRASP_X), r.theta
        else:
            x, y = rng.uniform(0, w), rng.uniform(0, d)
        t = BrickSpec(color, color, _r(x), _r(y), theta)
        c = replace(s, bricks=(t,))
        extra: tuple[ObstacleSpec, ...] = ()
        if placement == "behind-obstacle":
            extra = (_blocker(rng, c, t),)
        elif placement == "walled-in":
            extra = _fence(t, rng.uniform(0, math.pi / 2))
        fence = tuple(o.name for o in extra) if placement == "walled-in" else ()
        if not (_brick_clear(t, c) and _off_patches(t, c)
                and _robot_clear(c) and _gripper_clear(c)):
            return None
        for o in extra:
            if not _obstacle_ok(o, c, fence):
                return None
            c = replace(c, obstacles=(*c.obstacles, o))
        if placement == "in-view" and not in_view(c):
            return None
        if placement == "out-of-view" and not out_of_view(c):
            return None
        return c
    return _try(one)


def _draw_obstacle(rng: random.Random, s: Scenario, name: str, kind: str) -> Scenario | None:
    fence = tuple(o.name for o in s.obstacles if o.name.startswith("fence-"))

    def one() -> Scenario | None:
        x, y = _r(rng.uniform(0, s.arena.width)), _r(rng.uniform(0, s.arena.depth))
        if kind == "post":
            o = ObstacleSpec(name, "cylinder", x, y, 0.06, radius=_r(rng.uniform(0.02, 0.04)))
        else:
            o = ObstacleSpec(name, "box", x, y, 0.05,
                             theta=_r(rng.uniform(-math.pi / 2, math.pi / 2)),
                             length=_r(rng.uniform(0.1, 0.25)), width=_r(rng.uniform(0.02, 0.04)))
        return replace(s, obstacles=(*s.obstacles, o)) if _obstacle_ok(o, s, fence) else None
    return _try(one)


def _draw_distractor(rng: random.Random, s: Scenario, name: str, color: str) -> Scenario | None:
    def one() -> Scenario | None:
        b = BrickSpec(name, color, _r(rng.uniform(0, s.arena.width)),
                      _r(rng.uniform(0, s.arena.depth)), _r(rng.uniform(-math.pi / 2, math.pi / 2)))
        c = replace(s, bricks=(*s.bricks, b))
        ok = _brick_clear(b, c) and _off_patches(b, c) and _robot_clear(c) and _gripper_clear(c)
        return c if ok else None
    return _try(one)


def _placement_holds(s: Scenario, placement: str) -> bool:
    if placement == "walled-in":
        return not task_reachable(s)  # the one arena that is unreachable on purpose
    if not task_reachable(s):
        return False
    return {"in-view": in_view, "out-of-view": out_of_view, "behind-obstacle": line_blocked}.get(
        placement, lambda _: True)(s)


def _distractor_names(target: str, n: int) -> list[tuple[str, str]]:
    others = [c for c in BRICK_COLORS if c != target]   # the target's colour stays unique
    out, seen = [], {}
    for k in range(n):
        color = others[k % len(others)]
        seen[color] = seen.get(color, 0) + 1
        out.append((color if seen[color] == 1 else f"{color}-{seen[color]}", color))
    return out


def _draw_arena(rng: random.Random, base: Scenario, knobs: Knobs, target: str,
                arm: str) -> Scenario | None:
    s: Scenario | None = base
    for color in PATCH_COLORS:
        s = s and _draw_patch(rng, s, color)
    holding = target if knobs.placement == "in-gripper" else None
    s = s and _draw_robot(rng, s, arm, holding)
    s = s and _draw_target(rng, s, target, knobs.placement)
    free_standing = knobs.obstacles - (knobs.placement == "behind-obstacle")  # blocker drawn
    kinds = [rng.choice(("post", "bar")) for _ in range(free_standing)]
    for k, kind in enumerate(kinds):
        s = s and _draw_obstacle(rng, s, f"{kind}-{k + 1}", kind)
    for name, color in _distractor_names(target, knobs.distractors):
        s = s and _draw_distractor(rng, s, name, color)
    return s if s and _placement_holds(s, knobs.placement) else None


def _describe(s: Scenario, seed: int, index: int, knobs: Knobs) -> str:
    t, r = _target(s), s.robot
    dx, dy = t.x - r.x, t.y - r.y
    bearing = math.degrees(math.atan2(dy, dx) - r.theta)
    bearing = (bearing + 180) % 360 - 180
    others = [b.color for b in s.bricks if b is not t]
    obst = [o.name for o in s.obstacles]
    held = ", holding the target" if r.holding else ""
    return (f"Generated (seed {seed}, #{index}, placement {knobs.placement}): {t.color} brick, "
            f"goal ground {s.task.params['ground']}. Robot at ({r.x:.2f}, {r.y:.2f}) heading "
            f"{math.degrees(r.theta):.0f} deg, arm {'down' if r.arm > 0.5 else 'up'}{held}; target "
            f"{math.hypot(dx, dy):.2f} m away at bearing {bearing:+.0f} deg. Distractors: "
            f"{', '.join(others) or 'none'}. Obstacles: {', '.join(obst) or 'none'}.")


def draw_scenario(seed: int, index: int, knobs: Knobs = Knobs()) -> Scenario:
    """The index-th arena of this seed; it does not depend on how many are drawn."""
    knobs.check()
    rng = random.Random(f"nad-sim-generate/{seed}/{index}")
    target = rng.choice(BRICK_COLORS) if knobs.target == "random" else knobs.target
    ground = rng.choice(PATCH_COLORS) if knobs.ground == "random" else knobs.ground
    arm = {"at-gripper": "down", "in-gripper": "up"}.get(knobs.placement, knobs.arm or "down")
    arm = rng.choice(("up", "down")) if arm == "random" else arm
    name = f"gen-{seed}-{index:04d}"
    base = Scenario(name=name, seed=rng.randrange(2**32), camera=CameraSpec(tilt=TILT),
                    task=TaskSpec(params={"object": target, "ground": ground}))
    for _ in range(ARENA_TRIES):
        s = _draw_arena(rng, base, knobs, target, arm)
        if s is not None:
            return replace(s, description=_describe(s, seed, index, knobs))
    raise GenerateError(f"{name}: no valid arena in {ARENA_TRIES} attempts with {knobs.obstacles} "
                        f"obstacle(s), {knobs.distractors} distractor(s) and placement "
                        f"{knobs.placement}; try fewer obstacles or distractors")


# ---- TOML ----------------------------------------------------------------------------------
def _value(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string of ASCII is a valid TOML basic string
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def _table(header: str, fields: dict) -> str:
    lines = "".join(f"{k} = {_value(v)}\n" for k, v in fields.items() if v is not None)
    return f"\n{header}\n{lines}"


def scenario_toml(s: Scenario) -> str:
    """The scenario file text (only what a generated arena sets; the rest keeps its defaults)."""
    r, a = s.robot, s.arena
    top = (("name", s.name), ("description", s.description), ("seed", s.seed))
    out = "".join(f"{k} = {_value(v)}\n" for k, v in top)
    out += _table("[task]", {"goal": s.task.goal, "params": s.task.params})
    out += _table("[arena]", {"width": a.width, "depth": a.depth, "wall_height": a.wall_height})
    out += _table("[robot]", {"x": r.x, "y": r.y, "theta": r.theta, "arm": r.arm,
                              "opening": r.opening, "holding": r.holding})
    out += _table("[camera]", {"tilt": s.camera.tilt})
    for p in s.patches:
        (x0, y0), (x1, y1) = p.polygon[0], p.polygon[2]
        out += _table("[[patches]]", {"name": p.name, "color": p.color, "rect": [x0, y0, x1, y1]})
    for o in s.obstacles:
        shape = ({"radius": o.radius} if o.shape == "cylinder"
                 else {"length": o.length, "width": o.width, "theta": o.theta})
        out += _table("[[obstacles]]", {"name": o.name, "shape": o.shape, "x": o.x, "y": o.y,
                                        **shape, "height": o.height})
    for b in s.bricks:
        out += _table("[[bricks]]", {"name": b.name, "color": b.color, "x": b.x, "y": b.y,
                                     "theta": b.theta})
    return out


def generate_one(seed: int, index: int, knobs: Knobs = Knobs()) -> Generated:
    """Draw, write as TOML, parse it back and build the World (which refuses overlaps)."""
    from sim.world import World  # pymunk: only when really generating

    text = scenario_toml(draw_scenario(seed, index, knobs))
    file_name = f"gen-{seed}-{index:04d}.toml"
    scenario = parse_scenario(tomllib.loads(text), file_name)
    World(scenario)
    return Generated(file_name, text, scenario)


def generate(seed: int, count: int, knobs: Knobs = Knobs()) -> list[Generated]:
    return [generate_one(seed, i, knobs) for i in range(count)]


def write_scenarios(out_dir: str | Path, seed: int, count: int, knobs: Knobs = Knobs(),
                    progress: Callable[[int, Path, Generated], None] | None = None) -> list[Path]:
    """Generate and write gen-<seed>-<index>.toml files into out_dir (created if missing)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(count):
        g = generate_one(seed, i, knobs)
        path = out / g.file_name
        path.write_text(g.text, encoding="utf-8")
        paths.append(path)
        if progress is not None:
            progress(i, path, g)
    return paths
