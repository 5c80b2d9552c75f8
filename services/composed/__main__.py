"""``nad-robot``: organization, vision and motion of one robot in one process, handing each other
their messages in memory and publishing every one on the bus as the separate services do."""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, NoReturn

from nad.services.composed.options import (
    SEP,
    WITH_ROBOT,
    add_member_arguments,
    member_args,
    node_module,
)
from nad.services.dataflow import COMPOSITIONS, ROBOT_SET, Composition, composition
from nad.services.runtime.composite import Composite
from nad.services.runtime.config import (
    BusConfigError,
    BusSettings,
    bus_open_error,
    settings_from_args,
)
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
_SEVERAL = (
    f" Several robots in one process (with --composition world: the simulator of a [[robots]] "
    f"scenario and every robot's services): {WITH_ROBOT} NAME for each, followed by that "
    f"robot's own member options; the options before the first {WITH_ROBOT} (the bus, time, "
    f"the simulator's, --robot: the simulator's own name on the bus) are the whole process's."
)
_NAMES = tuple(c.name for c in COMPOSITIONS)
_WAIT_BEFORE_DROP = "transport/link/tx/queue/congestion_control/drop/wait_before_drop"  # us
# the members whose options are each robot's own (a --with-robot group's); the rest is the process's
PER_ROBOT_MEMBERS = frozenset(m for c in COMPOSITIONS for m in c.members if m != c.clock)


def parser(chosen: Composition = ROBOT_SET) -> argparse.ArgumentParser:
    p = make_parser(
        PROG,
        __doc__ + " Each member's own options carry its name: "
        "--organization-goal deliver, --vision-config FILE, --motion-config FILE." + _SEVERAL,
    )
    p.add_argument(
        "--composition",
        choices=_NAMES,
        default=ROBOT_SET.name,
        help="what runs in this process (services/dataflow.py): "
        + "; ".join(f"{c.name}: {c.description}" for c in COMPOSITIONS)
        + f" (default {ROBOT_SET.name}; --help after it lists its members' options)",
    )
    p.add_argument(
        WITH_ROBOT,
        metavar="NAME",
        help="host this robot's members too, with the member options that follow (repeatable; "
        "see above)",
    )
    add_member_arguments(p, chosen.members)
    return p


def _chosen(argv: Sequence[str] | None) -> Composition:
    """The composition named on the command line (its members' options are then parsed)."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--composition", choices=_NAMES, default=ROBOT_SET.name)
    known, _rest = pre.parse_known_args(argv)
    return composition(known.composition) or ROBOT_SET


def robot_groups(argv: Sequence[str]) -> tuple[list[str], list[list[str]]]:
    """``argv`` split at each ``--with-robot``: the process's options before the first, and
    each robot's group (``--robot NAME`` and the options that followed it)."""
    shared: list[str] = []
    groups: list[list[str]] = []
    for i, arg in enumerate(argv):
        if arg == WITH_ROBOT or arg.startswith(WITH_ROBOT + "="):
            groups.append(["--robot", *arg.split("=", 1)[1:]])
        elif groups and i > 0 and argv[i - 1] == WITH_ROBOT:
            groups[-1].append(arg)  # the robot's name
        else:
            (groups[-1] if groups else shared).append(arg)
    return shared, groups


def _parse_robots(
    p: argparse.ArgumentParser, argv: Sequence[str]
) -> tuple[argparse.Namespace, list[argparse.Namespace]]:
    """The process's Namespace and each robot's (the process's options and its own)."""
    shared, groups = robot_groups(argv)
    process = p.parse_args(shared)
    if not groups:
        return process, [process]
    every = [p.parse_args([*shared, *g]) for g in groups]
    names = [a.robot for a in every]
    if len(set(names)) < len(names):
        p.error(f"{WITH_ROBOT}: each robot once (got {', '.join(names)})")
    for a in every:  # a robot's group holds its members' options, nothing of the process's
        for dest, value in vars(a).items():
            own = SEP in dest and dest.split(SEP, 1)[0] in PER_ROBOT_MEMBERS
            if dest != "robot" and not own and value != getattr(process, dest):
                p.error(
                    f"--{dest.replace(SEP, '-').replace('_', '-')}: given for robot {a.robot}; "
                    f"give it before the first {WITH_ROBOT} (it is the whole process's)"
                )
    return process, every


def main(argv: Sequence[str] | None = None) -> int:
    chosen = _chosen(argv)
    p = parser(chosen)
    args, every = _parse_robots(p, sys.argv[1:] if argv is None else argv)
    setup_logging(args.log_level)
    log = logging.getLogger(chosen.name)
    try:
        settings = settings_from_args(args)
    except BusConfigError as err:
        p.error(str(err))
    if chosen.clock is not None and not (args.lockstep or args.sim_time):
        p.error(
            f"--composition {chosen.name}: its {chosen.clock} is the clock; add --lockstep "
            f"(deterministic) or --sim-time (real time at --{chosen.clock}-rate, the members on "
            "its clock)"
        )
    if chosen.clock is not None:
        settings = _with_the_clock(settings)
    try:  # every member's options checked before the bus is opened
        options = _checked_members(chosen, args, every)
    except _Refused as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    composite = Composite(
        chosen.name,
        chosen.local,
        robot=args.robot,
        robots=[a.robot for a in every if a is not args],
        settings=settings,
        time_mode=time_mode_from_args(args),
        lockstep_timeout_s=args.lockstep_timeout,
    )
    try:
        composite.open()
    except Exception as err:  # zenoh raises its own ZError
        log.error(bus_open_error(err, settings))
        return EXIT_BUS
    # --low-latency: also the members' warm-ups before each frame (real time with the clock in)
    composite.keep_warm = bool(args.low_latency) and chosen.clock is not None and not args.lockstep
    with hold_cpus_awake(args.low_latency, log):
        return _run(chosen, composite, options, log)


def _with_the_clock(settings: BusSettings) -> BusSettings:
    """The bus of a process with the clock inside (what ``settings.extra`` names stays its own).

    Every lockstep hand-off is then in memory: the bus carries this process's messages only to
    observers (recorder, console). Through shared memory they live in this process's segments,
    which go with it when the run stops it first, and a recorder a few ticks behind then lost
    the last ones (7 org/state of 377 ticks, on a loaded host): copied onto the link instead,
    they survive the exit. And a put waits longer for room on a full link before it drops (in
    lockstep the tick waits and the recording stays whole): the frames of 12 robots in one
    tick's burst overran the link's queue on a loaded host (8 of 4,524 frames missed at the
    library's 1 ms)."""
    extra = {"transport/shared_memory/enabled": "false", _WAIT_BEFORE_DROP: "20000"}
    return replace(settings, extra={**extra, **settings.extra})


class _Refused(Exception):
    """A member refused its options (``member: why``, or ``robot/member: why``)."""


Members = dict[tuple[str, str], Any]  # (member, robot) -> its checked options, in build order


def _checked_members(
    chosen: Composition, process: argparse.Namespace, every: list[argparse.Namespace]
) -> Members:
    """Each member's checked options: the clock once (the process's), the others per robot."""
    out: Members = {}
    for member in chosen.members:
        for args in [process] if member == chosen.clock else every:
            module, own = node_module(member), member_args(args, member)
            if member == chosen.clock:  # the clock of the composition's lockstep, or real time
                own.lockstep = bool(process.lockstep)
            where = member if len(every) == 1 else f"{args.robot}/{member}"
            try:
                out[member, args.robot] = module.checked(own) if hasattr(module, "checked") else own
            except (ValueError, FileNotFoundError) as err:
                raise _Refused(f"{where}: {err}") from None
    return out


def _run(chosen: Composition, composite: Composite, options: Members, log: logging.Logger) -> int:
    cleanups: list[Callable[[], None]] = []
    clock: OwnLoop | None = None
    try:
        for (member, robot), own in options.items():
            # the clock is a node on the wall clock, as the simulator's own process is
            node = composite.member(
                member, time_mode=TimeMode.WALL if member == chosen.clock else None, robot=robot
            ).open()
            try:
                built = node_module(member).build(node, own)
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
                    "robot": ",".join(composite.robots),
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


def exit_at_once(rc: int) -> NoReturn:
    """End the process without the interpreter's teardown (0.4-0.5 s for one holding numpy,
    OpenCV, pymunk and Zenoh): a run's stop stage waits for it. Only for a composition with the
    clock: its session is closed by then and its messages went on the link, not into shared
    memory that an observer still reading would lose with the process."""
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)


if __name__ == "__main__":
    code = main()
    if _chosen(None).clock is not None:
        exit_at_once(code)
    sys.exit(code)
