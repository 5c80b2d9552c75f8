"""The simulator's options: its command line and the typed, checked settings made from it."""

from __future__ import annotations

import argparse
import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.runtime.option_fields import (
    Count,
    NonNegative,
    Positive,
    add_field_options,
    check_bounds,
    option,
    seconds,
    settings_from_args,
)
from nad.sim.realism.spec import profile_choices

UNTIL_GOAL_SETTLE = 10  # ticks simulated after the goal settled, as nad run does


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_field_options(parser, SimSettings)


def _names(text: str) -> tuple[str, ...]:
    return tuple(s for s in text.split(",") if s)


@dataclass(frozen=True)
class SimSettings:
    """The simulator service's checked options: scenario, clock (rate, tick, lockstep), run length,
    camera rate, services to wait for and the serial-robot link. Each field is its option
    (``nad-sim --help`` in this order; the clock first, then the world)."""

    scenario: str = field(
        metadata=option(
            "scenario name in sim/scenarios (task1a, ...) or a TOML file path; the robots "
            "of a [[robots]] scenario go on the bus under their own names (nad/<name>/...), "
            "the one of a [robot] scenario under --robot",
            required=True,
        )
    )
    lockstep: bool = field(
        default=False,
        metadata=option(
            "advance one tick only when that tick's commands arrived (deterministic)",
            exclusive="mode",
        ),
    )
    rate: Positive = field(
        default=1.0, metadata=option("real time times R (default 1)", exclusive="mode")
    )
    tick: Positive = field(
        default=CONTROL_TICK,
        metadata=option(f"control tick, s (default {CONTROL_TICK})"),
    )
    lockstep_timeout: Positive = seconds(
        5.0, "lockstep: step anyway after S s without commands, with a warning (default 5)"
    )
    duration: NonNegative | None = seconds(None, "stop after S s of sim time")
    deadman: Positive = seconds(
        0.5,
        "real time on the bus: stop the wheels when no wheel command came for S wall "
        "seconds (default 0.5; the bridge does the same on a robot)",
    )
    until_goal: bool = field(
        default=False,
        metadata=option(
            f"end {UNTIL_GOAL_SETTLE} ticks after the goal is reached, failed or cancelled "
            "(org/goal/status); a new goal before then keeps it going"
        ),
    )
    camera_every: Count = field(
        default=1, metadata=option("publish a frame every N ticks", metavar="N")
    )
    wait_for: tuple[str, ...] = field(
        default=(),
        metadata=option(
            "comma-separated services to wait for before the first tick; ROBOT/SERVICE "
            "for another robot's (a scenario of several robots)",
            type=_names,
            metavar="SERVICES",
        ),
    )
    wait_timeout: float = seconds(30.0)
    realism: str | None = field(  # a profile name or path; None: the scenario's own [realism]
        default=None,
        metadata=option(
            f"realism profile ({profile_choices()}, or a TOML file) instead of the "
            "scenario's [realism] table; its ranges are drawn from the scenario's seed",
            metavar="PROFILE",
        ),
    )
    trajectory: Path | None = field(
        default=None,
        metadata=option("write the top-down trajectory PNG here at exit"),
    )
    serial_pty: bool = field(
        default=False,
        metadata=option(
            "emulate the robot's serial firmware on a pseudo-terminal (prints its path); "
            "commands then come from the serial line, and proximity, odometry and gripper "
            "go out on it instead of the bus (camera, truth and clock stay on the bus)"
        ),
    )
    serial_link: Path | None = field(
        default=None,
        metadata=option(
            "with --serial-pty: also make PATH a symlink to the pty (a stable name)",
            metavar="PATH",
        ),
    )

    def __post_init__(self) -> None:
        """Each option on its own (its annotation's bound), then the combinations the simulator
        cannot run."""
        check_bounds(self)
        if self.camera_every > 1 and self.lockstep:
            raise ValueError(
                "--camera-every > 1 needs --rate: in lockstep every tick waits for its frame's detections"
            )
        if self.serial_pty and self.lockstep:
            raise ValueError(
                "--serial-pty runs in real time (--rate); the serial robot knows no lockstep"
            )
        if self.serial_link is not None and not self.serial_pty:
            raise ValueError("--serial-link needs --serial-pty")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> SimSettings:
        return settings_from_args(cls, args)

    @classmethod
    def from_argv(cls, argv: Sequence[str]) -> SimSettings:
        """The settings ``nad-sim ARGV`` runs with (its own parser, so the defaults agree)."""
        return cls.from_args(_argv_parser().parse_args(list(argv)))


@functools.cache
def _argv_parser() -> argparse.ArgumentParser:
    """nad-sim's options, made once a process: building the parser (each option's help looked
    up through gettext) cost an evaluation run's set-up more than parsing with it, and parsing
    leaves a parser as it was."""
    parser = argparse.ArgumentParser(prog="nad-sim")
    add_arguments(parser)
    return parser
