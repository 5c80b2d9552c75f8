"""The simulator's options: its command line and the typed, checked settings made from it."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from nad.bus_schemas.robot import CONTROL_TICK

UNTIL_GOAL_SETTLE = 10  # ticks simulated after the goal settled, as nad run does


def add_arguments(parser: argparse.ArgumentParser) -> None:
    _add_clock_arguments(parser)
    _add_world_arguments(parser)


def _add_clock_arguments(parser: argparse.ArgumentParser) -> None:
    """The scenario and the clock: lockstep or a rate, the tick, when to stop, the deadman."""
    parser.add_argument(
        "--scenario",
        required=True,
        help="scenario name in sim/scenarios (task1a, ...) or a TOML file path; the robots "
        "of a [[robots]] scenario go on the bus under their own names (nad/<name>/...), "
        "the one of a [robot] scenario under --robot",
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--lockstep",
        action="store_true",
        help="advance one tick only when that tick's commands arrived (deterministic)",
    )
    mode.add_argument("--rate", type=float, default=1.0, help="real time times R (default 1)")
    parser.add_argument(
        "--tick", type=float, default=CONTROL_TICK, help=f"control tick, s (default {CONTROL_TICK})"
    )
    parser.add_argument(
        "--lockstep-timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="lockstep: step anyway after S s without commands, with a warning (default 5)",
    )
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S", help="stop after S s of sim time"
    )
    parser.add_argument(
        "--deadman",
        type=float,
        default=0.5,
        metavar="S",
        help="real time on the bus: stop the wheels when no wheel command came for S wall "
        "seconds (default 0.5; the bridge does the same on a robot)",
    )
    parser.add_argument(
        "--until-goal",
        action="store_true",
        help=f"end {UNTIL_GOAL_SETTLE} ticks after the goal is reached, failed or cancelled "
        "(org/goal/status); a new goal before then keeps it going",
    )
    parser.add_argument(
        "--camera-every", type=int, default=1, metavar="N", help="publish a frame every N ticks"
    )


def _add_world_arguments(parser: argparse.ArgumentParser) -> None:
    """Whom to wait for, the realism, the trajectory picture and the serial robot."""
    parser.add_argument(
        "--wait-for",
        default="",
        metavar="SERVICES",
        help="comma-separated services to wait for before the first tick; ROBOT/SERVICE "
        "for another robot's (a scenario of several robots)",
    )
    parser.add_argument("--wait-timeout", type=float, default=30.0, metavar="S")
    parser.add_argument(
        "--realism",
        metavar="PROFILE",
        help="realism profile (ideal, webcam, harsh, or a TOML file) instead of the "
        "scenario's [realism] table; its ranges are drawn from the scenario's seed",
    )
    parser.add_argument(
        "--trajectory", type=Path, help="write the top-down trajectory PNG here at exit"
    )
    parser.add_argument(
        "--serial-pty",
        action="store_true",
        help="emulate the robot's serial firmware on a pseudo-terminal (prints its path); "
        "commands then come from the serial line, and proximity, odometry and gripper "
        "go out on it instead of the bus (camera, truth and clock stay on the bus)",
    )
    parser.add_argument(
        "--serial-link",
        type=Path,
        metavar="PATH",
        help="with --serial-pty: also make PATH a symlink to the pty (a stable name)",
    )


@dataclass(frozen=True)
class SimSettings:
    """The simulator service's checked options: scenario, clock (rate, tick, lockstep), run length,
    camera rate, services to wait for and the serial-robot link."""

    scenario: str
    lockstep: bool = False
    rate: float = 1.0
    tick: float = CONTROL_TICK
    lockstep_timeout: float = 5.0
    duration: float | None = None
    deadman: float = 0.5
    until_goal: bool = False
    camera_every: int = 1
    wait_for: tuple[str, ...] = ()
    wait_timeout: float = 30.0
    trajectory: Path | None = None
    serial_pty: bool = False
    serial_link: Path | None = None
    realism: str | None = None  # a profile name or path; None: the scenario's own [realism]

    def __post_init__(self) -> None:
        """Each option on its own, then the combinations the simulator cannot run."""
        for option, value in (
            ("--rate", self.rate),
            ("--tick", self.tick),
            ("--lockstep-timeout", self.lockstep_timeout),
            ("--deadman", self.deadman),
        ):
            if not value > 0:
                raise ValueError(f"{option} must be > 0, got {value}")
        if self.duration is not None and self.duration < 0:
            raise ValueError(f"--duration must be >= 0, got {self.duration}")
        if self.camera_every < 1:
            raise ValueError("--camera-every must be >= 1")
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
        return cls(
            scenario=args.scenario,
            lockstep=args.lockstep,
            rate=args.rate,
            tick=args.tick,
            lockstep_timeout=args.lockstep_timeout,
            duration=args.duration,
            deadman=args.deadman,
            until_goal=args.until_goal,
            camera_every=args.camera_every,
            wait_for=tuple(s for s in args.wait_for.split(",") if s),
            wait_timeout=args.wait_timeout,
            trajectory=args.trajectory,
            serial_pty=args.serial_pty,
            serial_link=args.serial_link,
            realism=args.realism,
        )

    @classmethod
    def from_argv(cls, argv: Sequence[str]) -> SimSettings:
        """The settings ``nad-sim ARGV`` runs with (its own parser, so the defaults agree)."""
        parser = argparse.ArgumentParser(prog="nad-sim")
        add_arguments(parser)
        return cls.from_args(parser.parse_args(list(argv)))
