"""``nad-robot``: organization, vision and motion of one robot in one process, handing each other
their messages in memory and publishing every one on the bus as the separate services do."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence
from typing import Any

from nad.services.composed.options import add_member_arguments, member_args, node_module
from nad.services.dataflow import ROBOT_SET
from nad.services.runtime.composite import Composite
from nad.services.runtime.config import BusConfigError, bus_open_error, settings_from_args
from nad.services.runtime.log import setup_logging
from nad.services.runtime.service import (
    EXIT_BUS,
    EXIT_USAGE,
    hold_cpus_awake,
    make_parser,
    run_cleanup,
    time_mode_from_args,
)

PROG = "nad-robot"


def parser() -> argparse.ArgumentParser:
    p = make_parser(PROG, __doc__ + " Each member's own options carry its name: "
                    "--organization-goal deliver, --vision-config FILE, --motion-config FILE.")
    add_member_arguments(p, ROBOT_SET.members)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(argv)
    setup_logging(args.log_level)
    log = logging.getLogger(ROBOT_SET.name)
    try:
        settings = settings_from_args(args)
    except BusConfigError as err:
        p.error(str(err))
    options: dict[str, Any] = {}
    for member in ROBOT_SET.members:  # every member's options checked before the bus is opened
        module, own = node_module(member), member_args(args, member)
        try:
            options[member] = module.checked(own) if hasattr(module, "checked") else own
        except (ValueError, FileNotFoundError) as err:
            print(f"{PROG}: error: {member}: {err}", file=sys.stderr)
            return EXIT_USAGE
    composite = Composite(ROBOT_SET.name, ROBOT_SET.local, robot=args.robot, settings=settings,
                          time_mode=time_mode_from_args(args), lockstep_timeout_s=args.lockstep_timeout)
    try:
        composite.open()
    except Exception as err:  # zenoh raises its own ZError
        log.error(bus_open_error(err, settings))
        return EXIT_BUS
    with hold_cpus_awake(args.low_latency, log):
        return _run(composite, options, log)


def _run(composite: Composite, options: dict[str, Any], log: logging.Logger) -> int:
    cleanups: list[Callable[[], None]] = []
    try:
        for member in ROBOT_SET.members:
            node = composite.member(member).open()
            try:
                cleanup = node_module(member).build(node, options[member])
            except (ValueError, FileNotFoundError) as err:
                print(f"{PROG}: error: {member}: {err}", file=sys.stderr)
                return EXIT_USAGE
            if callable(cleanup):
                cleanups.append(cleanup)
        log.info("running", extra={"fields": {"robot": composite.robot, "time": composite.time_mode.value,
                                              "members": ",".join(ROBOT_SET.members)}})
        composite.run()
        return 0
    finally:
        for cleanup in cleanups:
            run_cleanup(cleanup, log)
        composite.close()
        log.info("stopped")


if __name__ == "__main__":
    sys.exit(main())
