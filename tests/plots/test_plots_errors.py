"""Bad input: clear errors for unreadable files, skipped figures (with a warning) for missing data."""

from __future__ import annotations

import pytest

from nad.tools.commands.plot_cli import PlotError, plot_recording
from tests.plots.plot_helpers import GOLDEN, derived_recording, plot_parser, png_size


def run_cli(*argv: str) -> int:
    args = plot_parser().parse_args(["plot", *argv])
    return args.func(args)


def test_a_missing_file_is_a_clear_error(tmp_path, capsys):
    missing = tmp_path / "nothing.mcap"
    assert run_cli(str(missing), "--out", str(tmp_path / "out")) == 2
    err = capsys.readouterr().err
    assert str(missing) in err and "no such recording" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("content", ["just some notes\n", "hi", ""])
def test_a_file_that_is_not_a_recording_is_a_clear_error(tmp_path, capsys, content):
    text = tmp_path / "notes.mcap"
    text.write_text(content)
    assert run_cli(str(text), "--out", str(tmp_path / "out")) == 2
    err = capsys.readouterr().err
    assert str(text) in err and "MCAP" in err


def test_a_broken_network_file_is_a_clear_error(tmp_path, capsys):
    recording = derived_recording(tmp_path / "run.mcap", lambda m: m.key.endswith("org/behaviors"))
    bad = tmp_path / "net.toml"
    bad.write_text("[network]\nname = 3\n")
    assert run_cli(str(recording), "--out", str(tmp_path / "out"), "--network", str(bad)) == 2
    assert str(bad) in capsys.readouterr().err


def test_without_org_state_the_time_courses_are_skipped_and_the_rest_drawn(tmp_path):
    recording = derived_recording(tmp_path / "run.mcap", lambda m: not m.key.endswith("org/state"))
    warned: list[str] = []
    written, warnings = plot_recording(
        recording, tmp_path / "out", say=lambda _: None, warn_to=warned.append
    )
    assert sorted(p.name for p in written) == [
        "coupling_matrix.png",
        "motor_sequence.png",
        "scene_memory.png",
        "selection_fields.png",
        "trajectory.png",
    ]
    assert any("org/state" in w and "skipped" in w for w in warnings)
    assert warned == [f"warning: {w}" for w in warnings]
    assert not (tmp_path / "out" / "motivation.png").exists()
    for path in written:
        png_size(path)


def test_an_unknown_scenario_skips_only_the_trajectory(tmp_path):
    written, warnings = plot_recording(
        GOLDEN,  # the whole recording, read in place
        tmp_path / "out",
        scenario="no_such_scenario",
        say=lambda _: None,
        warn_to=lambda _: None,
    )
    assert "trajectory.png" not in {p.name for p in written}
    assert {"motivation.png", "motor_sequence.png", "coupling_matrix.png"} <= {
        p.name for p in written
    }
    (warning,) = [w for w in warnings if "trajectory" in w]
    assert "no_such_scenario" in warning and "task1a" in warning  # names the shipped ones


def test_a_recording_without_a_scenario_name_asks_for_one(tmp_path):
    recording = derived_recording(
        tmp_path / "run.mcap", lambda m: m.key.endswith("sim/truth"), metadata={"goal": "deliver"}
    )
    written, warnings = plot_recording(
        recording, tmp_path / "out", say=lambda _: None, warn_to=lambda _: None
    )
    assert [p.name for p in written] == ["coupling_matrix.png"]
    assert any("--scenario" in w for w in warnings)
    assert any("names no network" in w for w in warnings)


def test_asking_for_a_robot_the_recording_does_not_hold_is_an_error(tmp_path):
    recording = derived_recording(tmp_path / "run.mcap", lambda m: m.key.endswith("org/behaviors"))
    with pytest.raises(PlotError, match="robots in it: khepera"):
        plot_recording(
            recording, tmp_path / "out", robot="other", say=lambda _: None, warn_to=lambda _: None
        )
