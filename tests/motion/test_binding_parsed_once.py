"""bindings.toml is parsed once per contents: every call gives a new dict, equal to the table
parsed afresh, and changing one changes no other (nor a MotionConfig built later)."""

import tomllib
from importlib import resources

from nad.services.motion.binding import default_bindings, parse_bindings
from nad.services.motion.config import MotionConfig


def test_default_bindings_equal_a_fresh_parse_and_are_not_shared():
    text = resources.files("nad.services.motion").joinpath("bindings.toml").read_text("utf-8")
    fresh = parse_bindings(tomllib.loads(text)["bindings"], "bindings.toml")
    first, second = default_bindings(), default_bindings()
    assert first == second == fresh and first is not second
    first.clear()
    assert default_bindings() == fresh
    config = MotionConfig()
    config.bindings.pop(next(iter(config.bindings)))
    assert MotionConfig().bindings == fresh
