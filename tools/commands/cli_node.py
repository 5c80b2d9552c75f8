"""The bus node of a one-shot command (``nad status``, ``nad echo``, ``nad goal``, ...)."""

from __future__ import annotations

import sys

from nad.services.runtime.config import BusConfigError, bus_open_error, settings_from_args
from nad.services.runtime.log import setup_logging
from nad.services.runtime.node import Node


def open_cli_node(args) -> Node | None:
    """An open node for ``args``' bus options (no liveliness token: a command is no service),
    or None after printing why the bus could not be opened."""
    setup_logging(getattr(args, "log_level", "warning") if args.log_level != "info" else "warning")
    try:
        settings = settings_from_args(args, connect_timeout_s=3.0)
    except BusConfigError as err:
        print(f"nad: error: {err}", file=sys.stderr)
        return None
    node = Node("nad-cli", robot=args.robot, settings=settings, alive=False)
    try:
        return node.open()
    except Exception as err:
        print(f"nad: {bus_open_error(err, settings)}", file=sys.stderr)
        return None
