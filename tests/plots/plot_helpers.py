"""Shared pieces of the `nad plot` tests: the golden recording, PNG checks, derived recordings."""

from __future__ import annotations

import argparse
import functools
import struct
from collections.abc import Callable
from pathlib import Path

import nad.bus_schemas as bus
from nad.services.recorder.reader import RecordedMessage, info, open_recording
from nad.services.recorder.run_metadata import RUN_METADATA
from nad.services.recorder.writer import RecordingWriter
from nad.tools.commands.plot_cli import register
from tests.helpers.commands import command_parser

GOLDEN = Path(__file__).resolve().parent.parent / "data" / "task1a.mcap"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the IHDR chunk, after checking the PNG signature."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def plot_parser() -> argparse.ArgumentParser:
    return command_parser(register)


@functools.cache
def _golden_in_log_time() -> tuple[RecordedMessage, ...]:
    """The golden recording's messages in log-time order, read once a session (a read takes
    a third of a second, and the tests here read it a dozen times); they are immutable."""
    return tuple(open_recording(GOLDEN, order="log_time"))


def golden_messages(suffix: str) -> list:
    """Decoded golden-file messages of one topic, in log-time order."""
    ty = bus.topic(suffix).type
    return [
        bus.decode(ty, m.payload, m.key)
        for m in _golden_in_log_time()
        if m.key.endswith("/" + suffix)
    ]


def derived_recording(
    path: Path, keep: Callable[[RecordedMessage], bool], metadata: dict[str, str] | None = None
) -> Path:
    """A copy of the golden recording with only the messages ``keep`` accepts."""
    meta = dict(info(GOLDEN).metadata[RUN_METADATA]) if metadata is None else metadata
    with RecordingWriter(path, metadata=meta) as writer:
        for m in _golden_in_log_time():
            if keep(m):
                writer.write(m.key, m.payload, m.publish_time)
    return path
