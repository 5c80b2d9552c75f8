"""The umbrella CLI's table of which package registers which subcommand stays true."""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys

import pytest

from nad.tools.nad import COMMANDS, build_parser


@pytest.mark.parametrize("module", sorted(COMMANDS))
def test_each_package_registers_the_subcommands_the_table_names(module):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    importlib.import_module(module).register(sub)
    assert tuple(sub.choices) == COMMANDS[module]


def test_a_named_command_builds_only_its_own_parser_and_no_word_builds_all():
    def names(parser: argparse.ArgumentParser) -> set[str]:
        action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        return set(action.choices)

    assert names(build_parser("replay")) == {"record", "replay"}
    every = {n for ns in COMMANDS.values() for n in ns}
    assert names(build_parser(None)) == every
    assert names(build_parser("no-such-command")) == every  # argparse then names the valid ones


def test_nad_run_does_not_import_the_other_commands_packages():
    code = (
        "import sys; from nad.tools.nad import build_parser; build_parser('run'); "
        "print(' '.join(m for m in ('cv2', 'nad.services.bridge.cli', 'nad.services.recorder.cli') "
        "if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert out.stdout.strip() == ""


def test_an_unknown_command_is_refused_with_the_list_of_commands():
    r = subprocess.run(
        [sys.executable, "-m", "nad.tools.nad", "frobnicate"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and "invalid choice" in r.stderr and "'run'" in r.stderr
