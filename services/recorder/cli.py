"""``nad info`` and ``nad recover``: file-only recorder commands.

Also helpers for ``nad replay``: :func:`add_replay_arguments` and
:func:`replay_options_from_args` turn the usual rosbag2-like flags into ReplayOptions.
"""

from __future__ import annotations

import argparse
import json
import sys

from nad.services.recorder.errors import RecordingError
from nad.services.recorder.reader import info
from nad.services.recorder.recover import default_output, recover
from nad.services.recorder.replay import ReplayOptions, parse_remap
from nad.services.runtime.subcommands import add_command


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "info", run_info)
    p.add_argument("file", metavar="FILE", help="recording (.mcap), split-set base, or directory")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON instead")
    p.add_argument(
        "--single", action="store_true", help="only FILE itself, not the rest of its split set"
    )

    p = add_command(subparsers, "recover", run_recover)
    p.add_argument("file", metavar="FILE", help="the truncated .mcap file")
    p.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        help="output file (default: FILE's name with _recovered before .mcap)",
    )
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.add_argument("--json", action="store_true", help="print the report as JSON")


def run_info(args: argparse.Namespace) -> int:
    """summarise a recording (channels, counts, duration, loss, run metadata)

    Summarise an MCAP recording: files, channels with types and counts, start/end/duration,
    sequence gaps and queue drops, run metadata. FILE may be the first file of a split set (its
    _001, _002, ... files are included) or a directory. A truncated file is scanned as far as it
    is intact."""
    return _report("nad info", args.json, lambda: info(args.file, split_set=not args.single))


def run_recover(args: argparse.Namespace) -> int:
    """rewrite a crash-truncated recording into a finished, readable file

    Copy every intact record (schemas, channels, messages, metadata) of FILE into a new finished
    MCAP file and report how much was recovered. The loss table is recounted from the recovered
    message headers."""
    out = args.output or default_output(args.file)
    return _report("nad recover", args.json, lambda: recover(args.file, out, overwrite=args.force))


def _report(command: str, as_json: bool, make) -> int:
    """Print what ``make`` returns (text, or JSON with ``as_json``); a bad file is one line."""
    try:
        report = make()
    except (RecordingError, OSError) as err:
        print(f"{command}: {err}", file=sys.stderr)
        return 1
    print(json.dumps(report.to_dict(), indent=2) if as_json else report.format())
    return 0


def add_replay_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``nad replay`` (the replay node's command) that map onto ReplayOptions."""
    p.add_argument(
        "-r",
        "--rate",
        type=float,
        default=1.0,
        help="speed factor (2 = twice as fast); 0 = as fast as possible (default 1)",
    )
    p.add_argument("-l", "--loop", action="store_true", help="start over at the end, forever")
    p.add_argument(
        "--include",
        "--keys",
        action="append",
        default=[],
        metavar="PATTERN",
        help="only keys matching PATTERN (zenoh-style: * one chunk, ** any chunks; "
        "no wildcard = key prefix); repeatable",
    )
    p.add_argument(
        "--exclude",
        action="append",
        default=[],
        metavar="PATTERN",
        help="drop keys matching PATTERN (wins over --include); repeatable",
    )
    p.add_argument(
        "--start",
        type=float,
        default=0.0,
        metavar="S",
        help="begin S seconds after the first message",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="play S seconds of the recording (default: to the end)",
    )
    p.add_argument(
        "--remap",
        action="append",
        default=[],
        metavar="OLD=NEW",
        help="publish nad/OLD/... as nad/NEW/... (robot names); repeatable",
    )
    p.add_argument(
        "--clock",
        action="store_true",
        help="also publish the recorded nad/clock even if --include leaves it out",
    )


def replay_options_from_args(args: argparse.Namespace) -> ReplayOptions:
    """ReplayOptions from :func:`add_replay_arguments` flags; bad values raise ValueError."""
    return ReplayOptions(
        rate=args.rate,
        loop=args.loop,
        include=tuple(args.include),
        exclude=tuple(args.exclude),
        start=args.start,
        duration=args.duration,
        remap=parse_remap(args.remap),
        clock=args.clock,
    )
