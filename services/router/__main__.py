"""``nad router`` / ``nad-router``: a Zenoh session in router mode on loopback by default."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from nad.bus_schemas import NO_ROBOT
from nad.services.runtime.config import (
    DEFAULT_ROUTER,
    ZENOH_CONFIG_ENV,
    BusConfigError,
    BusSettings,
    bus_open_error,
)
from nad.services.runtime.log import LOG_LEVELS, setup_logging
from nad.services.runtime.node import Node
from nad.services.runtime.service import add_low_latency_argument, hold_cpus_awake


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help=f"endpoint to listen on, repeatable (default {DEFAULT_ROUTER})",
    )
    parser.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help="other routers to connect to, repeatable (default none)",
    )
    parser.add_argument(
        "--zenoh-config",
        metavar="FILE",
        help=f"Zenoh JSON5 config: TLS certificates, the user/password dictionary, "
        f"access control (env {ZENOH_CONFIG_ENV}; see docs/security.md)",
    )
    parser.add_argument("--log-level", default="info", choices=LOG_LEVELS)
    add_low_latency_argument(parser)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    try:
        settings = BusSettings.for_router(
            connect=args.connect, listen=args.listen, zenoh_config_file=args.zenoh_config
        )
    except BusConfigError as err:
        print(f"nad router: error: {err}", file=sys.stderr)
        return 2
    node = Node("router", settings=settings, robot=NO_ROBOT)
    try:
        node.open()
    except Exception as err:
        node.log.error(
            f"cannot start the router on {', '.join(settings.listen)}: "
            f"{bus_open_error(err, settings)}"
        )
        return 3
    try:
        node.log.info("listening", extra={"fields": {"endpoints": ",".join(settings.listen)}})
        with hold_cpus_awake(args.low_latency, node.log):
            node.run()
    finally:
        node.close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="nad-router", description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
