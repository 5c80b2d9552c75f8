"""Loss accounting: gaps, restarts, duplicates, late messages, per source, and its serialisation."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nad.services.recorder import LossSummary, RecordingWriter, info
from nad.services.recorder.loss import LossTracker, SeqTracker
from tests.recorder.recorder_helpers import ODOMETRY, PROXIMITY, odometry, proximity


def track(seqs: list[int]) -> SeqTracker:
    t = SeqTracker()
    for s in seqs:
        t.observe(s)
    return t


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(n=st.integers(min_value=2, max_value=300), data=st.data())
def test_random_drops_through_the_writer_are_reported_exactly(tmp_path, n, data):
    """The recorder sees a stream with a random set of messages missing; the file says how many."""
    dropped = (
        data.draw(st.sets(st.integers(min_value=1, max_value=n - 2), max_size=n - 2))
        if n > 2
        else set()
    )
    kept = {s for s in range(n) if s not in dropped}
    path = tmp_path / "drops.mcap"
    with RecordingWriter(path, metadata={}, overwrite=True) as w:
        for seq in range(n):
            if seq in kept:
                w.write(PROXIMITY, proximity(seq, seq * 1000), seq)
            w.write(ODOMETRY, odometry(seq, seq * 1000), seq)  # contiguous: no loss
    loss = w.close()
    assert loss.stream(PROXIMITY, "sim").missing == len(dropped)
    assert loss.stream(ODOMETRY, "sim").missing == 0
    from_file = info(path).loss
    assert from_file.missing == len(dropped)
    assert from_file.stream(PROXIMITY, "sim").received == len(kept)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(min_value=1, max_value=100), min_size=1, max_size=60))
def test_any_order_missing_is_the_unseen_range_and_repeats_are_duplicates(seqs):
    t = track(seqs)
    first, seen = seqs[0], set(seqs)
    assert t.missing == sum(1 for s in range(first, max(seqs) + 1) if s not in seen)
    assert t.duplicates == len(seqs) - len({s for s in seen if s >= first})
    assert t.received == len(seqs) and t.epochs == 1


def test_jump_counts_every_skipped_seq():
    t = track([0, 1, 2, 10, 11, 12])
    assert (t.missing, t.duplicates, t.out_of_order) == (7, 0, 0)


def test_restart_at_zero_is_a_new_epoch_not_a_gap():
    t = track([*range(0, 50), *range(0, 20)])
    assert (t.missing, t.duplicates, t.epochs) == (0, 0, 2)
    t = track([*range(0, 10), 0, 2, 3])  # after the restart seq 1 went missing
    assert (t.missing, t.epochs) == (1, 2)


def test_a_restart_forgets_the_holes_of_the_previous_epoch():
    # seq 5 is lost before the restart; after it, a second 5 is a duplicate of the new epoch's 5,
    # not the old one arriving late
    t = track([0, 1, 2, 3, 4, 6, 7, 8, 9, *range(0, 8), 5])
    assert (t.missing, t.duplicates, t.out_of_order, t.epochs) == (1, 1, 0, 2)


def test_a_second_zero_right_after_the_first_is_a_duplicate_not_a_restart():
    t = track([0, 0, 1])
    assert (t.duplicates, t.epochs, t.missing) == (1, 1, 0)


def test_late_message_fills_its_hole():
    t = track([0, 1, 3, 2, 4])
    assert (t.missing, t.out_of_order, t.duplicates) == (0, 1, 0)
    t = track([0, 5, 3, 3, 1])
    assert (t.missing, t.out_of_order, t.duplicates) == (2, 2, 1)


def test_first_seq_above_zero_is_not_loss():
    t = track([500, 501, 502])
    assert t.missing == 0 and t.first == 500


def test_sources_on_one_key_are_tracked_apart():
    tracker = LossTracker()
    for seq in (0, 1, 2, 3):
        tracker.observe(ODOMETRY, "sim", seq)
    for seq in (0, 2):
        tracker.observe(ODOMETRY, "bridge", seq)
    loss = tracker.summary()
    assert loss.stream(ODOMETRY, "sim").missing == 0
    assert loss.stream(ODOMETRY, "bridge").missing == 1
    assert loss.missing == 1


def test_metadata_roundtrip_and_merge():
    tracker = LossTracker()
    for seq in (0, 1, 4):
        tracker.observe(ODOMETRY, "sim", seq)
    tracker.count_dropped(ODOMETRY, 3)
    tracker.count_malformed(PROXIMITY)
    first = tracker.summary()
    assert LossSummary.from_metadata(first.to_metadata(), "x.mcap") == first
    snapshot = tracker.start_segment()
    for seq in (5, 7):
        tracker.observe(ODOMETRY, "sim", seq)
    tracker.count_dropped(ODOMETRY, 1)
    second = tracker.segment_summary(snapshot)
    assert second.stream(ODOMETRY, "sim").missing == 1
    assert second.stream(ODOMETRY, "sim").first_seq == 5
    assert second.dropped_queue == {ODOMETRY: 1} and second.malformed == {}
    whole = first.merged(second)
    assert whole.missing == tracker.summary().missing == 3
    assert whole.dropped == 4 and whole.malformed_total == 1
    assert whole.stream(ODOMETRY, "sim").first_seq == 0
    assert whole.stream(ODOMETRY, "sim").last_seq == 7


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("streams", "not json", "'streams' is not JSON"),
        ("streams", '{"a": 1}', "'streams' must be a JSON list"),
        ("streams", '[{"key": "k"}]', "'streams' has a bad entry"),
        ("dropped_queue", "[]", "'dropped_queue' must be a JSON dict"),
    ],
)
def test_bad_loss_metadata_names_the_file_and_field(field, value, match):
    data = LossSummary().to_metadata()
    data[field] = value
    with pytest.raises(ValueError, match=match) as err:
        LossSummary.from_metadata(data, where="run.mcap")
    assert "run.mcap" in str(err.value)


def test_missing_loss_metadata_field_is_named():
    data = LossSummary().to_metadata()
    del data["malformed"]
    with pytest.raises(ValueError, match="lacks field 'malformed'"):
        LossSummary.from_metadata(data, where="run.mcap")
