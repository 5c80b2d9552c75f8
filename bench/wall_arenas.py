"""Write arenas whose target lies against a wall, in a corner or beside an obstacle.

    python bench/wall_arenas.py --seed 600 --count 30 --out runs/walls          # 1 m x 1 m
    python bench/wall_arenas.py --seed 600 --count 30 --width 2.0 --depth 1.5 --obstacles 3 \
        --distractors 3 --out runs/walls-large
    nad eval runs/walls --goal push --jobs 1

``nad sim generate`` keeps every brick's centre 8 cm from walls and obstacles (the fingers fit
around it); here each arena is one of the generator's, with its target moved to touch (0-1 cm
gap) a wall (index % 3 == 0), a corner (1) or an obstacle (2; a wall when the arena has none),
then checked as the generator checks (nothing overlapping, the robot's start clear, the task
reachable by the robot's disc). The same seed and options give the same files.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

from nad.sim.generate import Knobs, draw_scenario, scenario_toml
from nad.sim.layout import (
    _dist_all,
    _dist_obstacle,
    gripper_clear,
    off_patches,
    robot_clear,
    target_brick,
    task_reachable,
)
from nad.sim.scenario import BrickSpec, Scenario, parse_scenario

KINDS = ("wall", "corner", "post")
HALF = 0.0125  # half a brick's side
GAP = (0.001, 0.01)  # m between the brick and what it lies against
CORNER_CLEAR = 0.15  # m: a wall brick this far from the corners (those are the corner kind)


def _at_wall(rng: random.Random, s: Scenario, corner: bool) -> tuple[float, float, float]:
    w, d = s.arena.width, s.arena.depth
    near = HALF + rng.uniform(*GAP)
    if corner:
        x = near if rng.random() < 0.5 else w - near
        y = HALF + rng.uniform(*GAP)
        y = y if rng.random() < 0.5 else d - y
        return x, y, 0.0
    wall = rng.randrange(4)
    if wall in (0, 1):  # bottom / top
        x = rng.uniform(CORNER_CLEAR, w - CORNER_CLEAR)
        return x, near if wall == 0 else d - near, 0.0
    y = rng.uniform(CORNER_CLEAR, d - CORNER_CLEAR)
    return near if wall == 2 else w - near, y, 0.0


def _beside_obstacle(rng: random.Random, s: Scenario) -> tuple[float, float, float] | None:
    posts = [o for o in s.obstacles if not o.name.startswith("fence-")]
    if not posts:
        return None
    o = rng.choice(posts)
    phi = rng.uniform(-math.pi, math.pi)
    theta = rng.uniform(-math.pi / 2, math.pi / 2)
    # walk out from the obstacle's centre until the brick's corners clear it by the gap
    gap = rng.uniform(*GAP)
    for k in range(200):
        r = 0.005 * k
        x, y = o.x + r * math.cos(phi), o.y + r * math.sin(phi)
        if float(_dist_obstacle(x, y, o)) >= HALF * math.sqrt(2) + gap:
            return x, y, theta
    return None


def _placed(rng: random.Random, s: Scenario, kind: str) -> Scenario | None:
    spot = _beside_obstacle(rng, s) if kind == "post" else None
    if spot is None:
        spot = _at_wall(rng, s, kind == "corner")
    t = target_brick(s)
    moved = BrickSpec(t.name, t.color, round(spot[0], 4), round(spot[1], 4), round(spot[2], 4))
    bricks = tuple(moved if b.name == t.name else b for b in s.bricks)
    c = replace(s, bricks=bricks, description=f"{s.description} Target moved: {kind}.")
    # the other bricks and obstacles (not the one it touches) keep the fingers' room
    others = replace(c, obstacles=()) if kind == "post" else c
    room = float(_dist_all(moved.x, moved.y, others, skip=(moved.name,)))
    if kind != "post" and room < HALF:
        return None
    if kind == "post" and room < 0.05:
        return None
    for o in c.obstacles if kind != "post" else ():
        if float(_dist_obstacle(moved.x, moved.y, o)) < 0.06:
            return None
    if not (off_patches(moved, c) and robot_clear(c) and gripper_clear(c)):
        return None
    return c if task_reachable(c) else None


def wall_arena(seed: int, index: int, knobs: Knobs) -> tuple[str, str]:
    """The index-th arena of this seed with its target moved (file name, TOML text)."""
    from nad.sim.world import World

    rng = random.Random(f"nad-bench-walls/{seed}/{index}")
    kind = KINDS[index % 3]
    for attempt in range(400):
        base = draw_scenario(seed, index * 1000 + attempt, knobs)
        s = _placed(rng, base, kind)
        if s is None:
            continue
        name = f"wall-{seed}-{index:04d}"
        s = replace(s, name=name)
        text = scenario_toml(s)
        World(parse_scenario(tomllib.loads(text), name))
        return f"{name}.toml", text
    raise SystemExit(f"arena {index}: no valid {kind} placement in 400 attempts")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--count", type=int, default=30)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--width", type=float, default=1.0)
    p.add_argument("--depth", type=float, default=1.0)
    p.add_argument("--obstacles", type=int, default=1)
    p.add_argument("--distractors", type=int, default=2)
    a = p.parse_args()
    knobs = Knobs(obstacles=a.obstacles, distractors=a.distractors, width=a.width, depth=a.depth)
    a.out.mkdir(parents=True, exist_ok=True)
    for i in range(a.count):
        name, text = wall_arena(a.seed, i, knobs)
        (a.out / name).write_text(text)
        print(f"{i + 1}/{a.count} {a.out / name}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
