"""Frames of a user showing the camera each colour in turn, rendered by the simulator's camera
under the world's realism (lighting and camera effects as the robot's camera gets them).

First plain floor (a pose whose view holds no brick or patch), then each brick held in front of
the camera at that same pose (the brick drawn ``BRICK_AHEAD`` ahead of it, turned by a drawn
angle), then the camera over each ground patch (a pose just outside it, facing its middle).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np

from nad.bus_schemas.robot import CONTROL_TICK
from nad.sim.colors import BGR, BRICK_COLORS, PATCH_COLORS
from nad.sim.world import World

BRICK_AHEAD = (0.12, 0.4)  # m: a brick held this far ahead of the camera, near and far (drawn)
PATCH_BACK = (0.02, 0.08)  # m: the robot stands this far back from a patch's edge (drawn)


@dataclass
class ShowFrames:
    """One showing: the floor frame, and per colour its frames (as delivered, BGR), with
    the ideal render of each (the truth: flat colours)."""

    floor: np.ndarray
    shown: list[tuple[str, np.ndarray]]
    ideal_floor: np.ndarray
    ideal: list[np.ndarray]


def _deliver(world: World, image: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    if world.lighting.active:
        image = world.lighting.apply(image, *world.cam.pose(*pose))
    effects = world.units[0].effects
    return effects.apply(image, CONTROL_TICK, 0.0) if effects.active else image


def _plain_floor_pose(world: World, rng: random.Random) -> tuple[float, float, float]:
    """A pose inside the arena whose ideal view holds plain floor in its lower two thirds and
    nothing coloured (no brick, no patch) anywhere."""
    xs, ys = world.arena.corners[:, 0], world.arena.corners[:, 1]
    floor = np.array(BGR["floor"], np.uint8)
    bricks = world.visible_bricks()
    colours = np.array([BGR[c] for c in (*BRICK_COLORS, *PATCH_COLORS)], np.int16)
    for _ in range(2000):
        pose = (
            rng.uniform(xs.min() + 0.1, xs.max() - 0.1),
            rng.uniform(ys.min() + 0.1, ys.max() - 0.1),
            rng.uniform(-math.pi, math.pi),
        )
        image = world.cam.render(*pose, bricks)
        lower = image[image.shape[0] // 3 :]
        coloured = np.all(np.abs(image[:, :, None].astype(np.int16) - colours) < 60, axis=3)
        if np.all(lower == floor, axis=2).mean() > 0.99 and not coloured.any():
            return pose
    raise ValueError("no pose with plain floor in view")


def show_frames(world: World, rng: random.Random, per_color: int = 1) -> ShowFrames:
    """The frames of one showing of every brick colour and patch colour of ``world``."""
    pose = _plain_floor_pose(world, rng)
    ideal_floor = world.cam.render(*pose, [])
    floor = _deliver(world, ideal_floor, pose)
    shown: list[tuple[str, np.ndarray]] = []
    ideal: list[np.ndarray] = []
    x, y, theta = pose
    bricks = {b.color: b.size for b in world.bricks}
    for color, size in bricks.items():
        for _ in range(per_color):
            d, turn = rng.uniform(*BRICK_AHEAD), rng.uniform(-0.6, 0.6)
            side = rng.uniform(-0.02, 0.02)
            bx = x + d * math.cos(theta) - side * math.sin(theta)
            by = y + d * math.sin(theta) + side * math.cos(theta)
            view = ("held", bx, by, theta + turn, size, color)
            ideal.append(world.cam.render(x, y, theta, [view]))
            shown.append((color, _deliver(world, ideal[-1], pose)))
    patches = {p.color: p for p in world.arena.patches}
    for color, patch in patches.items():
        cx, cy = np.mean(patch.polygon, axis=0)
        radius = float(np.max(np.linalg.norm(patch.polygon - (cx, cy), axis=1)))
        for _ in range(per_color):
            a = rng.uniform(-math.pi, math.pi)
            d = 0.6 * radius + rng.uniform(*PATCH_BACK)
            p = (cx + d * math.cos(a), cy + d * math.sin(a), a + math.pi + rng.uniform(-0.2, 0.2))
            ideal.append(world.cam.render(*p, []))
            shown.append((color, _deliver(world, ideal[-1], p)))
    return ShowFrames(floor, shown, ideal_floor, ideal)
