"""Replay core: a recording becomes a schedule of (due offset, key, payload) for a node to publish.

Pure: no bus, no sleeping in :func:`schedule`. Offsets are seconds of replay time from the start of
playback; the node publishes each message once that much time has passed (:func:`run_schedule`
does the sleep-until with an injectable clock). Filters see the keys as recorded; remapping of
robot names happens after filtering.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from nad.services.recorder.channels import MALFORMED_PREFIX
from nad.services.recorder.keyexpr import KeyFilter
from nad.services.recorder.reader import RecordedMessage, open_recording

CLOCK_KEY = "nad/clock"
DERIVED_PREFIX = "foxglove/"  # channels the recorder derives (services.foxglove.derive)
_FORBIDDEN_IN_NAME = set("/*$?# ")
# Loop period of a one-message window (there is no spacing to take from it).
_SINGLE_MESSAGE_PERIOD_S = 1.0


def parse_remap(items: Iterable[str]) -> tuple[tuple[str, str], ...]:
    """``["khepera=other"]`` -> ``(("khepera", "other"),)``; bad items raise ValueError."""
    pairs = []
    for item in items:
        old, sep, new = item.partition("=")
        old, new = old.strip(), new.strip()
        if not sep or not old or not new:
            raise ValueError(
                f"remap {item!r} must look like OLD=NEW (robot names, e.g. khepera=k2)"
            )
        for name in (old, new):
            bad = _FORBIDDEN_IN_NAME & set(name)
            if bad:
                raise ValueError(
                    f"remap {item!r}: robot name {name!r} may not contain {sorted(bad)}"
                )
        pairs.append((old, new))
    return tuple(pairs)


@dataclass(frozen=True)
class ReplayOptions:
    """rate: replay speed factor (2 = twice as fast); 0 or None = as fast as possible.
    loop: start over at the end, forever. include/exclude: key patterns (see keyexpr).
    start, duration: window in s from the recording's first log time (duration None = to the end).
    remap: (old robot, new robot) pairs: ``nad/old/...`` is published as ``nad/new/...``.
    clock: publish the recorded ``nad/clock`` messages even if ``include`` does not select them.
    """

    rate: float | None = 1.0
    loop: bool = False
    include: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    start: float = 0.0
    duration: float | None = None
    remap: tuple[tuple[str, str], ...] = ()
    clock: bool = False

    def __post_init__(self) -> None:
        if self.rate is not None and not self.rate >= 0:
            raise ValueError(f"rate must be >= 0 (0 = as fast as possible), got {self.rate}")
        if not self.start >= 0:
            raise ValueError(f"start must be >= 0 s, got {self.start}")
        if self.duration is not None and not self.duration > 0:
            raise ValueError(f"duration must be > 0 s, got {self.duration}")
        KeyFilter(self.include, self.exclude)  # raises on a bad pattern, here rather than later
        parse_remap(f"{a}={b}" for a, b in self.remap)


class ScheduledMessage(NamedTuple):
    """A message to replay: when it is due (s after the start), the key to publish on, its
    payload, its recorded log time (ns) and the key it was recorded on."""

    due_s: float
    key: str
    payload: bytes
    log_time: int
    recorded_key: str


Source = (
    str
    | Path
    | Sequence[RecordedMessage]
    | Iterable[RecordedMessage]
    | Callable[[], Iterable[RecordedMessage]]
)


def schedule(recording: Source, options: ReplayOptions | None = None) -> Iterator[ScheduledMessage]:
    """The replay schedule of ``recording``: a path (read in log-time order), a sequence of
    RecordedMessage in log-time order, or a callable returning a fresh such iterable.

    The window starts at ``start`` s after the first message's log time, and a message at
    log time t is due at ``(t - window start) / rate``. With ``loop`` the window repeats every
    ``duration`` s, or, without a duration, every window span plus one mean message spacing, so
    the join keeps the recorded cadence.
    """
    options = options or ReplayOptions()
    opener, sorted_input = _opener(recording, options.loop)
    first_pass = opener()  # a bad path fails here, not at the first next()
    return _schedule(opener, first_pass, sorted_input, options)


def _opener(recording: Source, loop: bool) -> tuple[Callable[[], Iterable[RecordedMessage]], bool]:
    if isinstance(recording, str | Path):
        path = recording
        return (lambda: open_recording(path, order="log_time")), True
    if callable(recording):
        return recording, False
    if loop and not isinstance(recording, Sequence):  # a one-shot iterator cannot be read twice
        kept = list(recording)
        return (lambda: kept), False
    return (lambda: recording), False


def _schedule(
    opener: Callable[[], Iterable[RecordedMessage]],
    first_pass: Iterable[RecordedMessage],
    sorted_input: bool,
    options: ReplayOptions,
) -> Iterator[ScheduledMessage]:
    selected = KeyFilter(options.include, options.exclude)
    renames = dict(options.remap)
    rate = options.rate or 0.0
    start_ns = round(options.start * 1e9)
    span_ns = None if options.duration is None else round(options.duration * 1e9)
    window_start: int | None = None
    period_s = 0.0
    passes = 0
    messages: Iterable[RecordedMessage] = first_pass
    while True:
        count, last_rel = 0, 0.0
        for m in messages:
            if window_start is None:
                window_start = m.log_time + start_ns
            offset = m.log_time - window_start
            if offset < 0:
                continue
            if span_ns is not None and offset >= span_ns:
                if sorted_input:
                    break
                continue
            if m.key.startswith((DERIVED_PREFIX, MALFORMED_PREFIX)):
                continue  # made by the recorder, or payloads no subscriber could decode
            if not (selected(m.key) or (options.clock and m.key == CLOCK_KEY)):
                continue
            last_rel = offset / 1e9
            due = (passes * period_s + last_rel) / rate if rate else 0.0
            yield ScheduledMessage(due, _remap(m.key, renames), m.payload, m.log_time, m.key)
            count += 1
        if not options.loop or count == 0:
            return
        if passes == 0:
            period_s = _loop_period(options.duration, last_rel, count)
        passes += 1
        messages = opener()


def _loop_period(duration: float | None, last_rel: float, count: int) -> float:
    if duration is not None:
        return duration
    if count > 1 and last_rel > 0:
        return last_rel + last_rel / (count - 1)
    return _SINGLE_MESSAGE_PERIOD_S


def _remap(key: str, renames: dict[str, str]) -> str:
    if not renames:
        return key
    parts = key.split("/", 2)
    if len(parts) == 3 and parts[0] == "nad" and parts[1] in renames:
        return f"nad/{renames[parts[1]]}/{parts[2]}"
    return key


def run_schedule(
    messages: Iterable[ScheduledMessage],
    publish: Callable[[str, bytes], None],
    *,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    stop: Callable[[], bool] | None = None,
    max_sleep_s: float = 0.1,
) -> int:
    """Publish each message when its due offset has passed; returns how many were published.

    Sleeps at most ``max_sleep_s`` at a time so that ``stop()`` is honoured promptly. Being late
    never skips a message: a slow publisher makes playback lag, it does not drop.
    """
    began = clock()
    published = 0
    for m in messages:
        while True:
            if stop is not None and stop():
                return published
            wait = began + m.due_s - clock()
            if wait <= 0:
                break
            sleep(min(wait, max_sleep_s))
        publish(m.key, m.payload)
        published += 1
    return published
