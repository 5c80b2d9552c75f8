"""RecordingWriter: bus messages into MCAP files, with bounded loss on a crash and loss accounting.

Pure file I/O: the recorder node hands over (key, payload, receive time); nothing here touches the
bus. One channel per key, the key's JSON Schema from bus_schemas, payload bytes written exactly
as received (a msgpack payload, the camera frame, behind a 4-byte length: see channels.py).
``log_time`` is the message's ``header.stamp`` (sim or wall time, the time base every plot
should use; one clock per file, see clock.py) and ``publish_time`` the receive time.
"""

from __future__ import annotations

import functools
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, Writer

from nad import bus_schemas
from nad.bus_schemas.header import Header, peek_header
from nad.services.recorder.budget import EvidenceBudget
from nad.services.recorder.channels import (
    MALFORMED_ENCODING_FIELD,
    MALFORMED_FIELD,
    MALFORMED_PREFIX,
    MESSAGE_ENCODING,
    MSGPACK_ENCODING,
    RAW_ENCODING,
    SCHEMA_ENCODING,
    TYPE_FIELD,
    WIRE_FIELD,
    WRAPPED_ENCODING,
    WRAPPED_SCHEMA_ENCODING,
    spec_for_key,
    wrap,
)
from nad.services.recorder.clock import FileClock, clock_of
from nad.services.recorder.loss import LOSS_METADATA, LossSummary, LossTracker
from nad.services.recorder.run_metadata import RUN_METADATA

SEGMENT_METADATA = "nad.segment"
# Channel metadata marking a channel the recorder derived (not a bus key; replay skips it).
DERIVED_FIELD = "nad.derived"
LIBRARY = "nad-recorder"

_COMPRESSIONS = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
_JSON_ENCODINGS = frozenset({"json", "application/json", "text/json"})
_MSGPACK_ENCODINGS = frozenset({"msgpack", "application/msgpack", "application/x-msgpack"})
_U64 = 1 << 64
_U32_MASK = 0xFFFFFFFF
_DEFAULT_CHUNK = 1024 * 1024
_MAX_PENDING = 1000  # headerless messages held back waiting for the first stamp


def segment_path(base: str | Path, index: int) -> Path:
    """File ``index`` of a split set: ``run.mcap``, ``run_001.mcap``, ``run_002.mcap``, ..."""
    base = Path(base)
    return base if index == 0 else base.with_name(f"{base.stem}_{index:03d}{base.suffix}")


def existing_segments(base: str | Path) -> list[Path]:
    """``run_NNN.mcap`` siblings of ``run.mcap`` that exist, in order (the base not included)."""
    base = Path(base)
    pattern = re.compile(re.escape(base.stem) + r"_(\d{3,})" + re.escape(base.suffix) + "$")
    if not base.parent.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in base.parent.iterdir() if (m := pattern.match(p.name))]
    return [p for _, p in sorted(found)]


def next_free_name(base: str | Path) -> Path:
    """``base`` if neither it nor a split set of it exists, else ``run-1.mcap``, ``run-2.mcap``,
    ...: the first free one, so a restarted recorder never overwrites what it wrote before."""
    base = Path(base)
    candidate, n = base, 0
    while candidate.exists() or existing_segments(candidate):
        n += 1
        candidate = base.with_name(f"{base.stem}-{n}{base.suffix}")
    return candidate


@dataclass(frozen=True)
class RecorderStats:
    """Progress of a recording. ``rate``/``byte_rate`` cover the time since the previous call."""

    messages: int
    bytes: int
    rate: float
    byte_rate: float
    gaps: int
    dropped: int
    malformed: int
    skipped: int
    flushed_messages: int
    files: int
    path: str
    elapsed_s: float

    def line(self) -> str:
        return (
            f"{self.messages} msgs  {self.bytes / 1e6:.1f} MB  {self.rate:.0f} msg/s  "
            f"{self.byte_rate / 1e6:.2f} MB/s  gaps {self.gaps}  dropped {self.dropped}  "
            f"malformed {self.malformed}  skipped {self.skipped}  file {self.files}: {self.path}"
        )


class RecordingWriter:
    """Write bus messages to ``path`` (and ``<stem>_001.mcap``, ... when splitting).

    flush_interval_s: the chunk in progress is written out at least this often (checked on every
        ``write`` and ``tick``), so a SIGKILL loses at most that much; None = only full chunks.
    split_size: start a new file once the current one holds this many bytes (written, compressed;
        the chunk size is capped at a quarter of it so a file overshoots by at most one chunk).
    split_duration: start a new file once log time passes this many seconds since its first message.
    clock: monotonic seconds, for flush timing and rates (inject a fake one in tests).
    overwrite: replace an existing recording of that name, stale split files included; else refuse.
    time_offset_ns: added to ``header.stamp`` for the log time (an epoch base for a sim-time run,
        so viewers show a date); payloads stay as received.
    evidence: the bytes of malformed and oversize payloads it writes at most (later ones are
        counted as skipped); None: no bound.
    Thread-safe: writes, ticks and ``count_dropped`` may come from different threads.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        metadata: dict[str, str],
        flush_interval_s: float | None = 0.5,
        split_size: int | None = None,
        split_duration: float | None = None,
        compression: str = "zstd",
        clock: Callable[[], float] = time.monotonic,
        chunk_size: int = _DEFAULT_CHUNK,
        overwrite: bool = False,
        time_offset_ns: int = 0,
        evidence: EvidenceBudget | None = None,
    ):
        if compression not in _COMPRESSIONS:
            raise ValueError(
                f"compression {compression!r} not allowed; use one of {sorted(_COMPRESSIONS)}"
            )
        if flush_interval_s is not None and flush_interval_s < 0:
            raise ValueError(f"flush_interval_s must be >= 0 or None, got {flush_interval_s}")
        if split_size is not None and split_size <= 0:
            raise ValueError(f"split_size must be a positive number of bytes, got {split_size}")
        if split_duration is not None and split_duration <= 0:
            raise ValueError(f"split_duration must be positive seconds, got {split_duration}")
        for name, value in metadata.items():
            if not isinstance(name, str) or not isinstance(value, str):
                raise TypeError(
                    f"metadata must map str to str; field {name!r} is {type(value).__name__}"
                )
        self._offset = time_offset_ns
        self.evidence = evidence or EvidenceBudget(None)
        self._base = Path(path)
        self._prepare_target(overwrite)
        self._metadata = dict(metadata)
        self._flush_interval = flush_interval_s
        self._split_size = split_size
        self._split_ns = None if split_duration is None else int(split_duration * 1e9)
        self._compression = _COMPRESSIONS[compression]
        self._chunk_size = (
            chunk_size if split_size is None else max(4096, min(chunk_size, split_size // 4))
        )
        self._clock = clock
        self._lock = threading.Lock()
        self._loss = LossTracker()
        self._paths: list[Path] = []
        self._messages = self._bytes = self._flushed_messages = self._after_close = 0
        self._derived = 0
        self._last_log: int | None = None  # newest header-based log time written
        self.file_clock = FileClock()
        # Messages waiting for a log time: headerless ones before the first stamp, wall-clock log
        # lines before the file's clock is decided (see _Pending).
        self._pending: list[_Pending] = []
        self._started = self._last_flush = clock()
        self._last_stats = (self._started, 0, 0)
        self._closed = False
        self._summary: LossSummary | None = None
        self._open_segment()

    # -- public API ---------------------------------------------------------------------------

    def write(
        self,
        key: str,
        payload: bytes,
        receive_ns: int,
        encoding: str | None = None,
        oversize: bool = False,
    ) -> bool:
        """Record one message; False if it was malformed or ``oversize``. Never raises on a bad payload.

        encoding: the sample's encoding as a string; None, "" (the payload's first byte tells), a
        JSON one such as ``application/json;nad.Odometry.v1`` or a msgpack one (the camera frame)
        means a bus message: the header gives log time, seq and loss accounting, the key's schema
        the channel (one per key and message encoding). Malformed (counted per key, written byte
        for byte to ``malformed/<key>``): a bus payload without a valid header or not in the
        format it claims, or a payload of a registered key in any other encoding. Other keys in another encoding are stored unparsed.
        A message without a header gets the newest stamp written so far as log time; before the
        first stamp it waits (until one comes, the flush interval passes, 1000 wait or the file
        closes; then ``time_offset_ns``), so the wall-clock receive time never stretches the span.
        A malformed payload past the evidence budget is counted as skipped, not written.
        ``oversize``: the caller found it over its key's max bytes (and took it from the budget):
        written unparsed to ``malformed/<key>`` like a malformed one, counted as oversize.
        """
        if type(payload) is not bytes:
            payload = _as_bytes(payload)
        if type(key) is not str:
            key = str(key)  # e.g. a zenoh KeyExpr
        if not 0 <= receive_ns < _U64:
            raise ValueError(f"receive_ns must be a non-negative 64-bit int, got {receive_ns}")
        if encoding is not None and type(encoding) is not str:
            encoding = str(encoding)  # e.g. a zenoh Encoding
        message_encoding = bus_message_encoding(encoding, payload)
        bus_encoded = encoding is None or is_json(encoding) or is_msgpack(encoding)
        with self._lock:
            if self._closed:
                self._after_close += 1
                return True
            header = peek_header(payload) if message_encoding is not None and not oversize else None
            malformed = False
            if (
                header is not None and message_encoding is not None
            ):  # (a header implies an encoding)
                self._write_bus(key, payload, receive_ns, header, message_encoding)
            else:
                malformed = oversize or bus_encoded or bus_schemas.topic_for_key(key) is not None
                if not self._count_unparsed(key, len(payload), malformed, oversize):
                    return False
                self._write_unparsed(key, payload, receive_ns, encoding, malformed)
            if self._flush_interval is not None:
                now = self._clock()
                if now - self._last_flush >= self._flush_interval:
                    self._flush(now)
            return not malformed

    def _write_bus(
        self, key: str, payload: bytes, receive_ns: int, header: Header, message_encoding: str
    ) -> None:
        """A bus message: its header gives log time, seq and loss accounting (under the lock)."""
        log_time = header.stamp + self._offset
        if not 0 <= log_time < _U64:
            log_time = header.stamp
        self._loss.observe(key, header.source, header.seq)
        data = payload if message_encoding == MESSAGE_ENCODING else wrap(payload)
        log_line = _is_log_line(key)
        self.file_clock.decide(header.stamp, log_line)

        def channel() -> int:
            return self._bus_channel(key, message_encoding)

        if self.file_clock.waits(header.stamp, log_line):
            self._wait(_Pending(channel, data, receive_ns, header.seq, len(payload), log_time))
        elif self.file_clock.is_foreign(header.stamp) and self._last_log is not None:
            self.file_clock.foreign += 1  # at the file's time: one clock per file
            if self._split_size is not None:
                self._maybe_split(None)
            self._add(channel(), self._last_log, data, receive_ns, header.seq, len(payload))
        else:
            if self._split_size is not None or self._split_ns is not None:
                self._maybe_split(log_time)
            self._add(channel(), log_time, data, receive_ns, header.seq, len(payload))
            self._last_log = log_time
            self._write_pending(log_time)

    def _count_unparsed(self, key: str, size: int, malformed: bool, oversize: bool) -> bool:
        """Count a payload stored unparsed; False: malformed past the evidence budget (skipped)."""
        if oversize:
            self._loss.count_oversize(key)
        elif malformed and not self.evidence.take(size):
            self._loss.count_skipped(key)
            return False
        elif malformed:
            self._loss.count_malformed(key)
        return True

    def _write_unparsed(
        self, key: str, payload: bytes, receive_ns: int, encoding: str | None, malformed: bool
    ) -> None:
        """A payload stored byte for byte: malformed ones under ``malformed/<key>``, a foreign
        encoding on its own key; at the newest log time, or waiting for the first one."""
        if malformed:
            spec = (
                MALFORMED_PREFIX + key,
                RAW_ENCODING,
                {MALFORMED_FIELD: key, MALFORMED_ENCODING_FIELD: encoding or MESSAGE_ENCODING},
            )
        else:
            spec = (key, str(encoding), {})
        if self._last_log is None:
            self._wait(_Pending(functools.partial(self._raw_channel, *spec), payload, receive_ns))
        else:
            if self._split_size is not None:
                self._maybe_split(None)
            self._add(self._raw_channel(*spec), self._last_log, payload, receive_ns, 0)

    def write_derived(
        self,
        topic: str,
        schema: tuple[str, str, bytes],
        payload: bytes,
        log_time: int,
        publish_time: int,
    ) -> None:
        """Record a message the recorder made itself (a Foxglove type derived from the bus).

        schema: (name, encoding, data), e.g. ("foxglove.SceneUpdate", "protobuf", descriptor set);
        the channel's message encoding follows the schema's. Outside loss accounting: such
        messages have no header and cannot go missing on the bus.
        """
        with self._lock:
            if self._closed:
                self._after_close += 1
                return
            stamp = log_time - self._offset  # on the clock of the bus message it came from
            log_line = topic.endswith("/log")

            def channel() -> int:
                return self._derived_channel(topic, schema)

            if self.file_clock.waits(stamp, log_line):
                self._wait(
                    _Pending(channel, payload, publish_time, own_log_time=log_time, derived=True)
                )
                return
            if self.file_clock.is_foreign(stamp) and self._last_log is not None:
                log_time = self._last_log
            self._add_derived(channel(), log_time, payload, publish_time)

    def tick(self) -> None:
        """Flush if the interval has passed; the node calls this when no messages arrive."""
        with self._lock:
            if self._closed or self._flush_interval is None:
                return
            now = self._clock()
            if now - self._last_flush >= self._flush_interval:
                self._flush(now)

    def flush(self) -> None:
        """Write out the chunk in progress now."""
        with self._lock:
            if not self._closed:
                self._flush(self._clock())

    def count_dropped(self, key: str, n: int) -> None:
        """The node's bounded queue dropped ``n`` messages of ``key`` before they reached us."""
        if n < 0:
            raise ValueError(f"dropped count must be >= 0, got {n}")
        with self._lock:
            if n:
                self._loss.count_dropped(key, n)

    def count_skipped(self, key: str, n: int) -> None:
        """The node skipped ``n`` oversize payloads of ``key``: the evidence budget was spent."""
        with self._lock:
            if n:
                self._loss.count_skipped(key, n)

    def stats(self) -> RecorderStats:
        with self._lock:
            now = self._clock()
            t0, m0, b0 = self._last_stats
            dt = now - t0
            self._last_stats = (now, self._messages, self._bytes)
            return RecorderStats(
                messages=self._messages,
                bytes=self._bytes,
                rate=(self._messages - m0) / dt if dt > 0 else 0.0,
                byte_rate=(self._bytes - b0) / dt if dt > 0 else 0.0,
                gaps=self._loss.missing,
                dropped=sum(self._loss.dropped_queue.values()),
                malformed=sum(self._loss.malformed.values()),
                skipped=sum(self._loss.skipped.values()),
                flushed_messages=self._flushed_messages,
                files=len(self._paths),
                path=str(self._paths[-1]),
                elapsed_s=now - self._started,
            )

    def loss(self) -> LossSummary:
        """Loss so far (the whole run, every file)."""
        with self._lock:
            return self._loss.summary()

    @property
    def paths(self) -> list[Path]:
        """Files written so far, in order."""
        return list(self._paths)

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> LossSummary:
        """Write loss accounting and the summary, finish the file. Safe to call twice."""
        with self._lock:
            if not self._closed:
                self._write_pending(None, final=True)
                self._closed = True
                self._summary = self._loss.summary()
                self._finish_segment(next_name="")
            assert self._summary is not None
            return self._summary

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals ----------------------------------------------------------------------------

    def _prepare_target(self, overwrite: bool) -> None:
        stale = existing_segments(self._base)
        if self._base.exists() or stale:
            if not overwrite:
                raise FileExistsError(
                    f"recording {self._base} already exists; choose another name or overwrite"
                )
            for p in stale:  # left over from a longer split set; would join ours when read
                p.unlink()
        self._base.parent.mkdir(parents=True, exist_ok=True)

    def _open_segment(self) -> None:
        path = segment_path(self._base, len(self._paths))
        self._file = open(path, "wb")  # noqa: SIM115 - lives until the segment is finished
        self._paths.append(path)
        self._mcap = Writer(self._file, chunk_size=self._chunk_size, compression=self._compression)
        self._mcap.start(profile="", library=LIBRARY)
        self._mcap.add_metadata(RUN_METADATA, self._metadata)
        self._channels: dict[tuple[str, str | None], int] = {}
        self._schemas: dict[str, int] = {}
        self._segment_messages = 0
        self._segment_start_log: int | None = None
        self._segment_snapshot = self._loss.start_segment()
        self._file.flush()

    def _finish_segment(self, next_name: str) -> None:
        try:
            part = self._loss.segment_summary(self._segment_snapshot)
            self._mcap.add_metadata(LOSS_METADATA, part.to_metadata())
            self._mcap.add_metadata(
                SEGMENT_METADATA,
                {
                    "index": str(len(self._paths) - 1),
                    "first": self._base.name,
                    "next": next_name,
                    "messages": str(self._segment_messages),
                },
            )
            self._mcap.finish()
        finally:
            self._file.close()
        self._flushed_messages = self._messages

    def _maybe_split(self, stamp: int | None) -> None:
        due = (
            self._split_size is not None
            and self._segment_messages > 0
            and self._file.tell() >= self._split_size
        )
        if stamp is not None and self._split_ns is not None:
            if self._segment_start_log is None:
                self._segment_start_log = stamp
            elif stamp - self._segment_start_log >= self._split_ns:
                due = True
        if due:
            self._finish_segment(next_name=segment_path(self._base, len(self._paths)).name)
            self._open_segment()
            self._segment_start_log = stamp

    def _add(
        self,
        channel: int,
        log_time: int,
        payload: bytes,
        receive_ns: int,
        seq: int,
        size: int | None = None,
    ) -> None:
        """size: the bus payload's length (``payload`` may be its wrapper)."""
        self._mcap.add_message(channel, log_time, payload, receive_ns, seq & _U32_MASK)
        self._segment_messages += 1
        self._messages += 1
        self._bytes += len(payload) if size is None else size

    def _add_derived(self, channel: int, log_time: int, payload: bytes, publish_time: int) -> None:
        self._mcap.add_message(channel, log_time, payload, publish_time, 0)
        self._segment_messages += 1
        self._derived += 1

    def _derived_channel(self, topic: str, schema: tuple[str, str, bytes]) -> int:
        channel = self._channels.get((topic, "derived"))
        if channel is None:
            name, encoding, data = schema
            schema_id = self._schemas.get(name, 0)
            if not schema_id:
                schema_id = self._mcap.register_schema(name=name, encoding=encoding, data=data)
                self._schemas[name] = schema_id
            channel = self._mcap.register_channel(
                topic=topic,
                message_encoding=encoding,
                schema_id=schema_id,
                metadata={DERIVED_FIELD: "true"},
            )
            self._channels[(topic, "derived")] = channel
        return channel

    def _wait(self, entry: _Pending) -> None:
        self._pending.append(entry)
        if len(self._pending) >= _MAX_PENDING:  # bounded memory without a flush interval
            self._write_pending(None, final=True)

    def _write_pending(self, log_time: int | None, final: bool = False) -> None:
        """Write what waits at ``log_time``; None: headerless messages at the time offset, and
        (``final``) waiting log lines at their own stamps, else they wait on."""
        pending, self._pending = self._pending, []
        for p in pending:
            if p.own_log_time is not None and self.file_clock.kind == clock_of(
                p.own_log_time - self._offset
            ):
                at = p.own_log_time  # a log line that waited, on the file's clock after all
            elif log_time is not None:
                at = log_time
            elif p.own_log_time is None:
                at = self._offset
            elif final:
                at = p.own_log_time
            else:
                self._pending.append(p)
                continue
            if p.derived:
                self._add_derived(p.channel(), at, p.payload, p.receive_ns)
            else:
                self._add(p.channel(), at, p.payload, p.receive_ns, p.seq, p.size)

    def _bus_channel(self, key: str, message_encoding: str = MESSAGE_ENCODING) -> int:
        """The key's channel: bus JSON with its type's schema (id 0 outside the registry), or a
        msgpack payload's ros1 wrapper."""
        slot = (key, None if message_encoding == MESSAGE_ENCODING else message_encoding)
        channel = self._channels.get(slot)
        if channel is not None:
            return channel
        spec = spec_for_key(key, message_encoding)
        wrapped = message_encoding != MESSAGE_ENCODING
        schema_id = 0
        if spec.schema_name:
            schema_id = self._schemas.get(spec.schema_name, 0)
            if not schema_id:
                schema_id = self._mcap.register_schema(
                    name=spec.schema_name,
                    data=spec.schema_data,
                    encoding=WRAPPED_SCHEMA_ENCODING if wrapped else SCHEMA_ENCODING,
                )
                self._schemas[spec.schema_name] = schema_id
        meta = {TYPE_FIELD: spec.type_name} if spec.type_name else {}
        if wrapped:
            meta[WIRE_FIELD] = message_encoding
        channel = self._channels[slot] = self._mcap.register_channel(
            topic=key,
            message_encoding=WRAPPED_ENCODING if wrapped else message_encoding,
            schema_id=schema_id,
            metadata=meta,
        )
        return channel

    def _raw_channel(self, topic: str, encoding: str, metadata: dict[str, str]) -> int:
        """A schemaless channel of unparsed payloads (malformed ones, or another encoding)."""
        channel = self._channels.get((topic, encoding))
        if channel is None:
            channel = self._channels[(topic, encoding)] = self._mcap.register_channel(
                topic=topic, message_encoding=encoding, schema_id=0, metadata=metadata
            )
        return channel

    def _flush(self, now: float) -> None:
        self._write_pending(None)  # a crash loses no more of them than of the rest
        self._mcap.flush()
        self._last_flush = now
        self._flushed_messages = self._messages


@dataclass
class _Pending:
    """A message waiting for its log time. channel: gives its channel id in the file it goes
    to; own_log_time: None for a headerless message, else (a wall-clock log line waiting for
    the file's clock) the log time it has if none other comes."""

    channel: Callable[[], int]
    payload: bytes
    receive_ns: int
    seq: int = 0
    size: int | None = None
    own_log_time: int | None = None
    derived: bool = False


def _is_log_line(key: str) -> bool:
    t = bus_schemas.topic_for_key(key)
    return t is not None and t.suffix == "log"


@functools.cache
def is_json(encoding: str) -> bool:
    return encoding == "" or encoding.split(";", 1)[0].strip().lower() in _JSON_ENCODINGS


@functools.cache
def is_msgpack(encoding: str) -> bool:
    return encoding.split(";", 1)[0].strip().lower() in _MSGPACK_ENCODINGS


def bus_message_encoding(encoding: str | None, payload: bytes) -> str | None:
    """The MCAP message encoding of a bus payload ("json" or "msgpack"), or None if the sample's
    encoding is neither, or names one the payload is not in (None/"": the payload says)."""
    fmt = bus_schemas.payload_wire(payload)
    if encoding is None or encoding == "":
        claimed = fmt
    elif is_json(encoding):
        claimed = bus_schemas.JSON
    elif is_msgpack(encoding):
        claimed = bus_schemas.MSGPACK
    else:
        return None
    if claimed != fmt:
        return None
    return MESSAGE_ENCODING if fmt == bus_schemas.JSON else MSGPACK_ENCODING


def _as_bytes(payload: object) -> bytes:
    if isinstance(payload, bytearray | memoryview):
        return bytes(payload)
    if isinstance(payload, str):
        return payload.encode()
    raise TypeError(f"payload must be bytes-like, got {type(payload).__name__}")
