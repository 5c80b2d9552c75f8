"""Replay core: rate, window, filters, remap, loop, clock pass-through, and the sleep-until loop."""

from __future__ import annotations

import itertools

import pytest

import nad.bus_schemas as bus
from nad.services.recorder import (
    KeyPattern,
    RecordedMessage,
    RecordingWriter,
    ReplayOptions,
    parse_remap,
    run_schedule,
    schedule,
)
from nad.services.recorder.keyexpr import KeyFilter
from tests.recorder.recorder_helpers import (
    CAMERA,
    CLOCK,
    GRIPPER,
    ODOMETRY,
    PROXIMITY,
    FakeClock,
    traffic,
)

T0 = 5_000_000_000  # recordings rarely start at 0: offsets are from the first message
KEYS = (PROXIMITY, ODOMETRY, GRIPPER, CLOCK)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """2 s at 50 Hz of four keys, recorded with the real writer."""
    path = tmp_path_factory.mktemp("replay") / "run.mcap"
    written = traffic(100, keys=KEYS, dt_ns=20_000_000, t0_ns=T0)
    with RecordingWriter(path, metadata={}) as w:
        for key, payload, stamp in written:
            w.write(key, payload, stamp)
    return path, written


def offsets(items) -> list[float]:
    return [m.due_s for m in items]


def test_rate_one_reproduces_recorded_timing(recording):
    path, written = recording
    out = list(schedule(path))
    assert [(m.key, m.payload) for m in out] == [(k, p) for k, p, _ in written]
    assert offsets(out) == pytest.approx([(t - T0) / 1e9 for _, _, t in written])


def test_rate_four_quarters_every_offset(recording):
    path, _ = recording
    normal = offsets(schedule(path, ReplayOptions(rate=1.0)))
    fast = offsets(schedule(path, ReplayOptions(rate=4.0)))
    assert fast == pytest.approx([d / 4 for d in normal])
    assert max(fast) == pytest.approx(1.98 / 4)


@pytest.mark.parametrize("rate", [0, None])
def test_rate_zero_is_as_fast_as_possible(recording, rate):
    path, written = recording
    out = list(schedule(path, ReplayOptions(rate=rate)))
    assert len(out) == len(written) and set(offsets(out)) == {0.0}


def test_include_and_exclude(recording):
    path, _ = recording
    sensors = list(schedule(path, ReplayOptions(include=("nad/*/sensors/**",))))
    assert {m.key for m in sensors} == {PROXIMITY, ODOMETRY, GRIPPER}
    no_gripper = list(
        schedule(path, ReplayOptions(include=("nad/khepera",), exclude=("**/gripper",)))
    )
    assert {m.key for m in no_gripper} == {PROXIMITY, ODOMETRY}
    assert len(no_gripper) == 200
    only_clock = list(schedule(path, ReplayOptions(exclude=("nad/khepera/**",))))
    assert {m.key for m in only_clock} == {CLOCK}


def test_start_and_duration_select_a_window_and_restart_the_offsets(recording):
    path, written = recording
    out = list(schedule(path, ReplayOptions(start=0.5, duration=0.3, include=(CLOCK,))))
    expected = [t for k, _, t in written if k == CLOCK and T0 + 0.5e9 <= t < T0 + 0.8e9]
    assert [m.log_time for m in out] == expected and len(expected) == 15
    assert offsets(out) == pytest.approx([(t - T0 - 0.5e9) / 1e9 for t in expected])
    assert out[0].due_s == pytest.approx(0.0)
    assert list(schedule(path, ReplayOptions(start=10.0))) == []


def test_remap_rewrites_robot_keys_only(recording):
    path, _ = recording
    out = list(schedule(path, ReplayOptions(remap=parse_remap(["khepera=k2"]), include=("nad",))))
    assert {m.key for m in out} == {
        "nad/k2/sensors/proximity",
        "nad/k2/sensors/odometry",
        "nad/k2/sensors/gripper",
        CLOCK,
    }
    assert {m.recorded_key for m in out} == set(KEYS)
    # filters see the recorded names
    kept = list(
        schedule(
            path,
            ReplayOptions(remap=(("khepera", "k2"),), include=("nad/khepera/sensors/odometry",)),
        )
    )
    assert {m.key for m in kept} == {"nad/k2/sensors/odometry"}


def test_loop_repeats_with_the_recorded_cadence(recording):
    path, written = recording
    n = len(written)
    out = list(itertools.islice(schedule(path, ReplayOptions(loop=True, include=(CLOCK,))), 250))
    assert len(out) == 250
    assert [m.payload for m in out[100:200]] == [m.payload for m in out[:100]]
    period = out[100].due_s - out[0].due_s
    assert period == pytest.approx(2.0)  # 99 intervals of 20 ms plus one more
    assert offsets(out[100:200]) == pytest.approx([d + period for d in offsets(out[:100])])
    windowed = list(
        itertools.islice(schedule(path, ReplayOptions(loop=True, duration=0.5, rate=2.0)), n)
    )
    first = [m for m in windowed if m.due_s < 0.25]
    assert windowed[len(first)].due_s == pytest.approx(0.25)  # 0.5 s window at rate 2


def test_loop_works_on_a_one_shot_iterator():
    msgs = [RecordedMessage(CLOCK, i * 10, i * 10, b"{}", "") for i in range(3)]
    out = list(itertools.islice(schedule(iter(msgs), ReplayOptions(loop=True, rate=1.0)), 7))
    assert [m.log_time for m in out] == [0, 10, 20, 0, 10, 20, 0]
    assert offsets(out) == pytest.approx([0, 1e-8, 2e-8, 3e-8, 4e-8, 5e-8, 6e-8])


def test_clock_option_passes_recorded_clock_through(recording):
    path, _ = recording
    without = list(schedule(path, ReplayOptions(include=(PROXIMITY,))))
    with_clock = list(schedule(path, ReplayOptions(include=(PROXIMITY,), clock=True)))
    assert {m.key for m in without} == {PROXIMITY}
    assert {m.key for m in with_clock} == {PROXIMITY, CLOCK}
    ticks = [bus.decode(bus.Clock, m.payload).tick for m in with_clock if m.key == CLOCK]
    assert ticks == list(range(100))
    excluded = list(schedule(path, ReplayOptions(exclude=(CLOCK,), clock=True)))
    assert CLOCK in {m.key for m in excluded}  # clock=True forces it through


def test_schedule_of_a_sequence_and_of_a_callable():
    msgs = [RecordedMessage(CAMERA, T0 + i * 100_000_000, 0, bytes([i]), "") for i in range(5)]
    assert offsets(schedule(msgs)) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert [m.payload for m in schedule(lambda: msgs, ReplayOptions(start=0.25))] == [
        b"\x03",
        b"\x04",
    ]


@pytest.mark.parametrize(
    "pattern, key, hit",
    [
        ("nad/*/sensors/proximity", "nad/khepera/sensors/proximity", True),
        ("nad/*/proximity", "nad/khepera/sensors/proximity", False),
        ("nad/**/proximity", "nad/khepera/sensors/proximity", True),
        ("nad/**", "nad", True),
        ("nad/**", "nad/clock", True),
        ("**", "anything/at/all", True),
        ("nad/*", "nad", False),
        ("nad/*", "nad/clock", True),
        ("**/gripper", "nad/khepera/sensors/gripper", True),
        ("**/gripper", "nad/khepera/cmd/gripper", True),
        ("**/gripper", "nad/khepera/sensors/gripper/extra", False),
        ("nad/**/cmd/**", "nad/khepera/cmd/wheels", True),
        ("nad/khepera", "nad/khepera/sensors/proximity", True),
        ("nad/khepera", "nad/khepera", True),
        ("nad/khepera", "nad/khepera2/sensors/proximity", False),
        ("nad/khepera/", "nad/khepera/cmd/arm", True),
        ("nad/khepera/sensors/proximity", "nad/khepera/sensors/proximity", True),
        ("nad/clock", "nad/clocks", False),
        # Zenoh's own syntax, which the hand-written matcher lacked: '$*' inside a chunk, and a
        # non-canonical '**/**' canonized rather than refused.
        ("nad/*/sens$*/proximity", "nad/khepera/sensors/proximity", True),
        ("nad/*/sens$*/proximity", "nad/khepera/cmd/proximity", False),
        ("nad/**/**/gripper", "nad/khepera/sensors/gripper", True),
    ],
)
def test_key_patterns(pattern, key, hit):
    assert KeyPattern(pattern).matches(key) is hit


@pytest.mark.parametrize("bad", ["", "/", "nad//x", "nad/sens*", "a/**b"])
def test_bad_patterns_fail_clearly(bad):
    with pytest.raises(ValueError, match="key pattern"):
        KeyPattern(bad)


def test_filter_exclude_wins_and_empty_include_means_all():
    f = KeyFilter(include=("nad/khepera",), exclude=("nad/khepera/camera/**",))
    assert f(PROXIMITY) and not f(CAMERA) and not f(CLOCK)
    assert KeyFilter()(CLOCK)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"rate": -1.0}, "rate"),
        ({"start": -0.1}, "start"),
        ({"duration": 0.0}, "duration"),
        ({"include": ("a*",)}, "key pattern"),
        ({"remap": (("k", "a/b"),)}, "robot name"),
    ],
)
def test_bad_options(kw, match):
    with pytest.raises(ValueError, match=match):
        ReplayOptions(**kw)


@pytest.mark.parametrize("bad", ["khepera", "=x", "khepera=", "a*=b"])
def test_bad_remap(bad):
    with pytest.raises(ValueError, match="remap"):
        parse_remap([bad])


def test_run_schedule_publishes_each_message_once_it_is_due(recording):
    path, _ = recording
    clock = FakeClock(start=0.0)
    published: list[tuple[float, str]] = []
    items = list(schedule(path, ReplayOptions(rate=2.0, include=(CLOCK,))))
    count = run_schedule(
        items,
        lambda key, payload: published.append((clock.now, key)),
        clock=clock,
        sleep=clock.advance,
    )
    assert count == 100 and all(k == CLOCK for _, k in published)
    for (when, _), m in zip(published, items, strict=True):
        assert m.due_s <= when < m.due_s + 1e-9 + 1e-6
    assert published[-1][0] == pytest.approx(0.99)


def test_run_schedule_stops_when_asked():
    msgs = [RecordedMessage(CLOCK, i * 1_000_000_000, 0, b"{}", "") for i in range(10)]
    clock = FakeClock(start=0.0)
    sent = []
    count = run_schedule(
        schedule(msgs),
        lambda k, p: sent.append(k),
        clock=clock,
        sleep=clock.advance,
        stop=lambda: clock.now >= 3.5,
    )
    assert count == len(sent) == 4  # due at 0, 1, 2, 3 s; stopped while waiting for 4 s


def test_a_bad_path_fails_when_the_schedule_is_made(tmp_path):
    from nad.services.recorder import RecordingError

    with pytest.raises(RecordingError, match="no such recording"):
        schedule(tmp_path / "missing.mcap")


def test_replay_skips_the_malformed_channel(tmp_path):
    path = tmp_path / "run.mcap"
    written = traffic(5, keys=(PROXIMITY,), dt_ns=20_000_000, t0_ns=T0)
    with RecordingWriter(path, metadata={}) as w:
        for key, payload, stamp in written:
            w.write(key, payload, stamp)
            w.write(key, b"\xffnot a message", stamp)
    out = list(schedule(path))
    assert [(m.key, m.payload) for m in out] == [(k, p) for k, p, _ in written]
