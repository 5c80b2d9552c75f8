"""The recorder's options: its command line and the typed, checked settings made from it."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

from nad.services.recorder.budget import EVIDENCE_BYTES, QUEUE_BYTES
from nad.services.runtime.config import size_arg
from nad.services.runtime.option_fields import (
    Count,
    Positive,
    add_field_options,
    at_least,
    check_bounds,
    option,
    seconds,
    settings_from_args,
)
from nad.services.runtime.pairs import parse_pairs

DEFAULT_INCLUDE = ("nad/**",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_field_options(parser, RecorderSettings)
    parser.add_argument(  # its default is the terminal's, when the parser is made
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=sys.stderr.isatty(),
        help="progress line (default: on a terminal)",
    )


def _repeated(help: str, metavar: str) -> dict:
    """A repeatable option: its values are collected (the field's default when none is given)."""
    return option(help, action="append", metavar=metavar, default=None)


@dataclass(frozen=True)
class RecorderSettings:
    """The recorder service's options: output path, include and exclude key patterns, run metadata,
    flush, split and queue limits, and what to do with an existing file. Each field but
    ``progress`` is its option (``nad-recorder --help`` in this order)."""

    # what to record and into which files (split by size or time)
    out: Path = field(metadata=option("MCAP file to write", short="-o", required=True))
    include: tuple[str, ...] = field(
        default=DEFAULT_INCLUDE,
        metadata=_repeated("key expressions to record (default nad/**)", "KEYEXPR"),
    )
    exclude: tuple[str, ...] = field(
        default=(), metadata=_repeated("keys not to record (* one chunk, ** any)", "PATTERN")
    )
    meta: dict[str, str] = field(  # run metadata, NAME=VALUE parsed
        default_factory=dict,
        metadata=_repeated(
            "run metadata (scenario=, goal=, network_file=PATH, ...), repeatable", "NAME=VALUE"
        ),
    )
    flush_interval: Positive = seconds(
        0.5,
        "write the chunk in progress at least every S s (default 0.5): a crash loses at most that",
    )
    split_size: Count | None = field(
        default=None, metadata=option("start a new file after BYTES", metavar="BYTES")
    )
    split_duration: Positive | None = seconds(None, "start a new file after S s")
    # how much the recorder holds in memory and writes as evidence
    queue_size: Count = field(
        default=100_000,
        metadata=option("messages the queue between bus and file holds at most (default 100000)"),
    )
    queue_bytes: Count = field(
        default=QUEUE_BYTES,
        metadata=option(
            f"payload bytes that queue holds at most: 512K, 32M, 1G ... (default "
            f"{QUEUE_BYTES >> 20}M); more is dropped and counted as loss",
            type=size_arg,
            metavar="SIZE",
        ),
    )
    evidence_bytes: Annotated[int, at_least(0)] = field(
        default=EVIDENCE_BYTES,
        metadata=option(
            f"bytes of malformed or oversize payloads to write as evidence at most "
            f"(default {EVIDENCE_BYTES >> 20}M); later ones are counted as skipped",
            type=size_arg,
            metavar="SIZE",
        ),
    )
    # an existing file, Foxglove's types, the log time base (and the progress line)
    overwrite: bool = field(default=False, metadata=option("replace an existing recording"))
    next_free: bool = field(
        default=False,
        metadata=option(
            "if OUT exists, record to OUT-1.mcap, OUT-2.mcap, ... (the first free name) "
            "instead of refusing: a restarted recorder keeps what it wrote before"
        ),
    )
    foxglove: bool = field(
        default=True,
        metadata=option(
            "also write Foxglove's own types derived from the bus: transforms, 3D scene, "
            "camera calibration and annotations, log (default on)",
            action=argparse.BooleanOptionalAction,
        ),
    )
    epoch_time: bool = field(
        default=False,
        metadata=option(
            "log times on an epoch base: header.stamp + the recorder's start time, so a "
            "sim-time run shows a real date in Foxglove (default: the stamps as they are)"
        ),
    )
    progress: bool = False

    def __post_init__(self) -> None:
        if self.next_free and self.overwrite:
            raise ValueError("--next-free and --overwrite: choose one")
        check_bounds(self)  # each option's, from its annotation

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RecorderSettings:
        return settings_from_args(
            cls,
            args,
            include=tuple(args.include or DEFAULT_INCLUDE),
            exclude=tuple(args.exclude or ()),
            meta=parse_pairs(args.meta, "--meta"),
            progress=args.progress,
        )
