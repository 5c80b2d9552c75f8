"""Reading recordings: messages in file or log-time order, and ``info`` for one file or a split set.

A path names a recording: a single ``.mcap`` file, the first file of a split set (``run.mcap``
brings ``run_001.mcap``, ... along), or a directory of ``.mcap`` files.
"""

from __future__ import annotations

import heapq
import json
import struct
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Literal, NamedTuple

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema

from nad.services.recorder.channels import TYPE_FIELD, WIRE_FIELD, account, bus_payload
from nad.services.recorder.errors import NotMcap, RecordingError
from nad.services.recorder.loss import LOSS_METADATA, LossSummary, LossTracker
from nad.services.recorder.recover import RecoverReport, recover
from nad.services.recorder.scan import ScanResult, scan_records
from nad.services.recorder.writer import existing_segments

__all__ = [
    "ChannelInfo",
    "FileInfo",
    "Info",
    "RecordedMessage",
    "RecordingError",
    "RecoverReport",
    "info",
    "open_recording",
    "recording_files",
    "recover",
]

Order = Literal["file", "log_time"]


class RecordedMessage(NamedTuple):
    """One message read back: its key, log and publish time (ns), payload bytes and schema name."""

    key: str
    log_time: int
    publish_time: int
    payload: bytes
    schema_name: str


def recording_files(path: str | Path, split_set: bool = True) -> list[Path]:
    """The files a recording path stands for (see the module docstring)."""
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix == ".mcap" and p.is_file())
        if not files:
            raise RecordingError(f"{path}: directory holds no .mcap files")
        return files
    if not path.is_file():
        raise RecordingError(f"{path}: no such recording")
    return [path, *existing_segments(path)] if split_set else [path]


def open_recording(
    path: str | Path, *, order: Order = "file", split_set: bool = True
) -> Iterator[RecordedMessage]:
    """Iterate the messages of a finished recording.

    order: ``"file"`` = as stored (files in sequence), ``"log_time"`` = by log time across all files.
    A truncated file raises RecordingError naming it, before anything is yielded: recover it first.
    """
    if order not in ("file", "log_time"):
        raise ValueError(f"order must be 'file' or 'log_time', got {order!r}")
    files = recording_files(path, split_set)
    for f in files:
        _check_finished(f)
    if order == "file" or len(files) == 1:
        return _chain(files, log_time_order=order == "log_time")
    return _merged(files)


def _chain(files: list[Path], log_time_order: bool) -> Iterator[RecordedMessage]:
    for path in files:
        yield from _messages(path, log_time_order)


def _merged(files: list[Path]) -> Iterator[RecordedMessage]:
    streams = [_messages(p, log_time_order=True) for p in files]
    yield from heapq.merge(*streams, key=lambda m: m.log_time)


def _messages(path: Path, log_time_order: bool) -> Iterator[RecordedMessage]:
    with open(path, "rb") as f:
        try:
            for schema, channel, message in make_reader(f).iter_messages(
                log_time_order=log_time_order
            ):
                yield RecordedMessage(
                    channel.topic,
                    message.log_time,
                    message.publish_time,
                    bus_payload(channel, message.data),
                    schema.name if schema else "",
                )
        except (McapError, ValueError, OSError, struct.error) as err:
            raise RecordingError(f"{path}: unreadable ({err})") from err


def _check_finished(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            make_reader(f).get_summary()
    except (McapError, ValueError, OSError, struct.error) as err:
        raise RecordingError(
            f"{path}: not a finished MCAP file ({err}); if a crash cut it short, "
            f"run `nad recover {path}`"
        ) from None


# -- info --------------------------------------------------------------------------------------


@dataclass
class ChannelInfo:
    """One channel of a recording: key, message type, schema, encoding and message count."""

    key: str
    type_name: str
    schema_name: str
    message_encoding: str
    messages: int = 0


@dataclass
class FileInfo:
    """One file of a recording: path, size, message count, time span (ns) and whether it was cut short."""

    path: str
    size: int
    messages: int
    start_ns: int
    end_ns: int
    truncated: bool = False
    note: str = ""


@dataclass
class Info:
    """What ``nad info`` reports: the files, channels, message count, time span, loss
    summary and metadata of a recording (one file or a split set)."""

    files: list[FileInfo]
    channels: list[ChannelInfo]
    messages: int
    start_ns: int
    end_ns: int
    loss: LossSummary | None
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.messages else 0.0

    @property
    def truncated(self) -> bool:
        return any(f.truncated for f in self.files)

    def to_dict(self) -> dict:
        return {
            "files": [asdict(f) for f in self.files],
            "messages": self.messages,
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "duration_s": self.duration_s,
            "truncated": self.truncated,
            "channels": [asdict(c) for c in self.channels],
            "loss": self.loss.to_dict() if self.loss else None,
            "metadata": self.metadata,
        }

    def format(self) -> str:
        lines = []
        for f in self.files:
            flag = "  TRUNCATED: " + f.note if f.truncated else ""
            lines.append(f"file:      {f.path}  ({_size(f.size)}, {f.messages} messages){flag}")
        lines.append(f"messages:  {self.messages}")
        lines.append(f"start:     {_when(self.start_ns)}")
        lines.append(f"end:       {_when(self.end_ns)}")
        lines.append(f"duration:  {self.duration_s:.3f} s")
        for name, data in self.metadata.items():
            if name == LOSS_METADATA:
                continue
            shown = ", ".join(f"{k}={v}" for k, v in data.items() if v != "")
            lines.append(f"{name}: {shown}")
        rows = [("key", "type", "schema", "messages", "rate")] + [
            (
                c.key,
                c.type_name or "-",
                c.schema_name or "(schemaless)",
                str(c.messages),
                f"{c.messages / self.duration_s:.1f}/s" if self.duration_s > 0 else "-",
            )
            for c in self.channels
        ]
        widths = [max(len(r[i]) for r in rows) for i in range(5)]
        lines.append("channels:")
        for r in rows:
            lines.append(
                "  "
                + "  ".join(
                    c.rjust(w) if i >= 3 else c.ljust(w)
                    for i, (c, w) in enumerate(zip(r, widths, strict=True))
                ).rstrip()
            )
        if self.loss is None:
            lines.append("loss: unknown")
        else:
            lines.append("loss:")
            lines += ["  " + line for line in self.loss.table().splitlines()]
        if self.truncated:
            lines.append("warning: truncated file(s); `nad recover FILE` writes a finished copy")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format()


def info(path: str | Path, split_set: bool = True) -> Info:
    """Summarise a recording. Truncated files are scanned as far as they are intact."""
    channels: dict[str, ChannelInfo] = {}
    files: list[FileInfo] = []
    metadata: dict[str, dict[str, str]] = {}
    loss: LossSummary | None = None
    for path_ in recording_files(path, split_set):
        try:
            file_info, file_loss, file_meta = _file_info(path_, channels)
        except NotMcap:
            raise
        except OSError as err:
            raise RecordingError(f"{path_}: cannot read ({err})") from None
        files.append(file_info)
        for name, data in file_meta.items():
            metadata.setdefault(name, data)
        loss = file_loss if loss is None else loss.merged(file_loss)
    counted = [f for f in files if f.messages]
    return Info(
        files=files,
        channels=sorted(channels.values(), key=lambda c: c.key),
        messages=sum(f.messages for f in files),
        start_ns=min((f.start_ns for f in counted), default=0),
        end_ns=max((f.end_ns for f in counted), default=0),
        loss=loss,
        metadata=metadata,
    )


def _file_info(
    path: Path, channels: dict[str, ChannelInfo]
) -> tuple[FileInfo, LossSummary, dict[str, dict[str, str]]]:
    with open(path, "rb") as f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
            meta_records = list(reader.iter_metadata())
        except (McapError, ValueError, struct.error):
            summary = None
        if summary is None or summary.statistics is None:
            return _scanned_info(path, f, channels)
    stats = summary.statistics
    for cid, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        _add_channel(channels, channel, schema, stats.channel_message_counts.get(cid, 0))
    meta = {m.name: dict(m.metadata) for m in meta_records}
    loss = None
    if LOSS_METADATA in meta:
        try:
            loss = LossSummary.from_metadata(meta[LOSS_METADATA], where=str(path))
        except ValueError:
            loss = None
    if loss is None:  # not written by our recorder: count gaps from the payload headers
        loss = _loss_from_file(path)
    return (
        FileInfo(
            str(path),
            path.stat().st_size,
            stats.message_count,
            stats.message_start_time,
            stats.message_end_time,
        ),
        loss,
        meta,
    )


def _scanned_info(
    path: Path, f, channels: dict[str, ChannelInfo]
) -> tuple[FileInfo, LossSummary, dict[str, dict[str, str]]]:
    result = ScanResult()
    schemas: dict[int, Schema] = {}
    chans: dict[int, Channel] = {}
    counts: dict[int, int] = {}
    meta: dict[str, dict[str, str]] = {}
    tracker = LossTracker()
    start, end, total = 0, 0, 0
    for record in scan_records(f, result):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            chans[record.id] = record
        elif isinstance(record, Metadata):
            meta.setdefault(record.name, dict(record.metadata))
        elif isinstance(record, Message) and record.channel_id in chans:
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            start = record.log_time if total == 0 else min(start, record.log_time)
            end = max(end, record.log_time)
            total += 1
            account(tracker, chans[record.channel_id], record.data)
    for cid, channel in chans.items():
        _add_channel(channels, channel, schemas.get(channel.schema_id), counts.get(cid, 0))
    file_info = FileInfo(
        str(path),
        result.size,
        total,
        start,
        end,
        truncated=not result.complete,
        note=result.stop_reason,
    )
    return file_info, tracker.summary(rebuilt=True), meta


def _add_channel(
    channels: dict[str, ChannelInfo], channel: Channel, schema: Schema | None, count: int
) -> None:
    entry = channels.get(channel.topic)
    if entry is None:
        entry = channels[channel.topic] = ChannelInfo(
            key=channel.topic,
            type_name=channel.metadata.get(TYPE_FIELD, ""),
            schema_name=schema.name if schema else "",
            message_encoding=channel.metadata.get(WIRE_FIELD, channel.message_encoding),
        )
    entry.messages += count


def _loss_from_file(path: Path) -> LossSummary:
    tracker = LossTracker()
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            account(tracker, channel, message.data)
    return tracker.summary(rebuilt=True)


def _size(n: int) -> str:
    return f"{n / 1e6:.2f} MB" if n >= 1e6 else f"{n / 1e3:.1f} kB"


def _when(ns: int) -> str:
    seconds = ns / 1e9
    if ns > 10**18:  # after 2001: wall time, show the date too
        return f"{seconds:.3f} s ({datetime.fromtimestamp(seconds, UTC).isoformat()})"
    return f"{seconds:.3f} s"


def dumps(info_: Info) -> str:
    return json.dumps(info_.to_dict(), indent=2, sort_keys=True)
