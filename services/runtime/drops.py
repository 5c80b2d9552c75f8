"""What a node dropped, by cause: counted, logged once per event, summed up at close."""

from __future__ import annotations

import logging
import threading
from collections import Counter
from dataclasses import dataclass, field

from nad.services.runtime.log import kv, logged_fields

# Logged on close when anything was dropped (nothing logged: nothing dropped); nad run reads it.
DROPPED_INPUT = "closing with dropped input"
DROPPED_FIELDS = ("malformed", "oversize", "inbox_overflow", "handler_errors")
_OVERFLOW_REPORTS = (1, 10, 100, 1000)  # then every 10,000: a flood must not flood the log


def _reported(n: int) -> bool:
    return n in _OVERFLOW_REPORTS or n % 10000 == 0


@dataclass
class Drops:
    """A node's counts of what it dropped (malformed, oversize, inbox overflow, failed handlers),
    each logged once per cause."""

    log: logging.Logger
    malformed: Counter[str] = field(default_factory=Counter)  # per key
    oversize: Counter[str] = field(default_factory=Counter)  # per key: over its type's max_bytes
    inbox_overflow: int = 0
    handler_errors: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock)  # counts from Zenoh's threads
    _oversize_total: int = 0

    def total(self) -> int:
        return (
            sum(self.malformed.values())
            + sum(self.oversize.values())
            + self.inbox_overflow
            + self.handler_errors
        )

    def malformed_message(
        self, key: str, reason: str, what: str = "dropped malformed message"
    ) -> None:
        self.malformed[key] += 1
        self.log.warning(f"{what}: {reason}", extra=kv(key=key, dropped=self.malformed[key]))

    def overflow(self) -> None:
        with self._lock:
            self.inbox_overflow += 1
            n = self.inbox_overflow
        if _reported(n):
            self.log.warning("inbox full, message dropped", extra=kv(dropped=n))

    def oversized(self, key: str, size: int, limit: int) -> None:
        """A payload of ``size`` bytes on ``key``, over its type's ``limit``: dropped undecoded."""
        with self._lock:
            self.oversize[key] += 1
            self._oversize_total += 1
            n = self._oversize_total
        if _reported(n):
            self.log.warning(
                "dropped oversize message before decoding",
                extra=kv(key=key, bytes=size, max_bytes=limit, dropped=n),
            )

    def handler_failed(self, what: str, **fields) -> None:
        """Call from an ``except`` block: counts the error and logs it with its traceback."""
        self.handler_errors += 1
        self.log.exception(what, extra=kv(**fields, errors=self.handler_errors))

    def log_summary(self) -> None:
        if self.total():
            self.log.warning(
                DROPPED_INPUT,
                extra=kv(
                    malformed=sum(self.malformed.values()),
                    oversize=sum(self.oversize.values()),
                    inbox_overflow=self.inbox_overflow,
                    handler_errors=self.handler_errors,
                ),
            )


def dropped_counts(log_text: str) -> dict[str, int]:
    """The counts a node's :data:`DROPPED_INPUT` lines in ``log_text`` add up to (zeros if none)."""
    counts = dict.fromkeys(DROPPED_FIELDS, 0)
    for line in log_text.splitlines():
        for name, value in (logged_fields(line, DROPPED_INPUT) or {}).items():
            if name in counts and value.isdigit():
                counts[name] += int(value)
    return counts
