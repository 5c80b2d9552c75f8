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
