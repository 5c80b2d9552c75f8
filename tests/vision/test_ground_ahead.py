"""Vision's "ahead": the ground patch covers the floor strip straight ahead of the gripper."""

from __future__ import annotations

import pytest

from nad.services.vision.core import VisionCore
from nad.sim.world import Commands, World

ARENA = """
name = "ahead"
[robot]
x = {x}
y = 0.5
theta = 0.0
arm = {arm}
opening = 1.0
{holding}
[camera]
tilt = 0.45
[[patches]]
name = "lightblue"
color = "lightblue"
rect = [0.50, {y0}, 0.75, {y1}]
[[bricks]]
name = "blue"
color = "blue"
x = 0.9
y = 0.9
[[bricks]]
name = "red"
color = "red"
x = {bx}
y = 0.5
"""


def _ahead(tmp_path, x, y0=0.375, y1=0.625, arm=1.0, holding="", bx=0.1):
    path = tmp_path / "ahead.toml"
    path.write_text(ARENA.format(x=x, y0=y0, y1=y1, arm=arm, holding=holding, bx=bx))
    world = World.from_scenario(str(path))
    image, model = world.camera()
    det = next(
        d for d in VisionCore().process(image, model, "red", "lightblue") if d.color == "lightblue"
    )
    return det


@pytest.mark.parametrize(
    "x, expected",
    [
        (0.30, False),  # the patch starts 0.20 m ahead: seen, but not yet ahead of the gripper
        (0.39, True),  # its edge 0.11 m ahead: the strip at 0.13 m is on it
        (0.60, True),  # the robot is on the patch
    ],
)
def test_ahead_when_the_strip_in_front_of_the_gripper_is_ground(tmp_path, x, expected):
    det = _ahead(tmp_path, x)
    assert det.visible and det.ahead is expected


def test_not_ahead_when_the_patch_only_touches_the_strip_at_one_side(tmp_path):
    # The patch's edge runs along the robot's path 5 mm left of its axis: half the strip is off.
    det = _ahead(tmp_path, 0.6, y0=0.495, y1=0.745)
    assert det.visible and not det.ahead


def test_ahead_also_with_a_brick_held_low_in_front_of_the_gripper(tmp_path):
    # A brick between the lowered fingers hides the floor right in front; the strip lies beyond.
    det = _ahead(tmp_path, 0.60, bx=0.66)
    assert det.ahead


def test_a_brick_is_never_ahead(tmp_path):
    green = next(
        d
        for d in VisionCore().process(*World.from_scenario("task1a").camera(), "green", "lightblue")
        if d.color == "green"
    )
    assert green.visible and not green.ahead


def _under(tmp_path, x, y0=0.375, y1=0.625, realism=None, frames=1):
    """The ground's detection with the red brick pushed at the grasp point (0.06 m ahead)."""
    path = tmp_path / "under.toml"
    path.write_text(ARENA.format(x=x, y0=y0, y1=y1, arm=1.0, holding="", bx=x + 0.06))
    world = World.from_scenario(str(path), realism)
    core = VisionCore()
    for _ in range(frames):
        image, model = world.camera()
        dets = core.process(image, model, "red", "lightblue")
        world.step(Commands(), 0.045)  # standing still: a new frame (new noise), same scene
    return next(d for d in dets if d.color == "lightblue")


def test_under_a_pushed_brick_near_the_patchs_far_edge(tmp_path):
    # The patch ends 1.75 cm beyond the brick (a wall past it): the strip ahead is floor, but the
    # patch flanks the brick on the image's bottom row, so the floor under it is ground.
    det = _under(tmp_path, 0.66)
    assert det.visible and not det.ahead and det.under


def test_not_under_when_the_patch_is_on_one_side_of_the_brick_only(tmp_path):
    # The patch's edge runs along the robot's axis: floor on the brick's left, ground on its right.
    det = _under(tmp_path, 0.60, y0=0.375, y1=0.5)
    assert det.visible and not det.under


def test_not_under_when_the_patch_ends_before_the_brick(tmp_path):
    # The bottom row (7.4 cm ahead) lies beyond the patch's edge at 7 cm: the brick is outside.
    det = _under(tmp_path, 0.68)
    assert not det.under


def test_under_on_harsh_camera_frames(tmp_path):
    det = _under(tmp_path, 0.66, realism="harsh", frames=6)
    assert det.visible and det.under


def test_no_ground_is_under_a_brick_off_the_bottom_row(tmp_path):
    det = _ahead(tmp_path, 0.60)  # the red brick lies far behind, the robot on the patch
    assert det.visible and det.ahead and not det.under
