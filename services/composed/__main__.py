"""``nad-robot``: organization, vision and motion of one robot in one process, handing each other
their messages in memory and publishing every one on the bus as the separate services do."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from nad.services.composed.options import add_member_arguments, member_args, node_module
from nad.services.dataflow import COMPOSITIONS, ROBOT_SET, Composition, composition
from nad.services.runtime.composite import Composite
from nad.services.runtime.config import BusConfigError, bus_open_error, settings_from_args
from nad.services.runtime.log import setup_logging
from nad.services.runtime.service import (
    EXIT_BUS,
    EXIT_USAGE,
    OwnLoop,
    hold_cpus_awake,
    make_parser,
    run_cleanup,
    time_mode_from_args,
)
from nad.services.runtime.ticker import TimeMode

PROG = "nad-robot"
_NAMES = tuple(c.name for c in COMPOSITIONS)


def parser(chosen: Composition = ROBOT_SET) -> argparse.ArgumentParser:
    p = make_parser(
        PROG,
        __doc__ + " Each member's own options carry its name: "
        "--organization-goal deliver, --vision-config FILE, --motion-config FILE.",
    )
    p.add_argument(
        "--composition",
        choices=_NAMES,
        default=ROBOT_SET.name,
        help="what runs in this process (services/dataflow.py): "
        + "; ".join(f"{c.name}: {c.description}" for c in COMPOSITIONS)
        + f" (default {ROBOT_SET.name}; --help after it lists its members' options)",
    )
    add_member_arguments(p, chosen.members)
    return p


def _chosen(argv: Sequence[str] | None) -> Composition:
    """The composition named on the command line (its members' options are then parsed)."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--composition", choices=_NAMES, default=ROBOT_SET.name)
    known, _rest = pre.parse_known_args(argv)
    return composition(known.composition) or ROBOT_SET


def main(argv: Sequence[str] | None = None) -> int:
    chosen = _chosen(argv)
    p = parser(chosen)
    args = p.parse_args(argv)
    setup_logging(args.log_level)
    log = logging.getLogger(chosen.name)
    try:
        settings = settings_from_args(args)
    except BusConfigError as err:
        p.error(str(err))
    if chosen.clock is not None and not args.lockstep:
        p.error(
            f"--composition {chosen.name}: its {chosen.clock} is the lockstep clock; add --lockstep"
        )
    if chosen.clock is not None and "transport/shared_memory/enabled" not in settings.extra:
        # With the clock inside, every lockstep hand-off is in memory: the bus carries this
        # process's messages only to observers (recorder, console). Through shared memory they
        # live in this process's segments, which go with it when the run stops it first, and a
        # recorder a few ticks behind then lost the last ones (7 org/state of 377 ticks, on a
        # loaded host). Copied onto the link instead, they survive the exit.
        settings = replace(
            settings, extra={**settings.extra, "transport/shared_memory/enabled": "false"}
        )
    options: dict[str, Any] = {}
    for member in chosen.members:  # every member's options checked before the bus is opened
        module, own = node_module(member), member_args(args, member)
        if member == chosen.clock:
            own.lockstep = True  # the clock of the composition's lockstep
        try:
            options[member] = module.checked(own) if hasattr(module, "checked") else own
        except (ValueError, FileNotFoundError) as err:
            print(f"{PROG}: error: {member}: {err}", file=sys.stderr)
            return EXIT_USAGE
    composite = Composite(
        chosen.name,
        chosen.local,
        robot=args.robot,
        settings=settings,
        time_mode=time_mode_from_args(args),
        lockstep_timeout_s=args.lockstep_timeout,
    )
    try:
        composite.open()
    except Exception as err:  # zenoh raises its own ZError
        log.error(bus_open_error(err, settings))
        return EXIT_BUS
    with hold_cpus_awake(args.low_latency, log):
        return _run(chosen, composite, options, log)


def _run(
    chosen: Composition, composite: Composite, options: dict[str, Any], log: logging.Logger
) -> int:
    cleanups: list[Callable[[], None]] = []
    clock: OwnLoop | None = None
    try:
        for member in chosen.members:
            # the clock is a node on the wall clock, as the simulator's own process is
            node = composite.member(
                member, time_mode=TimeMode.WALL if member == chosen.clock else None
            ).open()
            try:
                built = node_module(member).build(node, options[member])
            except (ValueError, FileNotFoundError) as err:
                print(f"{PROG}: error: {member}: {err}", file=sys.stderr)
                return EXIT_USAGE
            if isinstance(built, OwnLoop):
                clock = built
                cleanups.append(built.close)
            elif callable(built):
                cleanups.append(built)
        log.info(
            "running",
            extra={
                "fields": {
                    "robot": composite.robot,
                    "time": composite.time_mode.value,
                    "members": ",".join(chosen.members),
                }
            },
        )
        composite.run(clock)
        return 0
    finally:
        for cleanup in cleanups:
            run_cleanup(cleanup, log)
        composite.close()
        log.info("stopped")


if __name__ == "__main__":
    sys.exit(main())
