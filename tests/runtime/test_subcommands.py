"""The shared parts of the ``nad`` subcommands (services/runtime/subcommands.py)."""

from __future__ import annotations

import pytest

from nad.services.runtime.subcommands import summary
from nad.tools.nad import build_parser


@pytest.mark.parametrize(
    ("doc", "line"),
    [
        ("``nad plot FILE``: figures of a recording.\n\nMore text.", "figures of a recording"),
        ("\n  A module without a command name.\n", "A module without a command name"),
        (None, ""),
    ],
)
def test_the_help_line_is_the_docstring_s_summary(doc, line):
    assert summary(doc) == line


def test_nad_help_lists_a_documented_command_with_its_docstring_s_summary(capsys):
    with pytest.raises(SystemExit):
        build_parser("plot").parse_args(["--help"])
    assert "paper-style figures of a recording" in capsys.readouterr().out


def _documented(args) -> int:
    """say hello to the
    world

    Print a greeting. Exit 0."""
    return 0


def test_a_command_s_help_and_description_are_its_function_s_docstring():
    import argparse

    from nad.services.runtime.subcommands import add_command

    parser = argparse.ArgumentParser(prog="nad")
    command = add_command(parser.add_subparsers(), "hello", _documented)
    assert "say hello to the world" in parser.format_help()
    assert command.description == "Print a greeting. Exit 0."
    assert parser.parse_args(["hello"]).func is _documented
