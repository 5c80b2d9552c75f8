"""Loss accounting: sequence gaps per (key, source) plus the counts the recorder node reports.

Every bus message carries ``header.seq``, a per-publisher counter starting at 0. A jump of n
counts n missing; a message that later fills a hole counts as out of order (and is no longer
missing); a seq already seen counts as a duplicate; a return to 0 is a publisher restart (a new
epoch), not a gap. The first seq seen is not a gap either: a recorder that joins late cannot tell
messages it never subscribed to from lost ones.

Besides: what the recorder's own bounds cost. Dropped by its queue (full, in messages or bytes),
oversize (over the key's ``max_bytes``, recorded unparsed as evidence) and skipped (malformed or
oversize payloads past the evidence budget: counted, not written).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace

from nad.bus_schemas.header import peek_header

# Holes remembered per stream so that a late message can be recognised as filling one; a hole
# older than this is forgotten and a message filling it counts as a duplicate instead.
MAX_HOLES = 64

LOSS_METADATA = "nad.loss"


class SeqTracker:
    """Sequence state of one (key, source) stream. Fast path: seq == last + 1."""

    __slots__ = (
        "first",
        "last",
        "holes",
        "received",
        "missing",
        "duplicates",
        "out_of_order",
        "epochs",
        "segment_first",
    )

    def __init__(self) -> None:
        self.first = -1
        self.segment_first = -1  # first seq seen in the current file of a split set
        self.last = -1
        self.holes: list[list[int]] = []  # [start, end) ranges of missing seq, oldest first
        self.received = 0
        self.missing = 0
        self.duplicates = 0
        self.out_of_order = 0
        self.epochs = 0

    def observe(self, seq: int) -> None:
        self.received += 1
        last = self.last
        if seq == last + 1 and last >= 0:
            self.last = seq
        elif last < 0:
            self.first = self.last = seq
            self.epochs = 1
        elif seq > last:
            self.missing += seq - last - 1
            self.holes.append([last + 1, seq])
            if len(self.holes) > MAX_HOLES:
                del self.holes[0]
            self.last = seq
        elif seq == 0 and last > 0:
            self.epochs += 1
            self.holes.clear()
            self.last = 0
        elif self._fill_hole(seq):
            self.missing -= 1
            self.out_of_order += 1
        else:
            self.duplicates += 1

    def _fill_hole(self, seq: int) -> bool:
        for i in range(len(self.holes) - 1, -1, -1):
            start, end = self.holes[i]
            if start <= seq < end:
                pieces = [r for r in ([start, seq], [seq + 1, end]) if r[0] < r[1]]
                self.holes[i : i + 1] = pieces
                return True
        return False


@dataclass
class StreamLoss:
    """What one publisher's stream on one key looked like to the recorder."""

    key: str
    source: str
    received: int = 0
    missing: int = 0
    duplicates: int = 0
    out_of_order: int = 0
    epochs: int = 0
    first_seq: int = -1
    last_seq: int = -1


_STREAM_COUNTS = ("received", "missing", "duplicates", "out_of_order", "epochs")


class _Total:
    """A read-only total of a loss summary: one count summed over its streams, or a table of
    counts by key summed."""

    def __init__(self, table: str, count: str | None = None) -> None:
        self.table, self.count = table, count

    def __get__(self, summary: object, owner: object = None) -> int:
        values = getattr(summary, self.table)
        if self.count is None:
            return sum(values.values())
        return sum(getattr(stream, self.count) for stream in values)


@dataclass
class LossSummary:
    """Everything the recorder knows was lost or odd. ``rebuilt``: counted afterwards from the
    recorded headers (a recovered or foreign file), so the node's queue drops are unknown."""

    streams: list[StreamLoss] = field(default_factory=list)
    dropped_queue: dict[str, int] = field(default_factory=dict)
    malformed: dict[str, int] = field(default_factory=dict)
    rebuilt: bool = False
    oversize: dict[str, int] = field(default_factory=dict)  # recorded unparsed, over max_bytes
    skipped: dict[str, int] = field(default_factory=dict)  # past the evidence budget, not written

    missing = _Total("streams", "missing")
    duplicates = _Total("streams", "duplicates")
    out_of_order = _Total("streams", "out_of_order")
    dropped = _Total("dropped_queue")
    malformed_total = _Total("malformed")
    oversize_total = _Total("oversize")
    skipped_total = _Total("skipped")

    @property
    def lost(self) -> int:
        """Messages that never reached the file: sequence gaps plus queue overflow."""
        return self.missing + self.dropped

    def stream(self, key: str, source: str) -> StreamLoss | None:
        return next((s for s in self.streams if s.key == key and s.source == source), None)

    def merged(self, later: LossSummary) -> LossSummary:
        """This summary followed by ``later`` (e.g. the next file of a split set)."""
        by_id = {(s.key, s.source): replace(s) for s in self.streams}
        for s in later.streams:
            mine = by_id.get((s.key, s.source))
            if mine is None:
                by_id[(s.key, s.source)] = replace(s)
                continue
            for name in _STREAM_COUNTS:
                setattr(mine, name, getattr(mine, name) + getattr(s, name))
            mine.last_seq = s.last_seq
        return LossSummary(
            streams=sorted(by_id.values(), key=lambda s: (s.key, s.source)),
            dropped_queue=_add_counts(self.dropped_queue, later.dropped_queue),
            malformed=_add_counts(self.malformed, later.malformed),
            rebuilt=self.rebuilt or later.rebuilt,
            oversize=_add_counts(self.oversize, later.oversize),
            skipped=_add_counts(self.skipped, later.skipped),
        )

    def since(self, earlier: LossSummary) -> LossSummary:
        """What happened after ``earlier`` was taken (a snapshot of the same run)."""
        before = {(s.key, s.source): s for s in earlier.streams}
        streams = []
        for s in self.streams:
            old = before.get((s.key, s.source))
            if old is None:
                streams.append(replace(s))
                continue
            delta = replace(s, **{n: getattr(s, n) - getattr(old, n) for n in _STREAM_COUNTS})
            delta.first_seq = -1  # unknown here; LossTracker.segment_summary fills it in
            if delta.received:
                streams.append(delta)
        return LossSummary(
            streams=streams,
            dropped_queue=_sub_counts(self.dropped_queue, earlier.dropped_queue),
            malformed=_sub_counts(self.malformed, earlier.malformed),
            rebuilt=self.rebuilt,
            oversize=_sub_counts(self.oversize, earlier.oversize),
            skipped=_sub_counts(self.skipped, earlier.skipped),
        )

    def to_dict(self) -> dict:
        return {
            "missing": self.missing,
            "duplicates": self.duplicates,
            "out_of_order": self.out_of_order,
            "dropped_queue_total": self.dropped,
            "malformed_total": self.malformed_total,
            "oversize_total": self.oversize_total,
            "skipped_total": self.skipped_total,
            "rebuilt": self.rebuilt,
            "streams": [asdict(s) for s in self.streams],
            "dropped_queue": dict(self.dropped_queue),
            "malformed": dict(self.malformed),
            "oversize": dict(self.oversize),
            "skipped": dict(self.skipped),
        }

    def to_metadata(self) -> dict[str, str]:
        """MCAP metadata values are strings: totals flat (readable in ``mcap info``), details as JSON."""
        return {
            "format": "1",
            "missing": str(self.missing),
            "duplicates": str(self.duplicates),
            "out_of_order": str(self.out_of_order),
            "dropped_queue_total": str(self.dropped),
            "malformed_total": str(self.malformed_total),
            "oversize_total": str(self.oversize_total),
            "skipped_total": str(self.skipped_total),
            "rebuilt": "true" if self.rebuilt else "false",
            "streams": json.dumps([asdict(s) for s in self.streams], separators=(",", ":")),
            "dropped_queue": json.dumps(self.dropped_queue, separators=(",", ":")),
            "malformed": json.dumps(self.malformed, separators=(",", ":")),
            "oversize": json.dumps(self.oversize, separators=(",", ":")),
            "skipped": json.dumps(self.skipped, separators=(",", ":")),
        }

    @classmethod
    def from_metadata(cls, data: dict[str, str], where: str = "?") -> LossSummary:
        """Parse a ``nad.loss`` record; a bad field raises ValueError naming ``where`` and the field."""

        def load(name: str, kind: type, absent: str | None = None):
            try:
                value = json.loads(data[name] if absent is None else data.get(name, absent))
            except KeyError:
                raise ValueError(f"{where}: {LOSS_METADATA} lacks field {name!r}") from None
            except json.JSONDecodeError as err:
                raise ValueError(
                    f"{where}: {LOSS_METADATA} field {name!r} is not JSON ({err})"
                ) from None
            if not isinstance(value, kind):
                raise ValueError(
                    f"{where}: {LOSS_METADATA} field {name!r} must be a JSON {kind.__name__}"
                )
            return value

        try:
            streams = [StreamLoss(**s) for s in load("streams", list)]
        except TypeError as err:
            raise ValueError(
                f"{where}: {LOSS_METADATA} field 'streams' has a bad entry ({err})"
            ) from None
        return cls(
            streams=streams,
            dropped_queue={str(k): int(v) for k, v in load("dropped_queue", dict).items()},
            malformed={str(k): int(v) for k, v in load("malformed", dict).items()},
            rebuilt=data.get("rebuilt") == "true",
            # recordings made before the evidence budget have neither
            oversize={str(k): int(v) for k, v in load("oversize", dict, "{}").items()},
            skipped={str(k): int(v) for k, v in load("skipped", dict, "{}").items()},
        )

    def table(self) -> str:
        """Human-readable loss table, one row per (key, source), then per-key recorder counts."""
        head = ("key", "source", "received", "missing", "dup", "late", "epochs", "first", "last")
        rows = [head] + [
            (
                s.key,
                s.source,
                str(s.received),
                str(s.missing),
                str(s.duplicates),
                str(s.out_of_order),
                str(s.epochs),
                str(s.first_seq),
                str(s.last_seq),
            )
            for s in self.streams
        ]
        lines = _columns(rows, right_from=2)
        for title, counts in (
            ("dropped by the recorder queue", self.dropped_queue),
            ("malformed (no valid header)", self.malformed),
            ("oversize (over the key's max bytes, recorded unparsed)", self.oversize),
            ("skipped (malformed or oversize past the evidence budget)", self.skipped),
        ):
            nonzero = {k: n for k, n in counts.items() if n}
            if nonzero:
                lines.append(f"{title}:")
                lines += [f"  {k}: {n}" for k, n in sorted(nonzero.items())]
        note = "  (counted from the recorded headers: queue drops unknown)" if self.rebuilt else ""
        lines.append(
            f"total: missing {self.missing}, dropped {self.dropped}, duplicates {self.duplicates}, "
            f"late {self.out_of_order}, malformed {self.malformed_total}, oversize {self.oversize_total}, "
            f"skipped {self.skipped_total}{note}"
        )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()


class LossTracker:
    """Collects sequence state and recorder counts for a whole run."""

    def __init__(self) -> None:
        self.streams: dict[tuple[str, str], SeqTracker] = {}
        self.dropped_queue: dict[str, int] = {}
        self.malformed: dict[str, int] = {}
        self.oversize: dict[str, int] = {}
        self.skipped: dict[str, int] = {}

    def observe(self, key: str, source: str, seq: int) -> None:
        tracker = self.streams.get((key, source))
        if tracker is None:
            tracker = self.streams[(key, source)] = SeqTracker()
        if tracker.segment_first < 0:
            tracker.segment_first = seq
        tracker.observe(seq)

    @property
    def missing(self) -> int:
        return sum(t.missing for t in self.streams.values())

    def count_malformed(self, key: str) -> None:
        self.malformed[key] = self.malformed.get(key, 0) + 1

    def count_dropped(self, key: str, n: int) -> None:
        self.dropped_queue[key] = self.dropped_queue.get(key, 0) + n

    def count_oversize(self, key: str) -> None:
        self.oversize[key] = self.oversize.get(key, 0) + 1

    def count_skipped(self, key: str, n: int = 1) -> None:
        self.skipped[key] = self.skipped.get(key, 0) + n

    def observe_payload(self, key: str, payload: bytes) -> None:
        """Account one recorded payload by its header (malformed if it has no valid one)."""
        header = peek_header(payload)
        if header is None:
            self.count_malformed(key)
        else:
            self.observe(key, header.source, header.seq)

    def summary(self, rebuilt: bool = False) -> LossSummary:
        streams = [
            StreamLoss(
                k,
                src,
                **{count: getattr(t, count) for count in _STREAM_COUNTS},
                first_seq=t.first,
                last_seq=t.last,
            )
            for (k, src), t in sorted(self.streams.items())
        ]
        return LossSummary(
            streams,
            dict(self.dropped_queue),
            dict(self.malformed),
            rebuilt,
            dict(self.oversize),
            dict(self.skipped),
        )

    def segment_summary(self, start: LossSummary) -> LossSummary:
        """Counts since ``start`` (the snapshot taken when the current file began)."""
        part = self.summary().since(start)
        for s in part.streams:
            s.first_seq = self.streams[(s.key, s.source)].segment_first
        return part

    def start_segment(self) -> LossSummary:
        """Snapshot at the start of a new file; pass it to :meth:`segment_summary` at its end."""
        for tracker in self.streams.values():
            tracker.segment_first = -1
        return self.summary()


def _add_counts(a: dict[str, int], b: dict[str, int]) -> dict[str, int]:
    out = dict(a)
    for k, n in b.items():
        out[k] = out.get(k, 0) + n
    return out


def _sub_counts(a: dict[str, int], b: dict[str, int]) -> dict[str, int]:
    return {k: n - b.get(k, 0) for k, n in a.items() if n - b.get(k, 0)}


def _columns(rows: Sequence[tuple[str, ...]], right_from: int) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return [
        "  ".join(
            c.rjust(w) if i >= right_from else c.ljust(w)
            for i, (c, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()
        for row in rows
    ]
