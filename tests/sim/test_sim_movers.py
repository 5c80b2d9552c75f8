"""Scripted bodies (``[[movers]]``): the path, its checks, and a body that moves, pushes, is
seen by the IR and the camera, deterministically."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nad.sim.scenario import ScenarioError, load_scenario, parse_scenario
from nad.sim.world import Commands, World
from tests.sim.sim_testkit import make_world, run

BOX = {"shape": "box", "length": 0.04, "width": 0.10, "height": 0.08}


def _mover(path, **extra):
    return {"name": "box", **BOX, "path": path, **extra}


def test_the_path_is_linear_between_waypoints_and_held_before_and_after():
    s = parse_scenario(
        {"movers": [_mover([[1.0, 0.2, 0.2], [3.0, 0.6, 0.4], [4.0, 0.6, 0.8]])]}, "t.toml"
    )
    m = s.movers[0]
    assert m.position(0.0) == (0.2, 0.2) and m.position(1.0) == (0.2, 0.2)
    assert m.position(2.0) == pytest.approx((0.4, 0.3))
    assert m.position(3.5) == pytest.approx((0.6, 0.6))
    assert m.position(9.0) == (0.6, 0.8)


@pytest.mark.parametrize(
    "mover, field",
    [
        (_mover([[0.0, 0.2, 0.2], [0.0, 0.3, 0.2]]), "path"),  # times not increasing
        (_mover([[0.0, 0.2, 0.2], [1.0, 1.3, 0.2]]), "path"),  # outside the 1 m arena
        (_mover([]), "path"),  # no waypoint
        ({"shape": "box", "width": 0.1, "path": [[0.0, 0.2, 0.2]]}, "length"),
        ({"shape": "cylinder", "radius": 0.03, "width": 0.1, "path": [[0, 0.2, 0.2]]}, "width"),
        (_mover([[0.0, 0.2, 0.2]], speed=1.0), "speed"),  # unknown field
    ],
)
def test_a_bad_mover_names_its_field(mover, field):
    with pytest.raises(ScenarioError, match=rf"movers #1\]? field '{field}'"):
        parse_scenario({"movers": [mover]}, "t.toml")


def test_a_mover_overlapping_the_robot_at_the_start_is_refused():
    with pytest.raises(ScenarioError, match="overlaps mover 'box'"):
        make_world(movers=[_mover([[0.0, 0.55, 0.5]])])


def test_the_body_follows_its_path_and_pushes_the_robot_aside():
    path = [[0.0, 0.5, 0.15], [4.0, 0.5, 0.85]]  # straight through the robot at (0.5, 0.5)
    world = make_world(movers=[_mover(path)])
    spec = world.scenario.movers[0]
    pushed = False
    for _ in range(200):
        world.step(Commands(), 0.02)
        x, y = world.movers.poses()["box"]
        assert (x, y) == pytest.approx(spec.position(world.time), abs=1e-9)
        pushed |= abs(world.robot_pose().x - 0.5) > 0.02 or abs(world.robot_pose().y - 0.5) > 0.02
    assert pushed  # nothing stops a scripted body: the robot is shoved out of its way


def test_the_ir_and_the_camera_see_the_mover():
    # the box comes to 4 cm ahead of the robot (its front IR sensors) and stays
    path = [[0.0, 0.5, 0.2], [2.0, 0.5, 0.2], [3.0, 0.59, 0.5]]
    world = make_world(movers=[_mover(path)], camera={"tilt": 0.45})
    before_ir = world.proximity()[0]
    before = world.camera()[0]
    run(world, Commands(), 3.5)
    after_ir = world.proximity()[0]
    after = world.camera()[0]
    assert max(after_ir) > max(before_ir) + 150
    changed = np.abs(after.astype(int) - before.astype(int)).max(axis=2) > 10
    assert changed.mean() > 0.3  # the box 6 cm ahead fills much of the view
    saturation = cv2.cvtColor(after, cv2.COLOR_BGR2HSV)[..., 1]
    assert np.median(saturation[changed]) < 40  # obstacle grey, never taken for a brick


def test_a_world_with_a_mover_is_deterministic():
    def trace() -> list:
        world = World(load_scenario("occluded"))
        out = []
        for k in range(120):
            world.step(Commands(left=0.08, right=0.1), 0.045)
            out.append((world.robot_pose(), world.movers.poses(), world.proximity()[0]))
            if k % 20 == 0:
                out.append(world.camera()[0].tobytes())
        return out

    assert trace() == trace()


def test_the_top_down_picture_draws_a_mover_where_it_is_now():
    from nad.sim.colors import BGR
    from nad.sim.render import top_down

    world = make_world(movers=[_mover([[0.0, 0.2, 0.2], [1.0, 0.8, 0.2]])])

    def at(image, x, y):  # the pixel of an arena point at scale 200 (24 px margin)
        return tuple(int(c) for c in image[24 + round((1 - y) * 200), 24 + round(x * 200)])

    before = top_down(world, scale=200, camera_view_area=False)
    run(world, Commands(), 1.5)
    after = top_down(world, scale=200, camera_view_area=False)
    assert at(before, 0.2, 0.2) == BGR["obstacle"] != at(before, 0.8, 0.2)
    assert at(after, 0.8, 0.2) == BGR["obstacle"] != at(after, 0.2, 0.2)
