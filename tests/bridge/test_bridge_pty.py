"""The pty helper: raw bytes both ways, bounded non-blocking output, close and reopen."""

from __future__ import annotations

import os
import select

import pytest

from nad.services.bridge.emulator.pty_port import PtyPort


class Recorder:
    """A pty's receiver: keeps the bytes it gets and answers each write with ``reply``."""

    def __init__(self, reply: bytes = b"ok\r\n") -> None:
        self.seen = bytearray()
        self.reply = reply

    def __call__(self, data: bytes) -> bytes:
        self.seen += data
        return self.reply


def read_available(fd: int, timeout: float = 0.5) -> bytes:
    out = bytearray()
    while select.select([fd], [], [], timeout)[0]:
        chunk = os.read(fd, 4096)
        if not chunk:
            break
        out += chunk
        timeout = 0.05
    return bytes(out)


def open_client(path: str) -> int:
    return os.open(path, os.O_RDWR | os.O_NOCTTY)


def test_manual_pump_passes_bytes_unchanged() -> None:
    handler = Recorder(b"d\r\n")
    with PtyPort(handler) as port:
        client = open_client(port.slave_path)
        try:
            os.write(client, b"D,1,1\rE\r\n\x00\xff")
            for _ in range(5):
                port.pump(0.05)
            assert bytes(handler.seen) == b"D,1,1\rE\r\n\x00\xff"  # raw: no CR->LF, no echo
            assert read_available(client) == b"d\r\n"
            assert port.bytes_in == 11 and port.bytes_out == 3
        finally:
            os.close(client)


def test_pump_times_out_quietly_without_input() -> None:
    with PtyPort(Recorder()) as port:
        assert port.pump(0.01) == 0


def test_output_is_bounded_when_client_does_not_read() -> None:
    handler = Recorder(b"x" * 200_000)
    with PtyPort(handler, max_output=1000) as port:
        client = open_client(port.slave_path)
        try:
            os.write(client, b"N\n")
            port.pump(0.1)  # must not block although the reply is far larger than the pty buffer
            assert port.dropped >= 200_000 - 1000 - port.bytes_out
            assert port.bytes_out + len(port._output) + port.dropped == 200_000
            assert len(port._output) <= 1000
        finally:
            os.close(client)


def test_close_and_reopen() -> None:
    port = PtyPort(Recorder(b"b\r\n"))
    port.start()
    port.reopen()  # keeps the pump thread running on the new pair
    client = open_client(port.slave_path)
    try:
        os.write(client, b"B\n")
        assert read_available(client) == b"b\r\n"
    finally:
        os.close(client)
        port.close()
    assert not port.is_open
    with pytest.raises(RuntimeError):
        port.pump(0.01)
    with pytest.raises(RuntimeError):
        _ = port.slave_path


def test_client_may_close_and_reopen_the_device() -> None:
    with PtyPort(Recorder(b"h,0,0\r\n")) as port:
        port.start()
        for _ in range(3):
            client = open_client(port.slave_path)
            os.write(client, b"H\n")
            assert read_available(client) == b"h,0,0\r\n"
            os.close(client)


def test_pump_thread_survives_a_failing_handler() -> None:
    calls = []

    def flaky(data: bytes) -> bytes:
        calls.append(data)
        if len(calls) == 1:
            raise RuntimeError("emulator bug")
        return b"ok\r\n"

    with PtyPort(flaky) as port:
        port.start()
        client = open_client(port.slave_path)
        try:
            os.write(client, b"A\n")
            deadline = 50
            while port.failures == 0 and deadline:
                select.select([], [], [], 0.01)
                deadline -= 1
            os.write(client, b"B\n")
            assert read_available(client) == b"ok\r\n"
            assert port.failures == 1 and isinstance(port.last_failure, RuntimeError)
        finally:
            os.close(client)
