"""Node timers keep their cadence: a late timer fires once and skips the periods it missed."""

from __future__ import annotations

import pytest

from nad.services.runtime.timers import Timers


class FakeClock:
    """A settable monotonic clock (seconds) for the timers."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_a_late_timer_fires_once_then_keeps_its_cadence():
    clock = FakeClock()
    timers = Timers(clock)
    fired: list[float] = []
    timers.add(0.25, lambda: fired.append(clock.now))

    def run_due() -> None:
        for fn in timers.due():
            fn()

    clock.now = 100.125
    run_due()
    assert fired == []  # not due yet
    assert timers.wait_s(1.0) == pytest.approx(0.125)
    clock.now = 100.25
    run_due()
    assert fired == [100.25]  # due at 100.25
    clock.now = 101.5625  # the node was busy for about 5 periods
    run_due()
    run_due()
    assert fired == [100.25, 101.5625]  # one catch-up call, no burst of the missed ones
    clock.now = 101.6875
    run_due()
    assert len(fired) == 2  # the cadence is kept: next due at 101.75, not 101.8125
    clock.now = 101.75
    run_due()
    assert fired[-1] == 101.75 and len(fired) == 3


def test_a_loop_without_timers_waits_its_cap_and_a_bad_period_is_refused():
    timers = Timers(FakeClock())
    assert timers.wait_s(0.1) == 0.1
    with pytest.raises(ValueError, match="period must be > 0"):
        timers.add(0, lambda: None)
