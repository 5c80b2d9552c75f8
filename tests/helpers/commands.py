"""Running a service's offline ``nad`` subcommands in the test's process (no subprocess)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

Register = Callable[[argparse._SubParsersAction], None]


def command_parser(register: Register) -> argparse.ArgumentParser:
    """A ``nad`` parser with only the commands ``register`` adds (a ``cli.register``)."""
    parser = argparse.ArgumentParser(prog="nad")
    register(parser.add_subparsers(dest="command", required=True))
    return parser


def run_command(register: Register, argv: Sequence[str]) -> int:
    """``nad ARGV`` with the commands ``register`` adds: the command's exit code."""
    args = command_parser(register).parse_args(list(argv))
    return args.func(args)
