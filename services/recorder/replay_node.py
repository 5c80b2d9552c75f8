"""``nad replay``: publish a recording's messages on the bus with their recorded timing.

Like ``ros2 bag play``: ``--rate`` (0 = as fast as possible), ``--loop``, ``--include``/``--exclude``,
``--start``/``--duration`` offsets, ``--remap`` of the robot name, ``--clock`` to republish the
recorded ``nad/clock`` so that nodes under ``--sim-time`` follow the replay. Payload bytes go out
exactly as recorded, on publishers that block rather than drop.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import zenoh

from nad.bus_schemas import MSGPACK, topic_for_key, wire, wire_encoding
from nad.services.recorder.cli import add_replay_arguments, replay_options_from_args
from nad.services.recorder.replay import ReplayOptions, run_schedule, schedule
from nad.services.runtime import Node


class RawPublishers:
    """One zenoh publisher per replayed key, declared on first use."""

    def __init__(self, node: Node):
        self.node = node
        self._pubs: dict[str, tuple[zenoh.Publisher, type | None]] = {}

    def publish(self, key: str, payload: bytes) -> None:
        entry = self._pubs.get(key)
        if entry is None:
            t = topic_for_key(key)
            enc = zenoh.Encoding(wire_encoding(t.type)) if t else zenoh.Encoding.APPLICATION_JSON
            pub = self.node.require_session().declare_publisher(
                key, encoding=enc, congestion_control=zenoh.CongestionControl.BLOCK
            )
            # a msgpack type's key may replay JSON frames of an old recording: label each as it is
            entry = self._pubs[key] = (
                pub,
                t.type if t is not None and wire(t.type) == MSGPACK else None,
            )
        pub, binary_type = entry
        label = None if binary_type is None else zenoh.Encoding(wire_encoding(binary_type, payload))
        pub.put(payload, encoding=label)

    def undeclare(self) -> None:
        for pub, _ in self._pubs.values():
            pub.undeclare()


@dataclass(frozen=True)
class ReplaySettings:
    """The replay service's options: the recording, what and how to replay, the delay before the
    first message (s) and whether to print progress."""

    file: Path
    options: ReplayOptions
    delay_s: float = 0.5
    progress: bool = False

    def __post_init__(self) -> None:
        if not self.file.exists():
            raise FileNotFoundError(f"{self.file}: no such recording")
        if self.delay_s < 0:
            raise ValueError(f"--delay must be >= 0, got {self.delay_s}")


class Replay:
    """The replay as a service with its own loop (see services.runtime.service.run_service)."""

    def __init__(self, node: Node, settings: ReplaySettings):
        self.node, self.file, self.options = node, settings.file, settings.options
        self.delay_s, self.progress = settings.delay_s, settings.progress
        self.pubs = RawPublishers(node)
        self.sent = 0
        self._t0 = self._shown = 0.0

    def _publish(self, key: str, payload: bytes) -> None:
        self.pubs.publish(key, payload)
        self.sent += 1
        now = time.monotonic()
        if self.progress and now - self._shown >= 0.5:
            self._shown = now
            print(
                f"\rreplayed {self.sent} messages in {now - self._t0:.1f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )

    def run(self) -> None:
        time.sleep(self.delay_s)  # let late subscribers join, as ros2 bag play --delay
        self._t0 = time.monotonic()
        n = run_schedule(
            schedule(self.file, self.options), self._publish, stop=lambda: self.node.stopping
        )
        if self.progress:
            print(file=sys.stderr)
        self.node.log.info(f"replayed {n} messages in {time.monotonic() - self._t0:.2f} s")

    def close(self) -> None:
        self.pubs.undeclare()


def checked(args: argparse.Namespace) -> ReplaySettings:
    return ReplaySettings(args.file, replay_options_from_args(args), args.delay, args.progress)


def build(node: Node, settings: ReplaySettings) -> Replay:
    return Replay(node, settings)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="MCAP recording")
    add_replay_arguments(parser)
    parser.add_argument(
        "--delay", type=float, default=0.5, metavar="S", help="wait S s before the first message"
    )
    parser.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=sys.stderr.isatty()
    )
