"""Scenario tables decoded by msgspec: each fault names the file, the table, the field, the value
and what is allowed; the defaults and a held brick's ignored position are as before."""

from __future__ import annotations

import msgspec
import pytest

from nad.sim.scenario import RobotSpec, ScenarioError, parse_scenario


@pytest.mark.parametrize(
    "data, message",
    [
        (
            {"robot": {"arm": 2.0}},
            "s.toml: [robot] field 'arm': must be a number >= 0.0 and <= 1.0, got 2.0",
        ),
        (
            {"robot": {"max_speed": 0}},
            "[robot] field 'max_speed': must be a number > 0.0 and <= 1.016, got 0",
        ),
        ({"robot": {"x": float("nan")}}, "[robot] field 'x': must be a finite number, got nan"),
        ({"robot": {"holding": 3}}, "[robot] field 'holding': must be a non-empty string, got 3"),
        (
            {"physics": {"substep": True}},
            "[physics] field 'substep': must be a number >= 0.0005 and <= 0.02, got True",
        ),
        (
            {"physics": {"gravity": 9.8}},
            "[physics] field 'gravity': unknown field; allowed: substep, floor_friction",
        ),
        (
            {"camera": {"image_height": 5000}},
            "[camera] field 'image_height': must be an integer in 8..4096, got 5000",
        ),
        (
            {"ir": {"background": [5]}},
            "[ir] field 'background': must be [a number >= 0.0 and <= 1023.0, a number",
        ),
        (
            {"ir": {"background": [50, 20]}},
            "[ir] field 'background': must be [low, high] with 0 <= low <= high",
        ),
        (
            {"bricks": [{"name": "a", "color": "purple", "x": 0.5, "y": 0.5}]},
            "[bricks #1] field 'color': must be one of red, green, blue, got 'purple'",
        ),
        (
            {"bricks": [{"name": "a", "color": "red", "x": 0.5}]},
            "[bricks #1] field 'y': missing (required)",
        ),
        (
            {"bricks": [{"name": "a", "color": "red", "x": 0.5, "y": 0.5, "size": 0.05}]},
            "[bricks #1] field 'size': must be a number >= 0.005 and <= 0.045, got 0.05",
        ),
        (
            {"obstacles": [{"shape": "cone", "x": 0.5, "y": 0.5}]},
            "[obstacles #1] field 'shape': must be one of box, cylinder, got 'cone'",
        ),
        (
            {"obstacles": [{"shape": "box", "x": 0.5, "y": 0.5, "length": 0.1}]},
            "[obstacles #1] field 'width': missing",
        ),
        (
            {
                "obstacles": [
                    {"shape": "box", "x": 0.5, "y": 0.5, "length": 0.1, "width": 0.1, "radius": 0.1}
                ]
            },
            "[obstacles #1] field 'radius': only for shape = 'cylinder'; a box takes length, width, theta",
        ),
        (
            {"patches": [{"color": "lightblue", "polygon": [[0, 0], [1, 1]]}]},
            "[patches #1] field 'polygon': must be a list (at least 3), each [a finite number, a finite number]",
        ),
        (
            {"patches": [{"color": "lightblue", "rect": [0.5, 0, 0.2, 0.2]}]},
            "[patches #1] field 'rect': must be [x0, y0, x1, y1] with x0 < x1 and y0 < y1 (m)",
        ),
        ({"task": 3}, "s.toml: [task]: must be a table with fields goal, params, got 3"),
        (
            {"task": {"params": {"object": 1}}},
            "[task] field 'params': must be a table, each value a non-empty string, "
            "got {'object': 1}",
        ),
        (
            {"bricks": 3},
            "[top level] field 'bricks': must be an array of tables, each with fields name, color, x, y",
        ),
        (
            {"bricks": [3]},
            "s.toml: [bricks #1]: must be a table with fields name, color, x, y, theta, size, mass, got 3",
        ),
        (
            {"seed": 2**32},
            "[top level] field 'seed': must be an integer in 0..4294967295, got 4294967296",
        ),
        ({"description": 3}, "[top level] field 'description': must be a string, got 3"),
        ([1], "s.toml: [top level]: must be a table with fields name, description, seed, arena"),
    ],
)
def test_each_bad_field_is_named_with_its_value_and_what_is_allowed(data, message):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "s.toml")
    assert message in str(info.value), str(info.value)


def test_defaults_and_numbers_given_as_integers():
    s = parse_scenario(
        {"arena": {"width": 2}, "robot": {"x": 1}, "ir": {"background": [1, 2]}}, "s.toml"
    )
    assert s.name == "s" and s.arena.width == 2.0 and isinstance(s.arena.width, float)
    assert s.robot == msgspec.structs.replace(RobotSpec(), x=1.0) and s.ir.background == (1.0, 2.0)
    assert isinstance(s.ir.background[0], float) and s.task.goal is None and s.task.params == {}


def test_a_held_brick_of_another_name_is_still_checked():
    with pytest.raises(
        ScenarioError, match=r"\[bricks #2\] field 'x': must be a finite number, got 'left'"
    ):
        parse_scenario(
            {
                "robot": {"holding": "a"},
                "bricks": [
                    {"name": "a", "color": "red", "x": "anything"},
                    {"name": "b", "color": "red", "x": "left", "y": 0.5},
                ],
            },
            "s.toml",
        )
