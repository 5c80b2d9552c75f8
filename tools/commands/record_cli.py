"""``nad record`` and ``nad replay``: the recorder and the replayer as commands of ``nad``."""

from __future__ import annotations

import argparse

from nad.services.recorder import node as record_node
from nad.services.recorder import replay_node
from nad.services.runtime.config import add_bus_arguments
from nad.services.runtime.service import run_service
from nad.services.runtime.subcommands import add_documented


def register(sub: argparse._SubParsersAction) -> None:
    for name, module, help_ in (
        (
            "record",
            record_node,
            "record every bus message into an MCAP file (with loss accounting)",
        ),
        ("replay", replay_node, "publish a recording on the bus with its recorded timing"),
    ):
        p = add_documented(sub, name, help_, module.__doc__)
        add_bus_arguments(p)
        module.add_arguments(p)
        p.set_defaults(func=_make(name, module, p))


def _make(name: str, module, parser: argparse.ArgumentParser):
    def run(args: argparse.Namespace) -> int:
        # run_service parses again; hand it the already-validated namespace instead.
        return run_service(
            "recorder" if name == "record" else "replay",
            parser,
            module.build,
            argv=None,
            args=args,
            bus_log=getattr(module, "BUS_LOG", True),
            checked=getattr(module, "checked", None),
        )

    return run
