"""``nad motion`` subcommands, called through their argparse registration."""

from __future__ import annotations

from nad.services.motion import cli
from tests.helpers.commands import run_command


def _run(*argv: str) -> int:
    return run_command(cli.register, argv)


def test_bindings_table_and_resolution(capsys):
    assert _run("motion", "bindings") == 0
    table = capsys.readouterr().out
    assert "encloseTarget" in table and "arm_down" in table
    assert _run("motion", "bindings", "pursueTarget", "closeGripper", "determineRed") == 0
    out = capsys.readouterr().out
    assert "determineRed: not bound" in out
    assert out.strip().endswith("pursue:target gripper:close")


def test_config_validates_files(tmp_path, capsys):
    bad = tmp_path / "m.toml"
    bad.write_text("max_turn_rate = 0\n")
    assert _run("motion", "config", str(bad)) == 2
    assert "max_turn_rate" in capsys.readouterr().err
    bad.write_text("max_turn_rate = 1.5\n")
    assert _run("motion", "config", str(bad)) == 0
    assert "max_turn_rate = 1.5" in capsys.readouterr().out
