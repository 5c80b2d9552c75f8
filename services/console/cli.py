"""``nad console``."""

from __future__ import annotations

import argparse

from nad.services.console.settings import DESCRIPTION, make_parser
from nad.services.runtime.service import run_service


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "console",
        help="the operator console: a web page to set goals and watch the network",
        description=DESCRIPTION,
        parents=[make_parser("nad console")],
        add_help=False,
        conflict_handler="resolve",
    )
    p.set_defaults(func=lambda args: _run(p, args))


def _run(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    from nad.services.console.node import build, checked

    return run_service("console", parser, build, args=args, checked=checked)
