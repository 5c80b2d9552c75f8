"""The inbox is bounded in bytes as well as messages, and drops a payload over its key's
``max_bytes`` before copying or decoding it (fake samples: no bus needed)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import pytest

from nad.bus_schemas import topic
from nad.bus_schemas.registry import MAX_MESSAGE_BYTES, TOPICS
from nad.services.runtime import inbox as inbox_module
from nad.services.runtime.config import (
    BusConfigError,
    BusSettings,
    add_bus_arguments,
    parse_size,
    settings_from_args,
)
from nad.services.runtime.drops import Drops, dropped_counts
from nad.services.runtime.inbox import Delivery, Inbox, RawRoute, TypedRoute


class _Payload:
    """A Zenoh payload that records whether it was copied out (to_bytes)."""

    def __init__(self, data: bytes):
        self.data, self.copied = data, False

    def __len__(self) -> int:
        return len(self.data)

    def to_bytes(self) -> bytes:
        self.copied = True
        return self.data


@dataclass
class _Sample:
    key_expr: str
    payload: _Payload
    encoding: str | None = None


def _inbox(byte_limit: int = 10_000, limit: int = 1000) -> tuple[Inbox, Drops]:
    drops = Drops(logging.getLogger("test"))
    return Inbox(drops.overflow, drops.oversized, limit=limit, byte_limit=byte_limit), drops


PROX = topic("sensors/proximity")
KEY = PROX.key()
VALID = b'{"header": {"stamp": 0, "seq": 0, "source": "sim"}}'  # the inbox does not decode


def _drain(inbox: Inbox) -> list[bytes]:
    out = []
    while (item := inbox.get(0)) is not None:
        assert isinstance(item, Delivery)
        out.append(item.payload if item.payload is not None else inbox.take_latest(item.key))
    return out


def test_an_oversize_payload_is_dropped_uncopied_and_counted_per_key():
    inbox, drops = _inbox()
    on_sample = inbox.subscriber_callback(TypedRoute(PROX, lambda m, k: None), latest=False)
    big = _Payload(b"{" + b" " * PROX.max_bytes)  # one byte over
    on_sample(_Sample(KEY, big))
    ok = _Payload(VALID)
    on_sample(_Sample(KEY, ok))
    assert not big.copied and ok.copied
    assert drops.oversize == {KEY: 1} and drops.inbox_overflow == 0
    assert _drain(inbox) == [VALID]


@pytest.mark.parametrize("gil", [True, False])
def test_queued_bytes_never_exceed_the_budget_and_come_back_when_taken(gil, monkeypatch):
    monkeypatch.setattr(inbox_module, "_GIL", gil)  # without a GIL: the locked path
    inbox, drops = _inbox(byte_limit=1000)
    on_sample = inbox.subscriber_callback(TypedRoute(PROX, lambda m, k: None), latest=False)
    for _ in range(10):
        on_sample(_Sample(KEY, _Payload(b"x" * 300)))
        assert inbox.queued_bytes <= 1000
    assert inbox.queued_bytes == 900 and inbox.peak_bytes == 900 and inbox.peak_messages == 3
    assert drops.inbox_overflow == 7
    assert len(_drain(inbox)) == 3 and inbox.queued_bytes == 0
    on_sample(_Sample(KEY, _Payload(b"x" * 300)))  # room again
    assert inbox.queued_bytes == 300


def test_the_message_bound_still_holds():
    inbox, drops = _inbox(limit=2)
    for _ in range(5):
        inbox.put(Delivery(RawRoute(lambda k, p, e: None), KEY, b"x", "", 1))
    assert drops.inbox_overflow == 3 and len(_drain(inbox)) == 2


def test_a_latest_slot_counts_its_newest_payload_only():
    cam = topic("camera/image")
    inbox, drops = _inbox(byte_limit=1000)
    on_sample = inbox.subscriber_callback(TypedRoute(cam, lambda m, k: None), latest=True)
    for n in (400, 600, 900):
        on_sample(_Sample(cam.key(), _Payload(b"x" * n)))
    assert inbox.queued_bytes == 900 and drops.inbox_overflow == 0
    on_sample(_Sample(cam.key(), _Payload(b"x" * 1001)))  # would not fit even alone: refused
    assert drops.inbox_overflow == 1 and inbox.queued_bytes == 900
    assert _drain(inbox) == [b"x" * 900] and inbox.queued_bytes == 0


def test_a_raw_route_is_bounded_by_the_largest_message_of_any_key():
    inbox, drops = _inbox(byte_limit=4 * MAX_MESSAGE_BYTES)
    on_sample = inbox.subscriber_callback(RawRoute(lambda k, p, e: None), latest=False)
    on_sample(_Sample(KEY, _Payload(b"x" * (PROX.max_bytes + 1))))
    on_sample(_Sample(KEY, _Payload(b"x" * (MAX_MESSAGE_BYTES + 1))))
    assert drops.oversize == {KEY: 1} and len(_drain(inbox)) == 1


def test_every_topic_has_room_for_what_the_system_sends():
    # what task 1A's largest messages weigh (tests/data/task1a.mcap), with a camera frame at full HD
    assert all(t.max_bytes >= 4096 for t in TOPICS)
    assert topic("camera/image").max_bytes > 1920 * 1080 * 3
    assert topic("org/state").max_bytes >= 50 * 4438
    assert max(t.max_bytes for t in TOPICS) == MAX_MESSAGE_BYTES


def test_oversize_is_logged_once_then_rarely_and_summed_up_on_close(caplog):
    drops = Drops(logging.getLogger("svc"))
    with caplog.at_level(logging.WARNING):
        for _ in range(150):
            drops.oversized(KEY, 10**6, PROX.max_bytes)
        assert caplog.text.count("dropped oversize message before decoding") == 3  # 1, 10, 100
        drops.log_summary()
    fields = caplog.records[-1].fields
    line = f"{caplog.records[-1].getMessage()} " + " ".join(f"{k}={v}" for k, v in fields.items())
    assert dropped_counts(line)["oversize"] == 150


@pytest.mark.parametrize(
    ("text", "size"),
    [
        ("33554432", 33554432),
        ("32M", 32 << 20),
        ("32MiB", 32 << 20),
        ("512k", 512 << 10),
        ("1G", 1 << 30),
        ("100B", 100),
    ],
)
def test_sizes_parse(text, size):
    assert parse_size(text) == size


def test_the_budget_options_reach_the_settings_and_a_bad_one_is_named():
    import argparse

    parser = argparse.ArgumentParser()
    add_bus_arguments(parser)
    s = settings_from_args(parser.parse_args(["--inbox-bytes", "8M", "--inbox-messages", "50"]))
    assert (s.inbox_bytes, s.inbox_messages) == (8 << 20, 50)
    with pytest.raises(SystemExit):
        parser.parse_args(["--inbox-bytes", "lots"])
    with pytest.raises(BusConfigError, match="inbox-bytes"):
        BusSettings(inbox_bytes=0)
