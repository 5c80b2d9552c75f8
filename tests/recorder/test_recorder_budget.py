"""The recorder's evidence budget: malformed and oversize payloads written up to it, the rest
counted as skipped in the loss accounting (and in ``nad info``); valid messages never skipped."""

from __future__ import annotations

import os

import pytest

from nad.services.recorder import LossSummary, RecordingWriter
from nad.services.recorder.budget import EvidenceBudget, max_bytes
from nad.services.recorder.reader import info
from tests.recorder.recorder_helpers import PROXIMITY, proximity, read_file

META = {"scenario": "t"}
JUNK = os.urandom(1000)


def test_malformed_payloads_past_the_budget_are_skipped_and_counted_valid_ones_never(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META, evidence=EvidenceBudget(3500)) as w:
        for i in range(10):
            w.write(PROXIMITY, proximity(i, 10 * i), 10 * i)
            assert not w.write(PROXIMITY, JUNK, 10 * i + 5)
    loss = w.close()
    _, messages, metadata = read_file(path)
    by_topic = [ch.topic for _, ch, _ in messages]
    assert by_topic.count(PROXIMITY) == 10  # every valid one
    assert by_topic.count("malformed/" + PROXIMITY) == 3  # 3 x 1000 bytes fit in 3500
    assert loss.malformed == {PROXIMITY: 3} and loss.skipped == {PROXIMITY: 7}
    assert loss.lost == 0  # skipped attacker bytes are not bus messages gone missing
    assert LossSummary.from_metadata(metadata["nad.loss"]) == loss
    text = info(path).format()
    assert (
        "skipped (malformed or oversize past the evidence budget)" in text and "skipped 7" in text
    )


def test_an_oversize_payload_goes_unparsed_to_the_malformed_channel_even_with_a_valid_header(
    tmp_path,
):
    path = tmp_path / "run.mcap"
    valid_but_big = proximity(0, 10)[:-1] + b"," + b" " * max_bytes(PROXIMITY) + b"}"
    with RecordingWriter(path, metadata=META) as w:
        assert not w.write(PROXIMITY, valid_but_big, 10, oversize=True)
        w.count_skipped(PROXIMITY, 5)  # the node's: no budget left
        assert w.write(PROXIMITY, proximity(1, 20), 20)
    loss = w.close()
    _, messages, _ = read_file(path)
    assert sorted(ch.topic for _, ch, _ in messages) == ["malformed/" + PROXIMITY, PROXIMITY]
    assert loss.oversize == {PROXIMITY: 1} and loss.skipped == {PROXIMITY: 5}
    assert loss.malformed == {} and loss.stream(PROXIMITY, "sim").received == 1
    assert "oversize 1, skipped 5" in loss.table()


def test_a_recording_from_before_the_budget_still_reads():
    data = LossSummary(malformed={PROXIMITY: 2}).to_metadata()
    for name in ("oversize", "skipped", "oversize_total", "skipped_total"):
        del data[name]
    loss = LossSummary.from_metadata(data)
    assert loss.malformed == {PROXIMITY: 2} and loss.oversize == {} and loss.skipped == {}


def test_the_budget_takes_until_full_gives_back_and_says_it_was_spent():
    b = EvidenceBudget(100)
    assert b.take(60) and not b.take(41) and b.exhausted
    b.give_back(60)
    assert b.take(100) and b.used == 100
    assert EvidenceBudget(None).take(10**12)
    with pytest.raises(ValueError, match=">= 0"):
        EvidenceBudget(-1)


def test_keys_outside_the_registry_get_the_largest_size():
    from nad.bus_schemas.registry import MAX_MESSAGE_BYTES, topic

    assert max_bytes(PROXIMITY) == topic("sensors/proximity").max_bytes
    assert max_bytes("nad/khepera/no/such/key") == MAX_MESSAGE_BYTES
