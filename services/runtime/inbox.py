"""The hand-off from Zenoh's threads to the node's thread.

Zenoh delivers samples on its own threads; a slow callback there would stall every subscriber of
the session. So callbacks only put what arrived into the inbox, and the node's thread takes it
out and decodes and dispatches it. Topics delivered ``latest`` keep only the newest unread
payload per key (one inbox entry waits for it); every other sample is queued as it came.

Bounded twice: in messages and in bytes (payloads queued plus those waiting in latest slots). A
payload bigger than its key's type may be (the registry's ``max_bytes``) is dropped in the
callback before it is copied or decoded; a full inbox drops what comes until the node catches up.
"""

from __future__ import annotations

import queue
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from nad.bus_schemas.registry import MAX_MESSAGE_BYTES, Topic

# Defaults of every service's --inbox-messages / --inbox-bytes (docs/security.md, "Byte budgets").
INBOX_MESSAGES = 200_000
INBOX_BYTES = 32 * 1024 * 1024
Handler = Callable[[Any, str], None]  # (decoded message, key)
RawHandler = Callable[[str, bytes, str], None]  # (key, payload, encoding)


@dataclass(frozen=True, slots=True)
class TypedRoute:
    """Decode as the topic's type, then call the handler."""

    topic: Topic
    handler: Handler


@dataclass(frozen=True, slots=True)
class RawRoute:
    """A subscription whose handler takes the payload undecoded."""

    handler: RawHandler


@dataclass(frozen=True, slots=True)
class QueryRoute:
    """Decode the request as the topic's type; the handler's return value is the reply."""

    topic: Topic
    handler: Callable[[Any], Any]


@dataclass(slots=True)
class Delivery:
    """One received sample waiting in a node's inbox for the node thread."""

    route: TypedRoute | RawRoute
    key: str
    payload: bytes | None  # None: the newest payload waits in the key's latest slot
    encoding: str = ""
    size: int = 0  # bytes of ``payload`` counted against the inbox's budget
    message: Any = None  # handed over in memory by a node of the same process: no payload


@dataclass(slots=True)
class PendingQuery:
    """One received query waiting in a node's inbox for its handler."""

    route: QueryRoute
    key: str
    query: zenoh.Query
    size: int = 0  # the request's payload, bytes


_GIL = getattr(sys, "_is_gil_enabled", lambda: True)()
Oversize = Callable[[str, int, int], None]  # (key, payload bytes, the key's max_bytes)


class Inbox:
    """A bounded queue of :class:`Delivery` and :class:`PendingQuery` items plus latest-value slots.

    ``on_overflow`` is called (on Zenoh's thread) for every item refused because the queue is full
    (``limit`` items or ``byte_limit`` payload bytes); ``on_oversize`` for every payload dropped
    as bigger than its key's ``max_bytes``. ``peak_messages`` / ``peak_bytes``: the most queued.
    """

    def __init__(
        self,
        on_overflow: Callable[[], None],
        on_oversize: Oversize | None = None,
        limit: int = INBOX_MESSAGES,
        byte_limit: int = INBOX_BYTES,
    ):
        # SimpleQueue (C, one lock) hands off faster than Queue (a Condition); bounded in put
        self._queue: queue.SimpleQueue[Delivery | PendingQuery | None] = queue.SimpleQueue()
        self._limit = limit
        self.byte_limit = byte_limit
        self._slots: dict[str, bytes] = {}
        # Queued bytes = given - taken: Zenoh's threads add to given, the node's thread alone to
        # taken. With the GIL each ``+=`` of an int attribute is one uninterrupted step, so no
        # count is lost and no lock is taken per message (a lock would double the hand-off's
        # cost); between the check and the add another Zenoh thread may put too, so the budget
        # may be passed by one payload per such thread. Without a GIL, puts take the lock.
        self._lock = threading.Lock()  # the latest slots
        self._given = self._taken = 0
        if not _GIL:
            self.put = self._put_locked  # type: ignore[method-assign]
        self.peak_messages = self.peak_bytes = 0
        self._on_overflow = on_overflow
        self._on_oversize = on_oversize or (lambda key, size, limit: on_overflow())

    @property
    def queued_bytes(self) -> int:
        return self._given - self._taken

    def put(self, item: Delivery | PendingQuery) -> None:
        """Queue ``item`` if there is room for it and its ``size`` bytes."""
        size = item.size
        queued, n = self._given - self._taken + size, self._queue.qsize()
        if n >= self._limit or queued > self.byte_limit:
            self._on_overflow()
            return
        self._given += size
        self._queue.put_nowait(item)
        if queued > self.peak_bytes:
            self.peak_bytes = queued
        if n >= self.peak_messages:
            self.peak_messages = n + 1

    def _put_locked(self, item: Delivery | PendingQuery) -> None:
        with self._lock:
            Inbox.put(self, item)

    def put_latest(self, route: TypedRoute | RawRoute, key: str, payload: bytes) -> None:
        """Keep ``payload`` as the newest of ``key``; one entry in the queue waits for the slot
        (within the message bound: there is one at most per key)."""
        with self._lock:
            old = self._slots.get(key)
            grown = len(payload) if old is None else len(payload) - len(old)
            queued = self._given - self._taken + grown
            if queued > self.byte_limit:
                taken = False
            else:
                taken = True
                self._slots[key] = payload
                self._given += grown
                if queued > self.peak_bytes:
                    self.peak_bytes = queued
                if old is None:
                    self._queue.put_nowait(Delivery(route, key, None))
        if not taken:
            self._on_overflow()

    def take_latest(self, key: str) -> bytes | None:
        with self._lock:
            payload = self._slots.pop(key, None)
            if payload is not None:
                self._taken += len(payload)
            return payload

    def wake(self) -> None:
        """Make a waiting :meth:`get` return None at once (used to stop)."""
        self._queue.put_nowait(None)

    def get(self, timeout_s: float) -> Delivery | PendingQuery | None:
        """The next item, waiting up to ``timeout_s`` (0: do not wait); None if there is none.
        Called by the node's thread only."""
        try:
            item = self._queue.get(timeout=timeout_s) if timeout_s > 0 else self._queue.get_nowait()
        except queue.Empty:
            return None
        if item is not None:
            self._taken += item.size
        return item

    def subscriber_callback(
        self, route: TypedRoute | RawRoute, latest: bool
    ) -> Callable[[zenoh.Sample], None]:
        """The Zenoh callback that hands each sample of a subscription to this inbox.

        A payload over the topic's ``max_bytes`` (a raw route: over any topic's) is dropped
        here, before it is copied out of Zenoh's buffer."""
        max_bytes = route.topic.max_bytes if isinstance(route, TypedRoute) else MAX_MESSAGE_BYTES
        oversize = self._on_oversize
        if latest:

            def on_sample(sample: zenoh.Sample) -> None:
                payload = sample.payload
                if len(payload) > max_bytes:
                    oversize(str(sample.key_expr), len(payload), max_bytes)
                    return
                self.put_latest(route, str(sample.key_expr), payload.to_bytes())
        else:  # put inlined, the room checked before the payload is copied: the hot path
            q_put, q_size, limit, overflow = (
                self._queue.put_nowait,
                self._queue.qsize,
                self._limit,
                self._on_overflow,
            )

            def on_sample(sample: zenoh.Sample) -> None:
                payload = sample.payload
                size = len(payload)
                if size > max_bytes:
                    oversize(str(sample.key_expr), size, max_bytes)
                    return
                n, queued = q_size(), self._given - self._taken + size
                if n >= limit or queued > self.byte_limit:
                    overflow()
                    return
                self._given += size
                enc = str(sample.encoding) if sample.encoding is not None else ""
                q_put(Delivery(route, str(sample.key_expr), payload.to_bytes(), enc, size))
                if queued > self.peak_bytes:
                    self.peak_bytes = queued
                if n >= self.peak_messages:
                    self.peak_messages = n + 1

            if not _GIL:
                unlocked = on_sample

                def on_sample(sample: zenoh.Sample) -> None:
                    with self._lock:
                        unlocked(sample)

        return on_sample

    def query_callback(self, route: QueryRoute, key: str) -> Callable[[zenoh.Query], None]:
        """The Zenoh callback of a queryable: an oversize request is answered with an error."""
        max_bytes = route.topic.max_bytes

        def on_query(query: zenoh.Query) -> None:
            size = 0 if query.payload is None else len(query.payload)
            if size > max_bytes:
                self._on_oversize(key, size, max_bytes)
                query.reply_err(f"request of {size} bytes over the {max_bytes} of {key}".encode())
                query.drop()
                return
            self.put(PendingQuery(route, key, query, size))

        return on_query
