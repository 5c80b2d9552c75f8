"""Typed publishing: one topic's message type, its header stamped by the publisher."""

from __future__ import annotations

import collections
import contextlib
import threading
from collections.abc import Callable
from typing import TypeVar

import msgspec
import zenoh

from nad.bus_schemas import Header, Message, encode, wire_encoding
from nad.bus_schemas.registry import Topic

M = TypeVar("M", bound=Message)


def stamped(t: Topic, msg: M, header: Header) -> M:
    """``msg`` with ``header`` in place of its own; refuses a type the topic does not carry."""
    if type(msg) is not t.type:
        raise TypeError(f"{t.suffix} carries {t.type.__name__}, not {type(msg).__name__}")
    return msgspec.structs.replace(msg, header=header)


class TypedPublisher:
    """Publishes one topic's type with a filled-in header and a per-publisher ``seq``.

    ``clock`` gives the stamp of a message published without one (the node's time). A ``latest``
    topic may drop under congestion (a newer value supersedes it), unless ``lossless``: in
    lockstep every message is some receiver's input for its tick, so a dropped camera frame would
    stall vision's tick until its timeout and change the run."""

    def __init__(
        self,
        session: zenoh.Session,
        t: Topic,
        key: str,
        source: str,
        clock: Callable[[], int],
        lossless: bool = False,
    ):
        self.topic, self.key, self.source, self._clock = t, key, source, clock
        cc = (
            zenoh.CongestionControl.BLOCK
            if t.delivery == "control" or lossless
            else zenoh.CongestionControl.DROP
        )
        self.encoding = zenoh.Encoding(wire_encoding(t.type))  # json, or msgpack (the camera frame)
        self._pub = session.declare_publisher(key, encoding=self.encoding, congestion_control=cc)
        self.seq = 0
        self._kept = KeptHistory(session, key, t.history, self.encoding) if t.history else None

    def publish(self, msg: M, stamp: int | None = None) -> M:
        """Stamp ``msg`` (``stamp`` or the clock's time, the next ``seq``, this source), publish it
        and return the message sent."""
        msg = self.stamped(msg, stamp)
        self.put_bytes(encode(msg))
        return msg

    def stamped(self, msg: M, stamp: int | None = None) -> M:
        """``msg`` with this publisher's header: ``stamp`` (or the clock's time), the next seq."""
        header = Header(
            stamp=self._clock() if stamp is None else stamp, seq=self.seq, source=self.source
        )
        return stamped(self.topic, msg, header)

    def put_bytes(self, payload: bytes, counted: bool = False) -> None:
        """Put ``payload`` on the bus (``counted``: its seq was counted when it was stamped,
        a put made later than its publish)."""
        if self._kept is not None:  # kept first: a late joiner's query never misses it
            self._kept.keep(payload)
        self._pub.put(payload)
        if not counted:
            self.seq += 1

    def wait_matched(self, timeout_s: float = 10.0) -> bool:
        """Wait until some subscriber on the bus matches this key (Zenoh's matching status: the
        router knows a subscription for it); True if one does. Readiness on an event, for a
        sender whose first message must not go to nobody."""
        matched = threading.Event()
        listener = self._pub.declare_matching_listener(
            lambda status: matched.set() if status.matching else None
        )  # Zenoh's thread: hand off only
        try:
            # zenoh's stub types matching_status as bool; it is a MatchingStatus at run time
            return self._pub.matching_status.matching or matched.wait(timeout_s)  # type: ignore[attr-defined]
        finally:
            listener.undeclare()

    def undeclare(self) -> None:
        with contextlib.suppress(Exception):
            self._pub.undeclare()
        if self._kept is not None:
            self._kept.undeclare()


class KeptHistory:
    """A topic's last ``size`` payloads, answered to a query on its key (oldest first): what a
    late joiner (a recorder started after the publisher) fetches of what it missed."""

    def __init__(self, session: zenoh.Session, key: str, size: int, encoding: zenoh.Encoding):
        self.key, self.encoding = key, encoding
        self._payloads: collections.deque[bytes] = collections.deque(maxlen=size)
        self._lock = threading.Lock()  # kept on the node's thread, answered on Zenoh's
        self._queryable = session.declare_queryable(key, self._answer)

    def keep(self, payload: bytes) -> None:
        with self._lock:
            self._payloads.append(payload)

    def _answer(self, query: zenoh.Query) -> None:
        with self._lock:
            kept = list(self._payloads)
        for payload in kept:
            query.reply(self.key, payload, encoding=self.encoding)

    def undeclare(self) -> None:
        with contextlib.suppress(Exception):
            self._queryable.undeclare()
