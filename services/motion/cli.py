"""``nad motion ...``: inspect the motion core's binding table and configuration (no bus)."""

from __future__ import annotations

import argparse

from nad.services.motion.binding import lookup, resolve
from nad.services.motion.config import MotionConfig, MotionConfigError, load_motion_config
from nad.services.runtime.subcommands import add_command, add_group, load_or_report


def register(subparsers: argparse._SubParsersAction) -> None:
    sub = add_group(
        subparsers,
        "motion",
        help="motion control: binding table and parameters (offline tools)",
        description="Offline tools of the motion core (no bus).",
    )

    bindings = add_command(sub, "bindings", _bindings)
    bindings.add_argument("labels", nargs="*", metavar="LABEL", help="active motor neuron labels")
    bindings.add_argument("--config", metavar="TOML", help="motion config overriding the defaults")

    config = add_command(sub, "config", _config)
    config.add_argument("config", nargs="?", metavar="TOML", help="motion config file")


def _load(path: str | None) -> MotionConfig | None:
    return load_or_report(load_motion_config, path, MotionConfigError, "nad motion")


def _bindings(args: argparse.Namespace) -> int:
    """print which motor neuron label switches on which motion mode

    Print the declarative binding table (label -> mode, subject). With LABELs, print the modes
    those labels switch on together instead."""
    config = _load(args.config)
    if config is None:
        return 2
    if args.labels:
        for label in args.labels:
            if lookup(label, config.bindings) is None:
                print(f"{label}: not bound (does not move the robot)")
        print(" ".join(resolve(args.labels, config.bindings).labels()) or "(no motion modes)")
        return 0
    for label, binding in config.bindings.items():
        print(f"{label:22s} {binding.mode:9s} {binding.subject or ''}")
    return 0


def _config(args: argparse.Namespace) -> int:
    """validate a motion config file and print the parameters in use

    Load the defaults overridden by TOML (if given), report any wrong field, and print every
    parameter."""
    config = _load(args.config)
    if config is None:
        return 2
    for name in config.__struct_fields__:
        if name != "bindings":
            print(f"{name} = {getattr(config, name)!r}")
    print(f"bindings: {len(config.bindings)} labels (see 'nad motion bindings')")
    return 0
