"""The nad org / nad net subcommands, called through their register() parsers."""

import pytest

from nad.services.organization import cli
from nad.services.organization.core import DEFAULT_NETWORK
from tests.helpers.commands import run_command


def run(argv):
    return run_command(cli.register, argv)


def test_net_check_prints_a_summary(capsys):
    assert run(["net", "check", str(DEFAULT_NETWORK)]) == 0
    out = capsys.readouterr().out
    assert "106 neurons" in out and "motor 28" in out and "deliver(object=" in out


def test_net_check_rejects_a_bad_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(DEFAULT_NETWORK.read_text().replace("number = 105", "number = 104", 1))
    assert run(["net", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "duplicate-number" in err


def test_org_simulate_prints_the_sequence_and_plots(tmp_path, capsys):
    assert run(["org", "simulate", "--task", "2A", "--plot", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "encloseTarget" in out and "goal reached at step" in out
    for name in ("task2A_motivation.png", "task2A_activation.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"


def test_org_simulate_exit_code_1_when_the_goal_is_not_reached(capsys):
    assert run(["org", "simulate", "--task", "1A", "--steps", "120", "--stall", "target"]) == 1
    assert "NOT reached" in capsys.readouterr().out


def test_net_plot_writes_the_matrix(tmp_path):
    out = tmp_path / "fig3.png"
    assert run(["net", "plot", str(DEFAULT_NETWORK), "--out", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_help_texts_exist(capsys):
    with pytest.raises(SystemExit):
        run(["org", "simulate", "--help"])
    assert "scripted abstract world" in capsys.readouterr().out
