"""``nad``: the umbrella command. Each subcommand is registered by the package that owns it."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

# The packages whose cli.register(subparsers) adds subcommands, with the subcommands each adds
# (tests/test_cli_table.py keeps the names true). `nad COMMAND ...` imports only COMMAND's
# package: importing all of them (OpenCV, the recorder, the bridge, ...) cost a few tenths of a
# second before any command ran. Missing packages are skipped, so a partial checkout still has
# a working CLI.
COMMANDS: dict[str, tuple[str, ...]] = {
    "nad.tools.commands.introspect": ("status", "echo", "hz", "keys"),
    "nad.tools.commands.router_cli": ("router",),
    "nad.tools.commands.goal_cli": ("goal",),
    "nad.services.organization.cli": ("org", "net"),
    "nad.sim.cli": ("sim",),
    "nad.services.vision.cli": ("vision",),
    "nad.services.motion.cli": ("motion",),
    "nad.services.bridge.cli": ("bridge",),
    "nad.services.recorder.cli": ("info", "recover"),
    "nad.services.foxglove.cli": ("foxglove",),
    "nad.services.ros2.cli": ("export",),
    "nad.tools.commands.plot_cli": ("plot",),
    "nad.tools.commands.record_cli": ("record", "replay"),
    "nad.tools.launch.run_cli": ("run",),
    "nad.tools.security.secure_bus": ("secure-bus",),
    "nad.services.console.cli": ("console",),
    "nad.tools.evaluation.cli": ("eval",),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or only of ``command`` when it is one of them."""
    parser = argparse.ArgumentParser(
        prog="nad",
        description="Robot behavior organized by neural attractor dynamics, on a Zenoh bus.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    owners = [m for m, names in COMMANDS.items() if command in names] or list(COMMANDS)
    for name in owners:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if err.name and name.startswith(err.name):
                continue
            raise
        module.register(sub)
    return parser


def _command_word(argv: Sequence[str]) -> str | None:
    """The subcommand a command line names: its first word that is not an option."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command_word(argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `nad ... | head`: the reader has gone, which is fine
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
