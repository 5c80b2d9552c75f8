"""Waiting on an event a test can only look at (a log line, a file, a process's end, a state of
the emulated robot): ask again and again, bounded in time, and go on the moment it holds."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def poll_until(cond: Callable[[], Any], timeout_s: float, period_s: float = 0.02) -> Any:
    """``cond()`` as soon as it is true, asked every ``period_s`` for ``timeout_s`` at most; its
    last (false) value when the time is up."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = cond()
        if value or time.monotonic() >= deadline:
            return value
        time.sleep(period_s)


def wait_until(cond: Callable[[], Any], timeout_s: float, what: str, period_s: float = 0.05) -> Any:
    """``cond()`` as soon as it is true; AssertionError naming ``what`` when ``timeout_s`` is up."""
    value = poll_until(cond, timeout_s, period_s)
    if not value:
        raise AssertionError(f"not within {timeout_s} s: {what}")
    return value
