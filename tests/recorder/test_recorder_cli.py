"""``nad info`` / ``nad recover`` through the register() convention, and the replay flag helpers."""

from __future__ import annotations

import argparse
import json

import pytest

from nad.services.recorder import RecordingWriter, info
from nad.services.recorder.cli import add_replay_arguments, register, replay_options_from_args
from tests.recorder.recorder_helpers import CLOCK, ODOMETRY, traffic


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="nad")
    register(p.add_subparsers(dest="command"))
    return p


def run(*argv: str) -> int:
    args = parser().parse_args(list(argv))
    return args.func(args)


@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata={"scenario": "cli"}) as w:
        for key, payload, stamp in traffic(30, keys=(ODOMETRY, CLOCK)):
            w.write(key, payload, stamp)
    return path


def test_info_prints_a_summary(recording, capsys):
    assert run("info", str(recording)) == 0
    out = capsys.readouterr().out
    assert "messages:  60" in out and ODOMETRY in out and "scenario=cli" in out


def test_info_json(recording, capsys):
    assert run("info", str(recording), "--json") == 0
    data = json.loads(capsys.readouterr().out)
    assert data["messages"] == 60 and data["loss"]["missing"] == 0
    assert {c["key"]: c["messages"] for c in data["channels"]} == {ODOMETRY: 30, CLOCK: 30}


def test_info_of_a_missing_or_bad_file_exits_1_with_a_message(tmp_path, capsys):
    assert run("info", str(tmp_path / "nope.mcap")) == 1
    assert "nope.mcap" in capsys.readouterr().err
    junk = tmp_path / "junk.mcap"
    junk.write_text("not mcap")
    assert run("info", str(junk)) == 1
    assert "junk.mcap: not an MCAP file" in capsys.readouterr().err


def test_recover_writes_the_default_output_and_refuses_to_overwrite(recording, capsys):
    cut = recording.with_name("cut.mcap")
    cut.write_bytes(recording.read_bytes()[:-200])
    assert run("recover", str(cut)) == 0
    out = recording.with_name("cut_recovered.mcap")
    assert "recovered: 60 messages" in capsys.readouterr().out
    assert info(out).messages == 60
    assert run("recover", str(cut)) == 1
    assert "already exists" in capsys.readouterr().err
    assert run("recover", str(cut), "-o", str(out), "--force", "--json") == 0
    assert json.loads(capsys.readouterr().out)["messages"] == 60


def test_help_texts_exist(capsys):
    for command in ("info", "recover"):
        with pytest.raises(SystemExit) as done:
            parser().parse_args([command, "--help"])
        assert done.value.code == 0
        assert "FILE" in capsys.readouterr().out


def test_replay_flags_become_options():
    p = argparse.ArgumentParser()
    add_replay_arguments(p)
    options = replay_options_from_args(
        p.parse_args(
            [
                "-r",
                "4",
                "--loop",
                "--include",
                "nad/**",
                "--exclude",
                "**/camera/**",
                "--start",
                "1.5",
                "--duration",
                "2",
                "--remap",
                "khepera=k2",
                "--clock",
            ]
        )
    )
    assert (options.rate, options.loop, options.start, options.duration) == (4.0, True, 1.5, 2.0)
    assert options.include == ("nad/**",) and options.exclude == ("**/camera/**",)
    assert options.remap == (("khepera", "k2"),) and options.clock
    with pytest.raises(ValueError, match="remap"):
        replay_options_from_args(p.parse_args(["--remap", "oops"]))
