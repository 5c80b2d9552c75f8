"""The recorder's options become checked settings; a bad value or combination names the option."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from nad.services.recorder.settings import RecorderSettings, add_arguments


def _settings(*argv: str) -> RecorderSettings:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return RecorderSettings.from_args(parser.parse_args(["-o", "run.mcap", *argv]))


def test_the_command_line_gives_typed_settings_with_its_defaults():
    s = _settings("--meta", "scenario=task1a", "--exclude", "**/camera/**")
    assert s.out == Path("run.mcap") and s.include == ("nad/**",) and s.exclude == ("**/camera/**",)
    assert s.meta == {"scenario": "task1a"} and s.foxglove and s.queue_size == 100_000


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--next-free", "--overwrite"], "--next-free and --overwrite"),
        (["--queue-size", "0"], "--queue-size must be >= 1"),  # each: test_option_fields.py
        (["--meta", "x"], "--meta 'x': expected NAME=VALUE"),
    ],
)
def test_a_bad_option_is_refused_by_name(argv, message):
    with pytest.raises(ValueError, match=message):
        _settings(*argv)
