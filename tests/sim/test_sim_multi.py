"""Several robots in one arena: ``[[robots]]`` scenarios, robots that see and bump into each
other, and a world of two that is as deterministic as a world of one."""

from __future__ import annotations

import numpy as np
import pytest

from nad.sim.colors import BGR
from nad.sim.render import top_down
from nad.sim.scenario import ScenarioError, load_scenario, parse_scenario
from nad.sim.world import Commands, World


def _two(r1: dict, r2: dict, **extra) -> dict:
    return {"robots": [{"name": "r1", **r1}, {"name": "r2", **r2}], **extra}


def test_the_duo_scenario_names_two_robots_each_with_its_own_task():
    s = load_scenario("duo")
    assert s.robot_names == ("r1", "r2") and s.robot is s.robots[0]
    assert s.task_of("r1").params == {"object": "green", "ground": "lightblue"}
    assert s.task_of("r2").params == {"object": "blue", "ground": "lightyellow"}
    assert (
        load_scenario("task1a").robot_names == ()
        and load_scenario("task1a").task_of(None).goal == "deliver"
    )


@pytest.mark.parametrize(
    "data, words",
    [
        ({"robot": {}, "robots": [{"name": "r1"}]}, "either one [robot] table or [[robots]]"),
        ({"robots": [{"name": "r1"}, {"name": "r1", "x": 0.8}]}, "'r1' is used twice"),
        ({"robots": [{"name": "a/b"}]}, "[robots #1] field 'name': must be a robot name"),
        ({"robots": [{"x": 0.3}]}, "[robots #1] field 'name': missing"),
        (_two({"x": 0.2}, {"x": 2.5}), "[robots #2] field 'x': must lie in"),
        (
            _two(
                {"holding": "g"},
                {"x": 0.8, "holding": "g"},
                bricks=[{"name": "g", "color": "green", "x": 0, "y": 0}],
            ),
            "brick 'g' is held by two robots",
        ),
        (
            _two({"holding": "nope"}, {"x": 0.8}),
            "[robots #1] field 'holding': no brick named 'nope'",
        ),
    ],
)
def test_bad_robot_lists_fail_naming_the_field(data, words):
    with pytest.raises(ScenarioError) as err:
        World(parse_scenario(data, "s.toml"))
    assert words in str(err.value) and "s.toml" in str(err.value)


def test_two_robots_placed_on_each_other_are_refused():
    with pytest.raises(
        ScenarioError, match="robot 'r2' .* overlaps robot 'r1'|robot 'r1' .* overlaps robot 'r2'"
    ):
        World(parse_scenario(_two({"x": 0.5}, {"x": 0.55}), "s.toml"))


def test_a_robot_sees_the_other_on_its_ir_and_camera_and_they_collide():
    near = World(
        parse_scenario(
            _two({"x": 0.3, "y": 0.5}, {"x": 0.40, "y": 0.5, "theta": 3.14159}), "s.toml"
        )
    )
    alone = World(parse_scenario({"robot": {"x": 0.3, "y": 0.5}}, "s.toml"))
    front = (2, 3)  # the sensors at +-10 degrees
    assert min(near.proximity("r1")[0][i] for i in front) > 3 * max(
        alone.proximity()[0][i] for i in front
    )
    assert min(near.proximity("r2")[0][i] for i in front) > 200  # and r2 sees r1 the same way
    image, _ = near.camera("r1")
    robot_px = np.all(np.abs(image.astype(int) - BGR["robot"]) <= 12, axis=2).sum()
    assert robot_px > 200 and not np.array_equal(image, alone.camera()[0])
    for _ in range(60):  # both drive at each other: they push, they never pass through
        near.step({"r1": Commands(0.1, 0.1), "r2": Commands(0.1, 0.1)}, 0.045)
    a, b = near.robot_pose("r1"), near.robot_pose("r2")
    assert b.x - a.x >= 2 * 0.035 - 0.002
    assert near.contacts("r1") >= 1 and near.contacts("r2") >= 1
    picture = top_down(
        near,
        scale=200,
        trajectory={"r1": [(0.3, 0.5), (a.x, a.y)], "r2": [(0.40, 0.5), (b.x, b.y)]},
    )
    assert picture.shape[0] > 0


def _run_duo():
    w = World.from_scenario("duo")
    log = []
    for i in range(120):
        w.step(
            {
                "r1": Commands(0.06, 0.08, arm=0.0 if i > 60 else None),
                "r2": Commands(0.08, 0.05, gripper="close" if i > 30 else None),
            },
            0.045,
        )
        log.append(
            [(w.truth(n), tuple(w.proximity(n)[0]), w.gripper(n), w.odometry(n)) for n in w.names]
        )
    return log, w.camera("r1")[0], w.camera("r2")[0]


def test_a_world_of_two_robots_is_deterministic_and_each_robot_goes_its_own_way():
    (log_a, *images_a), (log_b, *images_b) = _run_duo(), _run_duo()
    assert log_a == log_b
    assert all(np.array_equal(x, y) for x, y in zip(images_a, images_b, strict=True))
    first, last = log_a[0], log_a[-1]
    assert first[0][0][0] != last[0][0][0] and first[1][0][0] != last[1][0][0]  # both moved
    assert first[0][1] != first[1][1] or first[0][3] != first[1][3]  # own IR noise / odometry
