"""The shared skeleton of a service's command line: bus and time options, logging, clean exit."""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
from collections.abc import Callable, Iterator, Sequence
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.runtime.awake import CpuAwake
from nad.services.runtime.config import (
    BusConfigError,
    add_bus_arguments,
    bus_open_error,
    settings_from_args,
)
from nad.services.runtime.log import setup_logging
from nad.services.runtime.node import Node
from nad.services.runtime.ticker import TimeMode

EXIT_USAGE = 2
EXIT_BUS = 3


def add_time_arguments(
    parser: argparse.ArgumentParser, default_period_s: float = CONTROL_TICK
) -> None:
    g = parser.add_argument_group("time")
    g.add_argument(
        "--sim-time",
        action="store_true",
        help="follow nad/clock: fire once per simulation tick with the latest inputs",
    )
    g.add_argument(
        "--lockstep",
        action="store_true",
        help="fire once per nad/clock tick when all inputs of that tick have arrived (deterministic)",
    )
    g.add_argument(
        "--lockstep-timeout",
        type=float,
        default=2.0,
        metavar="S",
        help="fire a lockstep tick anyway after S seconds, with a warning (default 2)",
    )
    g.add_argument(
        "--period",
        type=float,
        default=default_period_s,
        metavar="S",
        help=f"tick period on the wall clock (default {default_period_s})",
    )


def time_mode_from_args(args) -> TimeMode:
    if getattr(args, "lockstep", False):
        return TimeMode.LOCKSTEP
    if getattr(args, "sim_time", False):
        return TimeMode.SIM
    return TimeMode.WALL


def add_low_latency_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--low-latency",
        action="store_true",
        help="keep the CPUs out of deep idle states while running (Linux "
        "/dev/cpu_dma_latency, needs write access): much less wake-up latency "
        "per message, for CPUs that never rest",
    )


def make_parser(prog: str, description: str, *, time: bool = True) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=description)
    add_bus_arguments(parser)
    if time:
        add_time_arguments(parser)
    add_low_latency_argument(parser)
    return parser


@contextlib.contextmanager
def hold_cpus_awake(wanted: bool, log: logging.Logger) -> Iterator[None]:
    """Hold a CpuAwake for the ``with`` block when ``wanted`` (its outcome logged)."""
    if not wanted:
        yield
        return
    with CpuAwake() as awake:
        (log.info if awake.held else log.warning)(awake.describe())
        yield


@runtime_checkable
class OwnLoop(Protocol):
    """What ``build`` returns for a service that drives its own loop (the simulator is the clock)."""

    def run(self) -> None: ...

    def close(self) -> None: ...


Built = Callable[[], None] | OwnLoop | None


def run_service(
    name: str,
    parser: argparse.ArgumentParser,
    build: Callable[[Node, Any], Built],  # Any: the options, or what ``checked`` made of them
    argv: Sequence[str] | None = None,
    args: argparse.Namespace | None = None,
    bus_log: bool = True,
    time_mode: TimeMode | None = None,
    checked: Callable[[argparse.Namespace], Any] | None = None,
) -> int:
    """Parse, open the bus, let ``build`` wire the node, dispatch until a signal, always close.

    ``build`` may raise ``ValueError``/``FileNotFoundError`` for bad arguments (exit 2 with the
    message). It returns None, a cleanup callable that runs before the session closes, or an
    :class:`OwnLoop`, whose ``run`` replaces the node's dispatch loop and whose ``close`` is the
    cleanup. ``bus_log``: also publish the service's log lines on ``log`` (see Node).
    ``time_mode``: the node's, if not the one the time options give. ``checked``: turns the
    options into the service's typed settings before the bus is opened (a ``ValueError`` or
    ``FileNotFoundError`` there is a usage error, so a bad option is named even with no router
    running); ``build`` then gets those settings instead of the options.
    """
    if args is None:
        args = parser.parse_args(argv)
    setup_logging(args.log_level)
    log = logging.getLogger(name)
    try:
        settings = settings_from_args(args)
    except BusConfigError as err:
        parser.error(str(err))
    options: Any = args
    if checked is not None:
        try:
            options = checked(args)
        except (ValueError, FileNotFoundError) as err:
            print(f"{parser.prog}: error: {err}", file=sys.stderr)
            return EXIT_USAGE
    node = Node(
        name,
        robot=args.robot,
        settings=settings,
        time_mode=time_mode or time_mode_from_args(args),
        lockstep_timeout_s=getattr(args, "lockstep_timeout", 2.0),
        bus_log=bus_log,
    )
    try:
        node.open()
    except Exception as err:  # zenoh raises its own ZError
        log.error(bus_open_error(err, settings))
        return EXIT_BUS
    with hold_cpus_awake(getattr(args, "low_latency", False), log):
        return _run_built(node, options, build, parser, log)


def _run_built(
    node: Node,
    options: Any,
    build: Callable[[Node, Any], Built],
    parser: argparse.ArgumentParser,
    log: logging.Logger,
) -> int:
    cleanup: Callable[[], None] | None = None
    try:
        try:
            built = build(node, options)
        except (ValueError, FileNotFoundError) as err:
            print(f"{parser.prog}: error: {err}", file=sys.stderr)
            return EXIT_USAGE
        own_loop: OwnLoop | None = None
        if isinstance(built, OwnLoop):
            own_loop = built
            cleanup = built.close
        else:
            cleanup = built
        log.info("running", extra={"fields": {"robot": node.robot, "time": node.time_mode.value}})
        if own_loop is not None:
            node.install_signals()  # kept until node.close(): the loop's cleanup must not be cut short
            own_loop.run()
        else:
            node.run()
        return 0
    finally:
        if cleanup is not None:
            run_cleanup(cleanup, log)
        node.close()
        log.info("stopped")


def run_cleanup(cleanup: Callable[[], None], log: logging.Logger) -> None:
    """A built service's cleanup: a failure is logged, never kept from closing the node."""
    try:
        cleanup()
    except Exception:
        log.exception("cleanup failed")


class ServiceMain(Protocol):
    """A service's console script: ``main()`` reads sys.argv, ``main([...])`` the given options."""

    def __call__(self, argv: Sequence[str] | None = None) -> int: ...


def service_main(
    name: str,
    description: str,
    node_module: ModuleType,
    *,
    time: bool = True,
    bus_log: bool = True,
    time_mode: TimeMode | None = None,
) -> ServiceMain:
    """The console script of a service whose node module offers ``add_arguments`` and
    ``build`` (and optionally ``checked``): ``nad-<name>`` parses its options and runs the node
    (see :func:`run_service`)."""

    def main(argv: Sequence[str] | None = None) -> int:
        parser = make_parser(f"nad-{name}", description, time=time)
        node_module.add_arguments(parser)
        return run_service(
            name,
            parser,
            node_module.build,
            argv,
            bus_log=bus_log,
            time_mode=time_mode,
            checked=getattr(node_module, "checked", None),
        )

    return main
