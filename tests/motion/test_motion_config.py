"""The motion configuration decoded by msgspec: defaults, and one named error per kind of fault."""

from __future__ import annotations

import math

import msgspec
import pytest

from nad.services.motion import MotionConfig, MotionConfigError


def test_an_empty_table_gives_the_defaults_and_numbers_become_floats():
    assert MotionConfig.from_dict({}) == MotionConfig()
    config = MotionConfig.from_dict({"max_speed": 1, "front_sensors": [0, 7]})
    assert config.max_speed == 1.0 and isinstance(config.max_speed, float)
    assert config.front_sensors == (0, 7) and config.ir_curve == MotionConfig().ir_curve
    assert msgspec.structs.replace(config, arm_rate=2.0).arm_rate == 2.0


@pytest.mark.parametrize(
    "data, message",
    [
        ({"maxspeed": 1}, "m.toml: unknown field 'maxspeed'; allowed: wheel_base, robot_radius,"),
        ({"max_speed": "fast"}, "m.toml: field 'max_speed' is 'fast'; allowed: a number > 0"),
        ({"max_speed": True}, "m.toml: field 'max_speed' is True; allowed: a number > 0"),
        ({"max_speed": 0}, "m.toml: field 'max_speed' is 0; allowed: a number > 0"),
        (
            {"explore_rate": math.inf},
            "m.toml: field 'explore_rate' is inf; allowed: a finite number",
        ),
        ({"tie_break": math.nan}, "m.toml: field 'tie_break' is nan; allowed: a finite number"),
        ({"ir_floor": 1.5}, "m.toml: field 'ir_floor' is 1.5; allowed: an integer in 0..1023"),
        ({"ir_floor": -1}, "m.toml: field 'ir_floor' is -1; allowed: an integer in 0..1023"),
        (
            {"front_sensors": [1, "2"]},
            "m.toml: field 'front_sensors' is [1, '2']; allowed: a list, each an integer",
        ),
        (
            {"sensor_angles_deg": []},
            "field 'sensor_angles_deg' is []; allowed: a list (at least 1), each a finite number",
        ),
        (
            {"ir_curve": [[10, 100]]},
            "field 'ir_curve' is [[10, 100]]; allowed: a list (at least 2), each "
            "[a number >= 0, a number >= 0]",
        ),
        (
            {"ir_curve": [[10, 100], [20, -1]]},
            "field 'ir_curve' is [[10, 100], [20, -1]]; allowed: a list",
        ),
        (
            {"max_wheel_speed": 5.0},
            "field 'max_wheel_speed' is 5.0; allowed: up to the robot's top wheel speed",
        ),
        ({"front_sensors": [8]}, "field 'front_sensors' holds indices outside 0..7"),
        ([1], "m.toml: expected a table at the top level"),
    ],
)
def test_each_bad_field_is_named_with_its_value_and_what_is_allowed(data, message):
    with pytest.raises(MotionConfigError) as info:
        MotionConfig.from_dict(data, "m.toml")
    assert message in str(info.value)
