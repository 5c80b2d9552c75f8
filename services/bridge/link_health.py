"""Health of the serial link: the BridgeStatus state machine, its counters and reconnect backoff.

Pure: the serial loop reports what happened (opened, an exchange succeeded, failed, ...) with the
time; LinkHealth answers with the state change, if any, so each change is logged and
published once however many polls fail in a row.

  connecting    started, no good exchange yet
  ok            the last exchange was answered completely
  degraded      the last exchange failed or was partly refused, but the robot is still there
  disconnected  the port is gone, or ``max_failures`` exchanges in a row failed: the port is
                closed and reopened with backoff (``backoff_initial`` doubling to ``backoff_max``,
                reset by the next good exchange)
  stopped       the bridge is shutting down
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

LinkState = Literal["connecting", "ok", "degraded", "disconnected", "stopped"]
FailureKind = Literal["timeout", "error", "closed"]


@dataclass(frozen=True)
class StateChange:
    """One transition of the serial link's state, with the reason."""

    old: LinkState
    new: LinkState
    reason: str


class LinkHealth:
    """The serial link's state (connecting, ok, degraded, disconnected, stopped) from request
    outcomes, with the exponential backoff before each reconnect."""

    def __init__(
        self, *, max_failures: int = 3, backoff_initial: float = 0.1, backoff_max: float = 2.0
    ) -> None:
        # the values come from LoopSettings, which checks them (max_failures >= 1, 0 < initial <= max)
        self.max_failures = max_failures
        self.backoff_initial = backoff_initial
        self.backoff_max = backoff_max
        self.state: LinkState = "connecting"
        self.message = ""
        self.timeouts = 0
        self.errors = 0
        self.reconnects = 0
        self.failures = 0  # failed exchanges in a row
        self.retry_at = 0.0  # earliest time of the next open attempt
        self.delay = backoff_initial  # the backoff the next loss will wait
        self._opened_before = False

    # --- port -----------------------------------------------------------------------------------

    def may_open(self, now: float) -> bool:
        return self.state != "stopped" and now >= self.retry_at

    def opened(self) -> bool:
        """The port opened; True if this re-established a link (the robot state is unknown)."""
        again = self._opened_before
        if again:
            self.reconnects += 1
        self._opened_before = True
        return again

    def open_failed(self, now: float, reason: str) -> StateChange | None:
        return self._lose(now, reason)

    # --- exchanges ------------------------------------------------------------------------------

    def succeeded(self) -> StateChange | None:
        self.failures = 0
        self.delay = self.backoff_initial
        return self._enter("ok", "")

    def refused(self, count: int, reason: str) -> StateChange | None:
        """The robot answered, but refused or garbled ``count`` requests of the exchange."""
        self.errors += count
        self.failures = 0
        self.delay = self.backoff_initial
        return self._enter("degraded", reason)

    def failed(self, now: float, kind: FailureKind, reason: str) -> tuple[StateChange | None, bool]:
        """An exchange failed. Returns the state change and whether to close the port now."""
        if kind == "timeout":
            self.timeouts += 1
        else:
            self.errors += 1
        self.failures += 1
        give_up = (
            kind == "closed" or self.failures >= self.max_failures or self.state == "disconnected"
        )
        if give_up:
            return self._lose(now, reason), True
        return self._enter("degraded", reason), False

    def stopped(self) -> StateChange | None:
        return self._enter("stopped", "bridge stopped")

    # --- internals ------------------------------------------------------------------------------

    def _lose(self, now: float, reason: str) -> StateChange | None:
        self.retry_at = now + self.delay
        self.delay = min(self.delay * 2, self.backoff_max)
        return self._enter("disconnected", reason)

    def _enter(self, state: LinkState, reason: str) -> StateChange | None:
        if self.state == "stopped":
            return None
        if state == self.state:
            return None  # the reason of the first failure stays the message: logged once
        change = StateChange(self.state, state, reason)
        self.state, self.message = state, reason
        return change
