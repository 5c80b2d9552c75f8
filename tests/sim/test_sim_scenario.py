"""Scenario files: the shipped tasks and clear errors for bad files."""

from __future__ import annotations

import math

import pytest

from nad.sim import layers
from nad.sim.scenario import ScenarioError, available_scenarios, load_scenario, parse_scenario
from nad.sim.world import World
from tests.sim.sim_testkit import HUE, color_mask, robot_frame, write_bad

TASKS = ("task1a", "task1b", "task2a", "task2b")
TARGET = {
    "task1a": ("green", "lightblue"),
    "task1b": ("green", "lightblue"),
    "task2a": ("blue", "lightyellow"),
    "task2b": ("blue", "lightyellow"),
}


def test_the_four_paper_tasks_are_shipped():
    assert set(TASKS) <= set(available_scenarios())


@pytest.mark.parametrize("name", TASKS)
def test_task_layout_matches_the_paper(name):
    s = load_scenario(name)
    target, ground = TARGET[name]
    colors = [b.color for b in s.bricks]
    assert target in colors and len(set(colors)) >= 2  # a distractor of another colour
    assert {p.color for p in s.patches} == {"lightgreen", "lightblue", "lightyellow"}
    for p in s.patches:
        xs, ys = [q[0] for q in p.polygon], [q[1] for q in p.polygon]
        assert 0.2 <= max(xs) - min(xs) <= 0.3 and 0.2 <= max(ys) - min(ys) <= 0.3
    assert len(s.obstacles) >= 1
    t = next(b for b in s.bricks if b.color == target)
    assert 0.3 <= math.hypot(t.x - s.robot.x, t.y - s.robot.y) <= 0.5
    # no obstacle on the straight path from the robot to the target
    w = World(s)
    hit = w.space.segment_query_first((s.robot.x, s.robot.y), (t.x, t.y), 0.03, layers.IR_QUERY)
    assert hit is None or hit.shape.body is w.brick(t.name).body


def test_initial_robot_states_follow_the_task_variations():
    a, b = World.from_scenario("task1a"), World.from_scenario("task1b")
    assert a.gripper() == (1.0, 1.0, False) and a.truth()[2] is None  # arm down, empty, open
    arm, opening, present = b.gripper()
    assert arm == 0.0 and 0.1 < opening < 0.9 and present  # red brick held, arm up
    assert b.truth()[2] == "red" and robot_frame(b, "red") == pytest.approx((0.06, 0.0))
    assert World.from_scenario("task2a").gripper()[0] == 1.0
    assert World.from_scenario("task2b").gripper()[0] == 0.0


def test_the_target_is_in_view_at_the_start_of_some_tasks_and_not_others():
    visible = {}
    for name in TASKS:
        image, _ = World.from_scenario(name).camera()
        visible[name] = bool(color_mask(image, HUE[TARGET[name][0]]).sum() > 10)
    assert visible["task1a"] and visible["task2a"]
    assert not visible["task1b"]


@pytest.mark.parametrize(
    "text, words",
    [
        (
            "[robot]\nx = 0.5\nspeed = 3\n",
            ["bad.toml", "[robot]", "'speed'", "unknown field", "allowed:", "max_speed"],
        ),
        ("colour = 1\n", ["bad.toml", "'colour'", "allowed:", "bricks"]),
        (
            '[[bricks]]\nname = "a"\ncolor = "purple"\nx = 0.5\ny = 0.5\n',
            ["[bricks #1]", "'color'", "red, green, blue"],
        ),
        (
            '[[bricks]]\nname = "a"\ncolor = "red"\nx = "left"\ny = 0.5\n',
            ["[bricks #1]", "'x'", "finite number"],
        ),
        ('[[bricks]]\nname = "a"\ncolor = "red"\nx = 1.5\ny = 0.5\n', ["'x'", "inside the arena"]),
        ('[[bricks]]\ncolor = "red"\nx = 0.5\ny = 0.5\n', ["'name'", "missing"]),
        ("[robot]\narm = 2.0\n", ["[robot]", "'arm'", "<= 1.0"]),
        ('[robot]\nholding = "ghost"\n', ["'holding'", "ghost", "no brick"]),
        ('[[patches]]\ncolor = "lightblue"\n', ["[patches #1]", "rect", "polygon"]),
        (
            '[[patches]]\ncolor = "blue"\nrect = [0, 0, 0.2, 0.2]\n',
            ["'color'", "lightgreen, lightblue, lightyellow"],
        ),
        (
            '[[obstacles]]\nshape = "cylinder"\nx = 0.5\ny = 0.5\nradius = 0.02\nlength = 0.1\n',
            ["'length'", "box"],
        ),
        ('[[obstacles]]\nshape = "cone"\nx = 0.5\ny = 0.5\n', ["'shape'", "box, cylinder"]),
        ("[ir]\nrays = 4\n", ["[ir]", "'rays'", "odd"]),
        ("[camera]\nimage_width = 0\n", ["[camera]", "'image_width'", "integer"]),
        ("seed = -1\n", ["'seed'", "integer"]),
        ("bricks = 3\n", ["'bricks'", "array of tables"]),
        (
            '[[bricks]]\nname = "a"\ncolor = "red"\nx = 0.5\ny = 0.5\n[[bricks]]\nname = "a"\ncolor = "red"\nx = 0.6\ny = 0.5\n',
            ["'name'", "'a'", "twice"],
        ),
        ("[robot\n", ["bad.toml", "not valid TOML"]),
    ],
)
def test_bad_scenarios_fail_with_a_clear_error(tmp_path, text, words):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write_bad(tmp_path, text))
    for word in words:
        assert word in str(info.value), str(info.value)


def test_a_missing_scenario_names_the_shipped_ones():
    with pytest.raises(ScenarioError, match="task1a"):
        load_scenario("no_such_task")


def test_a_minimal_file_gets_the_documented_defaults(tmp_path):
    s = load_scenario(write_bad(tmp_path, 'name = "empty"\n'))
    assert s.name == "empty" and s.bricks == () and s.robot.x == 0.5
    assert s.camera.tilt == 0.61 and s.camera.image_width == 160 and s.arena.width == 1.0


@pytest.mark.parametrize(
    "data, words",
    [
        (
            {"bricks": [{"name": "a", "color": "red", "x": 0.51, "y": 0.5}]},
            ["the robot", "brick 'a'", "overlaps"],
        ),
        (
            {
                "bricks": [
                    {"name": "a", "color": "red", "x": 0.2, "y": 0.2},
                    {"name": "b", "color": "blue", "x": 0.21, "y": 0.2},
                ]
            },
            ["brick 'a'", "brick 'b'"],
        ),
        (
            {
                "obstacles": [
                    {"name": "post", "shape": "cylinder", "x": 0.52, "y": 0.5, "radius": 0.03}
                ]
            },
            ["obstacle 'post'"],
        ),
        (
            {
                "robot": {"x": 0.04, "y": 0.5},
                "bricks": [{"name": "a", "color": "red", "x": 0.014, "y": 0.9, "theta": 0.785}],
            },
            ["brick 'a'", "a wall"],
        ),
    ],
)
def test_overlapping_placements_are_refused(data, words):
    with pytest.raises(ScenarioError) as info:
        World(parse_scenario(data, "crowded.toml"))
    for word in ["crowded.toml", *words]:
        assert word in str(info.value), str(info.value)


def test_touching_bricks_and_a_brick_between_lowered_fingers_are_fine():
    world = World(
        parse_scenario(
            {
                "robot": {"arm": 1.0},
                "bricks": [
                    {"name": "zone", "color": "red", "x": 0.56, "y": 0.5},
                    {"name": "a", "color": "red", "x": 0.2125, "y": 0.2},
                    {"name": "b", "color": "red", "x": 0.2375, "y": 0.2},
                ],
            }
        )
    )
    assert {b.name for b in world.truth()[1]} == {"zone", "a", "b"}
    assert world.gripper()[2]  # the brick at the lowered fingers is between them
