"""The vision configuration decoded by msgspec: overrides merge over the defaults, and each fault
is named with its file, field, value and what is allowed."""

from __future__ import annotations

import pytest

from nad.services.vision.config import VisionConfig, VisionConfigError


def test_fields_left_out_keep_the_defaults():
    default = VisionConfig.default()
    assert VisionConfig.from_dict({}) == default
    config = VisionConfig.from_dict(
        {"segmentation": {"open_kernel": 0}, "colors": {"red": {"hue": [175, 5]}}}
    )
    assert config.open_kernel == 0 and config.min_area_px == default.min_area_px
    red = config.color("red")
    assert red.hue == (175, 5) and red.wraps and red.saturation == default.color("red").saturation
    only = VisionConfig.from_dict(
        {
            "replace_colors": True,
            "colors": {
                "pink": {
                    "kind": "object",
                    "hue": [150, 170],
                    "saturation": [80, 255],
                    "value": [50, 255],
                }
            },
        }
    )
    assert only.names == ("pink",)


@pytest.mark.parametrize(
    "data, message",
    [
        (
            {"segmentation": 3},
            "v.toml: field 'segmentation' is 3; allowed: a table with fields min_area_px, open_kernel",
        ),
        (
            {"segmentation": {"open_kernel": 16}},
            "v.toml: field 'segmentation.open_kernel' is 16; allowed: an integer in 0..15",
        ),
        (
            {"segmentation": {"min_area_px": 2.5}},
            "field 'segmentation.min_area_px' is 2.5; allowed: an integer in 1..1000000",
        ),
        (
            {"colors": {"red": 3}},
            "v.toml: field 'colors.red' is 3; allowed: a table with fields kind, hue, saturation",
        ),
        (
            {"colors": {"red": {"hue": [1]}}},
            "field 'colors.red.hue' is [1]; allowed: [an integer in 0..179, an integer in 0..179]",
        ),
        (
            {"colors": {"red": {"value": [0, True]}}},
            "field 'colors.red.value' is [0, True]; allowed: [an integer in 0..255",
        ),
        (
            {"colors": {"red": {"huee": 1}}},
            "v.toml: unknown field 'colors.red.huee'; allowed: kind, hue, saturation, value",
        ),
        ({"colors": 2}, "v.toml: field 'colors' is 2; allowed: a table"),
        ({"replace_colors": 1}, "v.toml: field 'replace_colors' is 1; allowed: true or false"),
        ({"replace_colors": True}, "v.toml: field 'colors' defines no colour"),
        (
            {"colors": {"red": {"saturation": [3, 1]}}},
            "field 'colors.red.saturation' is [3, 1]; allowed: [lo, hi]",
        ),
        (
            {"colors": {"pink": {"hue": [1, 2]}}},
            "v.toml: field 'colors.pink' lacks kind, saturation, value",
        ),
        ([], "v.toml: expected a table at the top level"),
    ],
)
def test_each_bad_field_is_named_with_its_value_and_what_is_allowed(data, message):
    with pytest.raises(VisionConfigError) as info:
        VisionConfig.from_dict(data, "v.toml")
    assert message in str(info.value)
