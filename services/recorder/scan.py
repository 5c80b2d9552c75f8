"""Linear scan of an MCAP file that stops cleanly where a crash truncated it.

mcap's own readers trust the footer (missing after a SIGKILL) or hand back a short record at the
end of the file; this scan frames every record itself and only parses records whose full length
is present, so whatever it yields is intact. A chunk that fails its CRC or decompression is
skipped and counted: the framing around it is still sound.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import BinaryIO

from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from nad.services.recorder.errors import NotMcap

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")
_KEPT = {
    Opcode.HEADER,
    Opcode.SCHEMA,
    Opcode.CHANNEL,
    Opcode.MESSAGE,
    Opcode.CHUNK,
    Opcode.METADATA,
    Opcode.ATTACHMENT,
}


@dataclass
class ScanResult:
    """How far the scan got. ``complete``: the footer was reached (the file was finished)."""

    size: int = 0
    complete: bool = False
    good_bytes: int = 0
    chunks: int = 0
    corrupt_chunks: int = 0
    corrupt_records: int = 0
    stop_reason: str = ""


def scan_records(f: BinaryIO, result: ScanResult) -> Iterator[McapRecord]:
    """Yield Header, Schema, Channel, Message, Metadata and Attachment records, chunks expanded."""
    f.seek(0, io.SEEK_END)
    result.size = size = f.tell()
    f.seek(0)
    if f.read(len(MAGIC)) != MAGIC:
        raise NotMcap(f"{getattr(f, 'name', '?')}: not an MCAP file (wrong magic bytes)")
    pos = result.good_bytes = len(MAGIC)
    while True:
        head = f.read(_RECORD_HEAD.size)
        if len(head) < _RECORD_HEAD.size:
            result.stop_reason = "file ends inside a record header" if head else "no footer"
            return
        opcode, length = _RECORD_HEAD.unpack(head)
        if opcode == 0:
            result.stop_reason = f"corrupt: invalid opcode 0 at offset {pos}, nothing read after it"
            return
        end = pos + _RECORD_HEAD.size + length
        if end > size:
            result.stop_reason = (
                f"record at offset {pos} needs {length} bytes, "
                f"{size - pos - _RECORD_HEAD.size} left"
            )
            return
        if opcode == Opcode.FOOTER:
            result.complete = True
            result.good_bytes = size
            return
        if opcode in _KEPT:
            body = f.read(length)
            yield from _parse(opcode, head + body, result)
        else:
            f.seek(length, io.SEEK_CUR)
        pos = result.good_bytes = end


def _parse(opcode: int, raw: bytes, result: ScanResult) -> Iterator[McapRecord]:
    try:
        record = next(StreamReader(io.BytesIO(raw), skip_magic=True, emit_chunks=True).records)
    except Exception:  # any failure to parse a fully present record means it is corrupt
        result.corrupt_records += 1
        return
    if isinstance(record, Chunk):
        try:
            inner = breakup_chunk(record, validate_crc=True)
        except Exception:  # CRC mismatch or undecodable compressed data
            result.corrupt_chunks += 1
            return
        result.chunks += 1
        yield from inner
    elif isinstance(record, Header | Schema | Channel | Message | Metadata | Attachment):
        yield record
    else:
        result.corrupt_records += 1
