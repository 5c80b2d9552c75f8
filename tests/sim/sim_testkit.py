"""Helpers for the simulator tests: small worlds built from dictionaries."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from nad.bus_schemas.robot import CONTROL_TICK
from nad.sim.scenario import parse_scenario
from nad.sim.world import Commands, World

QUIET_IR = {"noise": 0.0, "background_noise": 0.0, "background": [30, 30]}


def make_world(
    robot=None, bricks=(), obstacles=(), patches=(), ir=None, camera=None, seed=0, **extra
) -> World:
    data = {
        "seed": seed,
        "robot": {"x": 0.5, "y": 0.5, "theta": 0.0, **(robot or {})},
        "bricks": list(bricks),
        "obstacles": list(obstacles),
        "patches": list(patches),
        "ir": {**QUIET_IR, **(ir or {})},
        **extra,
    }
    if camera is not None:
        data["camera"] = camera
    return World(parse_scenario(data, "test.toml"))


def run(world: World, commands: Commands, seconds: float, dt: float = 0.01) -> None:
    for _ in range(round(seconds / dt)):
        world.step(commands, dt)


def brick(name="b", color="green", x=0.6, y=0.5, **kw) -> dict:
    return {"name": name, "color": color, "x": x, "y": y, **kw}


def robot_frame(world: World, name: str) -> tuple[float, float]:
    pose = world.robot_pose()
    bx, by, _ = world.brick(name).pose
    dx, dy = bx - pose.x, by - pose.y
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return c * dx + s * dy, -s * dx + c * dy


def color_mask(image: np.ndarray, hue: int, min_sat: int = 150) -> np.ndarray:
    """Pixels of a saturated colour with OpenCV hue near ``hue`` (0-179)."""
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV).astype(int)
    dh = np.abs(hsv[..., 0] - hue)
    dh = np.minimum(dh, 180 - dh)
    return (dh <= 8) & (hsv[..., 1] >= min_sat)


HUE = {"red": 0, "green": 60, "blue": 115}


def scripted_ticks(world: World, script: list[tuple[Commands, int]]) -> Iterator[None]:
    """Steps ``world`` one control tick at a time through ``script`` ((commands, ticks) pairs),
    yielding after each step."""
    for command, ticks in script:
        for _ in range(ticks):
            world.step(command, CONTROL_TICK)
            yield


def readings(world: World) -> tuple:
    """The ground truth and the sensor readings a determinism check compares, one tick's."""
    pose, bricks, grasped = world.truth()
    proximity = tuple(world.proximity()[0])
    return (pose, tuple(bricks), grasped, proximity, world.odometry(), world.encoder_pulses())


def write_bad(tmp_path: Path, text: str) -> Path:
    """``text`` as the file bad.toml under ``tmp_path``, for a test of what is refused."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path
