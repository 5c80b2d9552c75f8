"""Recover a recording a crash cut short: every intact record rewritten into a finished file.

Schemas, channels, metadata and attachments are kept; messages keep their log time, publish
time, sequence and bytes. A truncated file never got its ``nad.loss`` record, so loss is counted
again from the recovered payload headers (queue drops of that run are unknown).
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.writer import Writer

from nad.services.recorder.channels import account
from nad.services.recorder.errors import RecordingError
from nad.services.recorder.loss import LOSS_METADATA, LossTracker
from nad.services.recorder.scan import ScanResult, scan_records

RECOVER_METADATA = "nad.recover"


@dataclass
class RecoverReport:
    """What a recovery kept and what it lost: bytes read, records rewritten per kind, corrupt
    chunks and records, whether loss was rebuilt, and why reading stopped."""

    source: str
    output: str
    source_bytes: int
    good_bytes: int
    complete: bool
    messages: int
    chunks: int
    corrupt_chunks: int
    corrupt_records: int
    schemas: int
    channels: int
    metadata: int
    attachments: int
    orphan_messages: int
    loss_rebuilt: bool
    stop_reason: str

    def to_dict(self) -> dict:
        return asdict(self)

    def format(self) -> str:
        state = "finished (had a footer)" if self.complete else f"cut short: {self.stop_reason}"
        lines = [
            f"source:    {self.source}  ({self.source_bytes} bytes, {state})",
            f"intact:    {self.good_bytes} bytes ({self.good_bytes / max(self.source_bytes, 1):.1%})",
            f"recovered: {self.messages} messages in {self.chunks} chunks, {self.channels} channels, "
            f"{self.schemas} schemas, {self.metadata} metadata, {self.attachments} attachments",
            f"output:    {self.output}",
        ]
        if self.corrupt_chunks or self.corrupt_records:
            lines.append(
                f"skipped:   {self.corrupt_chunks} corrupt chunks, "
                f"{self.corrupt_records} corrupt records"
            )
        if self.orphan_messages:
            lines.append(
                f"dropped:   {self.orphan_messages} messages whose channel record was lost"
            )
        if self.loss_rebuilt:
            lines.append("loss:      recounted from the recovered headers (queue drops unknown)")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format()


def default_output(src: str | Path) -> Path:
    src = Path(src)
    return src.with_name(f"{src.stem}_recovered{src.suffix or '.mcap'}")


def recover(
    src: str | Path, dst: str | Path | None = None, *, overwrite: bool = False
) -> RecoverReport:
    """Rewrite every complete record of ``src`` into the finished file ``dst``.

    dst defaults to ``<stem>_recovered.mcap`` beside the source; an existing dst is refused unless
    ``overwrite``. The output appears only once it is complete (written to a temporary name first).
    """
    src = Path(src)
    dst = default_output(src) if dst is None else Path(dst)
    if not src.is_file():
        raise RecordingError(f"{src}: no such file")
    if dst.resolve() == src.resolve():
        raise RecordingError(f"{dst}: output would overwrite the source; choose another name")
    if dst.exists() and not overwrite:
        raise RecordingError(f"{dst}: already exists; choose another name or overwrite")
    partial = dst.with_name(dst.name + ".partial")
    try:
        with open(src, "rb") as f_in, open(partial, "wb") as f_out:
            report = _copy(f_in, f_out, src, dst)
        os.replace(partial, dst)
    finally:
        partial.unlink(missing_ok=True)
    return report


class _RecordCopier:
    """Copies intact records into a new file: ids renumbered, a message of an unknown channel
    counted as an orphan, the loss table recounted from the copied message headers."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.started = False
        self.schema_ids: dict[int, int] = {}
        self.channel_ids: dict[int, int] = {}
        self.channels: dict[int, Channel] = {}  # by new id, for the loss accounting
        self.tracker = LossTracker()
        self.counts = {"messages": 0, "metadata": 0, "attachments": 0, "orphans": 0}
        self.had_loss = False

    def start(self, profile: str = "", library: str = "nad-recorder (recovered)") -> None:
        if not self.started:
            self.writer.start(profile=profile, library=library)
            self.started = True

    def copy(self, record: object) -> None:
        if isinstance(record, Header):
            self.start(record.profile, record.library)
            return
        self.start()
        writer, counts = self.writer, self.counts
        if isinstance(record, Message):
            new_id = self.channel_ids.get(record.channel_id)
            if new_id is None:
                counts["orphans"] += 1
                return
            writer.add_message(
                new_id, record.log_time, record.data, record.publish_time, record.sequence
            )
            counts["messages"] += 1
            account(self.tracker, self.channels[new_id], record.data)
        elif isinstance(record, Schema) and record.id not in self.schema_ids:
            self.schema_ids[record.id] = writer.register_schema(
                record.name, record.encoding, record.data
            )
        elif isinstance(record, Channel) and record.id not in self.channel_ids:
            new_id = writer.register_channel(
                record.topic,
                record.message_encoding,
                self.schema_ids.get(record.schema_id, 0),
                dict(record.metadata),
            )
            self.channel_ids[record.id] = new_id
            self.channels[new_id] = record
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, dict(record.metadata))
            counts["metadata"] += 1
            self.had_loss = self.had_loss or record.name == LOSS_METADATA
        elif isinstance(record, Attachment):
            writer.add_attachment(
                record.create_time, record.log_time, record.name, record.media_type, record.data
            )
            counts["attachments"] += 1


def _copy(f_in, f_out, src: Path, dst: Path) -> RecoverReport:
    result = ScanResult()
    writer = Writer(f_out)
    copier = _RecordCopier(writer)
    for record in scan_records(f_in, result):
        copier.copy(record)
    copier.start()
    counts, had_loss = copier.counts, copier.had_loss
    if not had_loss:
        writer.add_metadata(LOSS_METADATA, copier.tracker.summary(rebuilt=True).to_metadata())
    report = RecoverReport(
        source=str(src),
        output=str(dst),
        source_bytes=result.size,
        good_bytes=result.good_bytes,
        complete=result.complete,
        messages=counts["messages"],
        chunks=result.chunks,
        corrupt_chunks=result.corrupt_chunks,
        corrupt_records=result.corrupt_records,
        schemas=len(copier.schema_ids),
        channels=len(copier.channel_ids),
        metadata=counts["metadata"],
        attachments=counts["attachments"],
        orphan_messages=counts["orphans"],
        loss_rebuilt=not had_loss,
        stop_reason=result.stop_reason,
    )
    writer.add_metadata(
        RECOVER_METADATA,
        {
            "source": src.name,
            "complete": str(result.complete).lower(),
            "messages": str(report.messages),
            "source_bytes": str(result.size),
            "good_bytes": str(result.good_bytes),
            "stop_reason": result.stop_reason,
        },
    )
    writer.finish()
    return report
