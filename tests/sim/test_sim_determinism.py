"""Same scenario + same commands => identical ground truth and sensor readings."""

from __future__ import annotations

import numpy as np

from nad.sim.world import Commands, World
from tests.sim.sim_testkit import readings, scripted_ticks

SCRIPT = [
    (Commands(0.06, 0.08, arm=0.0), 40),
    (Commands(-0.05, 0.05), 20),
    (Commands(0.1, 0.1, arm=1.0), 40),
    (Commands(0.0, 0.0, gripper="close"), 20),
    (Commands(0.05, -0.02, arm=0.0), 40),
]


def _run(name: str):
    w = World.from_scenario(name)
    log = [(*readings(w), w.gripper()) for _ in scripted_ticks(w, SCRIPT)]
    return log, w.camera()[0]


def test_two_runs_are_identical():
    (log_a, image_a), (log_b, image_b) = _run("task2a"), _run("task2a")
    assert log_a == log_b
    assert np.array_equal(image_a, image_b)
    # and the run actually did something
    assert log_a[0][0] != log_a[-1][0]
