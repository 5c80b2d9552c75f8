"""The console's command line (kept free of the web stack, so ``nad --help`` stays quick)."""

from __future__ import annotations

import argparse
from pathlib import Path

from nad.services.organization import DEFAULT_NETWORK
from nad.services.runtime import web_access
from nad.services.runtime.config import add_bus_arguments

DEFAULT_PORT = 8080
DESCRIPTION = """The operator console: a web page (default http://127.0.0.1:8080) that sets goals
and shows the network as in the paper's Fig. 5, the camera with its detections, the arena, the
motor sequence and the services, live from the bus or from a recording played with nad replay."""


def make_parser(prog: str = "nad-console") -> argparse.ArgumentParser:
    # "resolve": the console's --listen (the web address) replaces the bus's --listen endpoint.
    parser = argparse.ArgumentParser(prog=prog, description=DESCRIPTION, conflict_handler="resolve")
    add_bus_arguments(parser)
    add_arguments(parser)
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("console")
    g.add_argument(
        "--port",
        type=port_number,
        default=DEFAULT_PORT,
        help=f"web port (default {DEFAULT_PORT}; 0 = a free one, printed)",
    )
    g.add_argument(
        "--listen",
        dest="http_host",
        default="127.0.0.1",
        metavar="HOST",
        help="address the web page is served on (default 127.0.0.1: this machine only); "
        "any other address (0.0.0.0: every interface) needs --token, since whoever "
        "reaches it can set goals (the bus's own listen endpoint is NAD_LISTEN for "
        "the console)",
    )
    web_access.add_arguments(g)
    g.add_argument(
        "--network",
        type=Path,
        default=DEFAULT_NETWORK,
        help="the organization's network file (default: the shipped Khepera network)",
    )
    g.add_argument(
        "--scenario",
        metavar="NAME|TOML",
        help="simulator scenario whose arena (patches, obstacles) to draw",
    )
    g.add_argument(
        "--replay",
        action="store_true",
        help="watching a recording (nad replay): goal controls disabled",
    )
    g.add_argument(
        "--calibration-dir",
        type=Path,
        metavar="DIR",
        help="folder of the camera panel's colour calibration: grabbed frames "
        "(DIR/frames/), marks (DIR/marks.toml, the files nad vision calibrate "
        "reads) and the fitted TOMLs; an existing one is resumed (default: a new "
        "temporary folder, created at the first grab and named on the page and "
        "the console's output)",
    )
    g.add_argument(
        "--vision-config",
        metavar="TOML",
        help="the vision configuration nad-vision runs with: its colours are the ones "
        "to mark, and the fit starts from it (default: vision's built-in)",
    )


def port_number(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number (0-65535)") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{value} is not a port number (0-65535)")
    return value
