"""``nad router``."""

from __future__ import annotations

import argparse

from nad.services.router.__main__ import add_arguments, run


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("router", help="run a Zenoh router for local runs (tcp/127.0.0.1:7447)")
    add_arguments(p)
    p.set_defaults(func=run)
