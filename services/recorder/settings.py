"""The recorder's options: its command line and the typed, checked settings made from it."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

from nad.services.recorder.budget import EVIDENCE_BYTES, QUEUE_BYTES
from nad.services.runtime.config import size_arg
from nad.services.runtime.pairs import parse_pairs

DEFAULT_INCLUDE = ("nad/**",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    _add_what_arguments(parser)
    _add_budget_arguments(parser)
    _add_output_arguments(parser)


def _add_what_arguments(parser: argparse.ArgumentParser) -> None:
    """What to record and into which files (split by size or time)."""
    parser.add_argument("-o", "--out", type=Path, required=True, help="MCAP file to write")
    parser.add_argument(
        "--include",
        action="append",
        metavar="KEYEXPR",
        help="key expressions to record (default nad/**)",
    )
    parser.add_argument(
        "--exclude",
        action="append",
        metavar="PATTERN",
        help="keys not to record (* one chunk, ** any)",
    )
    parser.add_argument(
        "--meta",
        action="append",
        metavar="NAME=VALUE",
        help="run metadata (scenario=, goal=, network_file=PATH, ...), repeatable",
    )
    parser.add_argument(
        "--flush-interval",
        type=float,
        default=0.5,
        metavar="S",
        help="write the chunk in progress at least every S s (default 0.5): a crash loses at most that",
    )
    parser.add_argument(
        "--split-size", type=int, default=None, metavar="BYTES", help="start a new file after BYTES"
    )
    parser.add_argument(
        "--split-duration", type=float, default=None, metavar="S", help="start a new file after S s"
    )


def _add_budget_arguments(parser: argparse.ArgumentParser) -> None:
    """How much the recorder holds in memory and writes as evidence."""
    parser.add_argument(
        "--queue-size",
        type=int,
        default=100_000,
        help="messages the queue between bus and file holds at most (default 100000)",
    )
    parser.add_argument(
        "--queue-bytes",
        type=size_arg,
        default=QUEUE_BYTES,
        metavar="SIZE",
        help=f"payload bytes that queue holds at most: 512K, 32M, 1G ... (default "
        f"{QUEUE_BYTES >> 20}M); more is dropped and counted as loss",
    )
    parser.add_argument(
        "--evidence-bytes",
        type=size_arg,
        default=EVIDENCE_BYTES,
        metavar="SIZE",
        help=f"bytes of malformed or oversize payloads to write as evidence at most "
        f"(default {EVIDENCE_BYTES >> 20}M); later ones are counted as skipped",
    )


def _add_output_arguments(parser: argparse.ArgumentParser) -> None:
    """An existing file, Foxglove's types, the log time base and the progress line."""
    parser.add_argument("--overwrite", action="store_true", help="replace an existing recording")
    parser.add_argument(
        "--next-free",
        action="store_true",
        help="if OUT exists, record to OUT-1.mcap, OUT-2.mcap, ... (the first free name) "
        "instead of refusing: a restarted recorder keeps what it wrote before",
    )
    parser.add_argument(
        "--foxglove",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also write Foxglove's own types derived from the bus: transforms, 3D scene, "
        "camera calibration and annotations, log (default on)",
    )
    parser.add_argument(
        "--epoch-time",
        action="store_true",
        help="log times on an epoch base: header.stamp + the recorder's start time, so a "
        "sim-time run shows a real date in Foxglove (default: the stamps as they are)",
    )
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=sys.stderr.isatty(),
        help="progress line (default: on a terminal)",
    )


@dataclass(frozen=True)
class RecorderSettings:
    """The recorder service's options: output path, include and exclude key patterns, run metadata,
    flush, split and queue limits, and what to do with an existing file."""

    out: Path
    include: tuple[str, ...] = DEFAULT_INCLUDE
    exclude: tuple[str, ...] = ()
    meta: dict[str, str] = field(default_factory=dict)  # run metadata, NAME=VALUE parsed
    flush_interval: float = 0.5
    split_size: int | None = None
    split_duration: float | None = None
    queue_size: int = 100_000
    queue_bytes: int = QUEUE_BYTES
    evidence_bytes: int = EVIDENCE_BYTES
    overwrite: bool = False
    next_free: bool = False
    foxglove: bool = True
    epoch_time: bool = False
    progress: bool = False

    def __post_init__(self) -> None:
        if self.next_free and self.overwrite:
            raise ValueError("--next-free and --overwrite: choose one")
        if not self.flush_interval > 0:
            raise ValueError(f"--flush-interval must be > 0 s, got {self.flush_interval}")
        if self.split_size is not None and self.split_size <= 0:
            raise ValueError(f"--split-size must be > 0 bytes, got {self.split_size}")
        if self.split_duration is not None and not self.split_duration > 0:
            raise ValueError(f"--split-duration must be > 0 s, got {self.split_duration}")
        if self.queue_size < 1:
            raise ValueError(f"--queue-size must be >= 1, got {self.queue_size}")
        if self.queue_bytes < 1:
            raise ValueError(f"--queue-bytes must be >= 1 byte, got {self.queue_bytes}")
        if self.evidence_bytes < 0:
            raise ValueError(f"--evidence-bytes must be >= 0 bytes, got {self.evidence_bytes}")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RecorderSettings:
        return cls(
            out=args.out,
            include=tuple(args.include or DEFAULT_INCLUDE),
            exclude=tuple(args.exclude or ()),
            meta=parse_pairs(args.meta, "--meta"),
            flush_interval=args.flush_interval,
            split_size=args.split_size,
            split_duration=args.split_duration,
            queue_size=args.queue_size,
            queue_bytes=args.queue_bytes,
            evidence_bytes=args.evidence_bytes,
            overwrite=args.overwrite,
            next_free=args.next_free,
            foxglove=args.foxglove,
            epoch_time=args.epoch_time,
            progress=args.progress,
        )
