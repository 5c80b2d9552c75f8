"""``nad foxglove``: serve the live bus to the Foxglove app."""

from __future__ import annotations

import argparse

from nad.services.foxglove import live
from nad.services.runtime.config import add_bus_arguments
from nad.services.runtime.service import run_service
from nad.services.runtime.subcommands import add_documented, summary


def register(sub: argparse._SubParsersAction) -> None:
    p = add_documented(sub, "foxglove", summary(live.__doc__), live.__doc__)
    add_bus_arguments(p)
    live.add_arguments(p)

    def run(args: argparse.Namespace) -> int:
        # its own log lines stay off the bus: they would be stamped on the wall clock
        return run_service(
            "foxglove", p, live.build, args=args, bus_log=False, checked=live.checked
        )

    p.set_defaults(func=run)
