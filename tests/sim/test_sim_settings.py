"""The simulator's options become checked settings; a bad value or combination names the option."""

from __future__ import annotations

import pytest

from nad.services.sim.settings import SimSettings


def test_the_command_line_gives_typed_settings_with_its_defaults():
    s = SimSettings.from_argv(
        ["--scenario", "task1a", "--lockstep", "--wait-for", "vision,motion,"]
    )
    assert s.lockstep and s.rate == 1.0 and s.tick == 0.045 and s.camera_every == 1
    assert s.wait_for == ("vision", "motion")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--rate", "0"], "--rate must be > 0"),  # each bound: tests/runtime/test_option_fields.py
        (["--camera-every", "2", "--lockstep"], "--camera-every > 1 needs --rate"),
        (["--serial-pty", "--lockstep"], "--serial-pty runs in real time"),
        (["--serial-link", "/tmp/x"], "--serial-link needs --serial-pty"),
    ],
)
def test_a_bad_option_is_refused_by_name(argv, message):
    with pytest.raises(ValueError, match=message):
        SimSettings.from_argv(["--scenario", "task1a", *argv])
