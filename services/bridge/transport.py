"""The serial link to a Khepera II over pyserial (no bus): request/reply and pipelining.

``serial.serial_for_url`` opens real ports (/dev/ttyUSB0), ptys, ``loop://`` and
``socket://host:port`` alike. Framing is 8N2 at 38400 baud by default (robot jumpers decide).
After any protocol error or timeout the link resynchronises (reads until the line is quiet,
drops what it read, forgets outstanding requests), so the next request starts clean.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import serial

from nad.services.bridge.protocol.connection import NEED_DATA, Connection, completes_request
from nad.services.bridge.protocol.errors import KheperaProtocolError, LinkClosed, LinkTimeout
from nad.services.bridge.protocol.replies import Reply
from nad.services.bridge.protocol.requests import Request

DEFAULT_BAUDRATE = 38400
SUPPORTED_BAUDRATES = (9600, 19200, 38400, 57600, 115200)
_READ_CHUNK = 4096


class KheperaLink:
    """A request/reply link to a Khepera II over pyserial (a device, a pty, loop:// or socket://),
    pipelined, resynchronised after any error or timeout."""

    def __init__(
        self,
        url: str,
        *,
        baudrate: int = DEFAULT_BAUDRATE,
        timeout: float = 0.2,
        terminator: bytes = b"\n",
        ignore_echo: bool = False,
        tolerate_noise: bool = False,
        resync_quiet: float = 0.03,
        max_resync: float = 0.5,
        poll_interval: float = 0.01,
        serial_factory: Callable[..., Any] = serial.serial_for_url,
    ) -> None:
        if timeout <= 0 or poll_interval <= 0:
            raise ValueError("timeout and poll_interval must be > 0")
        self.url = url
        self.baudrate = baudrate
        self.timeout = timeout
        # False: a noise line fails the exchange at once (fast, and right when the noise *was*
        # the reply). True: it is counted and skipped while waiting for the real reply (right
        # when late replies of timed-out requests are still on their way).
        self.tolerate_noise = tolerate_noise
        self.resync_quiet = resync_quiet
        self.max_resync = max_resync
        self.poll_interval = poll_interval
        self._factory = serial_factory
        self._conn = Connection(terminator=terminator, ignore_echo=ignore_echo)
        self._port: Any = None
        self._lock = threading.RLock()
        # The link's own counts, for reading while debugging; BridgeStatus reports the
        # LinkHealth's, which the serial loop keeps.
        self.timeouts = 0
        self.errors = 0
        self.reconnects = 0
        self.stale_bytes = 0
        self.last_error: KheperaProtocolError | None = None

    # --- lifecycle ----------------------------------------------------------------------------

    @property
    def is_open(self) -> bool:
        return self._port is not None and bool(self._port.is_open)

    @property
    def port(self) -> Any:
        """The underlying pyserial object (None while closed)."""
        return self._port

    def open(self) -> None:
        with self._lock:
            if self.is_open:
                return
            try:
                self._port = self._factory(
                    self.url,
                    baudrate=self.baudrate,
                    bytesize=serial.EIGHTBITS,
                    parity=serial.PARITY_NONE,
                    stopbits=serial.STOPBITS_TWO,
                    timeout=self.poll_interval,
                    write_timeout=self.timeout,
                )
                self._port.reset_input_buffer()  # boot banner, stale replies
            except (serial.SerialException, OSError, ValueError) as error:
                self._port = None
                raise LinkClosed(f"cannot open {self.url!r}: {error}") from error
            self._conn.reset()

    def close(self) -> None:
        with self._lock:
            port, self._port = self._port, None
            self._conn.reset()
            if port is not None:
                # closing a vanished device: nothing left to release
                with contextlib.suppress(serial.SerialException, OSError):
                    port.close()

    def reopen(self) -> None:
        with self._lock:
            self.close()
            self.open()
            self.reconnects += 1

    def __enter__(self) -> KheperaLink:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- requests -----------------------------------------------------------------------------

    def request(self, request: Request, timeout: float | None = None) -> Reply:
        """Send one request and wait for its reply; raises the typed error or LinkTimeout."""
        result = self.pipeline([request], timeout)[0]
        assert isinstance(result, Reply)  # errors were raised by pipeline
        return result

    def pipeline(
        self,
        requests: Sequence[Request],
        timeout: float | None = None,
        *,
        return_errors: bool = False,
    ) -> list[Reply | KheperaProtocolError]:
        """Write all requests at once, then collect their replies in order.

        ``timeout`` bounds the whole exchange. With ``return_errors`` an answer that is a typed
        error (z,Protocol error, malformed values, ...) takes its request's place in the list;
        otherwise the first error is raised. Timeouts always raise; noise lines (no reply prefix
        of an outstanding request) raise unless ``tolerate_noise`` was set.
        """
        if not requests:
            return []
        with self._lock:
            deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
            self._discard_stale()
            self._write(b"".join(self._conn.send(r) for r in requests))
            return self._collect(len(requests), deadline, return_errors)

    def _collect(
        self, count: int, deadline: float, return_errors: bool
    ) -> list[Reply | KheperaProtocolError]:
        results: list[Reply | KheperaProtocolError] = []
        while len(results) < count:
            event = self._conn.next_event()
            if event is NEED_DATA:
                if time.monotonic() >= deadline:
                    self.timeouts += 1
                    missing = self._conn.pending
                    self._resync()
                    raise LinkTimeout(f"no reply to {list(missing)!r} on {self.url!r}")
                self._conn.feed(self._read_some())
            elif isinstance(event, Reply):
                results.append(event)
            elif isinstance(event, KheperaProtocolError):
                self.errors += 1
                self.last_error = event
                completes = completes_request(event)
                if completes and return_errors:
                    results.append(event)
                elif completes or not self.tolerate_noise:
                    self._resync()
                    raise event
        return results

    # --- byte level ---------------------------------------------------------------------------

    def _require_port(self) -> Any:
        if not self.is_open:
            raise LinkClosed(f"{self.url!r} is not open")
        return self._port

    @contextlib.contextmanager
    def _closed_on_failure(self, action: str) -> Iterator[None]:
        """A port that fails (unplugged, gone) is closed and reported as LinkClosed."""
        try:
            yield
        except (serial.SerialException, OSError) as error:
            self.close()
            raise LinkClosed(f"{action} {self.url!r} failed: {error}") from error

    def _write(self, data: bytes) -> None:
        port = self._require_port()
        with self._closed_on_failure("write to"):
            try:
                port.write(data)
                port.flush()
            except serial.SerialTimeoutException as error:
                self.timeouts += 1
                self._conn.reset()
                raise LinkTimeout(f"write to {self.url!r} timed out") from error

    def _read_some(self) -> bytes:
        """Whatever is available, waiting at most one poll interval."""
        port = self._require_port()
        with self._closed_on_failure("read from"):
            return bytes(port.read(min(max(1, port.in_waiting), _READ_CHUNK)))

    def _discard_stale(self) -> None:
        """Drop unsolicited bytes (late replies, banners) before a new exchange."""
        port = self._require_port()
        with self._closed_on_failure("read from"):
            waiting = port.in_waiting
            if waiting:
                self.stale_bytes += len(port.read(waiting))
        if not self._conn.idle:
            self._conn.reset()

    def _resync(self) -> None:
        """Read until the line has been quiet for resync_quiet (bounded), then start clean."""
        start = last_data = time.monotonic()
        while True:
            now = time.monotonic()
            if now - last_data >= self.resync_quiet or now - start >= self.max_resync:
                break
            if self._read_some():
                last_data = time.monotonic()
        self._conn.reset()
