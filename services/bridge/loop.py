"""The bridge's serial loop: commands to the robot, polled readings and link health out.

It owns the KheperaLink and runs in its own thread (:meth:`start`), because a serial exchange
blocks for up to its timeout (longer while resynchronising after noise) and reopening a vanished
device may block too; the bus node's dispatch thread must never wait for that. The node thread
only hands commands over (:meth:`on_wheels` ...), under a lock, and wakes the loop so a command
reaches the robot at once instead of at the next poll. Readings are published from this thread
(zenoh publishers are thread-safe; each topic has one publishing thread, so ``seq`` stays sound).

Each round: reopen the port if it is due (backoff), trip the deadman if due, write the commands
that changed, and when the poll is due read every sensor in the same pipelined exchange.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from nad.bus_schemas import UNSTAMPED, BridgeStatus, Message
from nad.services.bridge.command_tracker import CommandTracker, is_command
from nad.services.bridge.link_health import FailureKind, LinkHealth, StateChange
from nad.services.bridge.odometry import EncoderOdometry
from nad.services.bridge.protocol.errors import KheperaProtocolError, LinkClosed, LinkTimeout
from nad.services.bridge.protocol.replies import Reply
from nad.services.bridge.protocol.requests import Request
from nad.services.bridge.readings import POLL_REQUESTS, collect, misaligned, refusals
from nad.services.bridge.transport import KheperaLink
from nad.services.runtime.log import kv

log = logging.getLogger("bridge")


class Sink(Protocol):
    """Where readings and status go: ``publish("sensors/proximity", stamp_ns, message)``, the
    message with an unstamped header (the sink's publisher stamps it)."""

    def publish(self, suffix: str, stamp: int, msg: Message) -> None: ...


@dataclass(frozen=True)
class LoopSettings:
    """The bridge loop's rate, deadman, per-request timeout, failure count before reconnecting and
    backoff (checked on construction)."""

    rate_hz: float = 20.0
    deadman_s: float = 0.2
    timeout_s: float = 0.2
    max_failures: int = 3
    backoff_initial_s: float = 0.1
    backoff_max_s: float = 2.0
    status_period_s: float = 1.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            check_setting(f.name, getattr(self, f.name))
        if self.backoff_max_s < self.backoff_initial_s:
            raise ValueError("backoff_max_s: must be >= backoff_initial_s")

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


def check_setting(name: str, value: float) -> None:
    """The one rule of each LoopSettings field (the command line checks its options with it):
    ``max_failures`` a whole number >= 1, every other a finite number > 0."""
    if name == "max_failures":
        if type(value) is not int or value < 1:
            raise ValueError(f"{name}: must be >= 1, got {value!r}")
    elif not (value > 0 and math.isfinite(value)):  # also refuses NaN
        raise ValueError(f"{name}: must be a number > 0, got {value!r}")


class SerialLoop:
    """The bridge's poll-and-command cycle over one serial link: reads the sensors, sends pending
    commands, reconnects with backoff, reports to ``sink``."""

    def __init__(
        self,
        link: KheperaLink,
        sink: Sink,
        settings: LoopSettings | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        wall_ns: Callable[[], int] = time.time_ns,
    ) -> None:
        self.link = link
        self.sink = sink
        self.settings = settings or LoopSettings()
        s = self.settings
        self.commands = CommandTracker(s.deadman_s)
        self.health = LinkHealth(
            max_failures=s.max_failures,
            backoff_initial=s.backoff_initial_s,
            backoff_max=s.backoff_max_s,
        )
        self.odometry = EncoderOdometry()
        self.polls = 0  # polls whose readings were published
        self.rejected_commands = 0  # bus commands with values that cannot be sent
        self._clock = clock
        self._wall_ns = wall_ns
        self._lock = threading.Lock()  # guards self.commands between the node and the loop
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._next_poll = 0.0
        self._next_status = 0.0

    # --- inputs from the bus (any thread) ---------------------------------------------------------

    def on_wheels(self, left_mps: float, right_mps: float) -> None:
        self._command(lambda c: c.on_wheels(left_mps, right_mps, self._clock()), "wheels")

    def on_arm(self, fraction: float) -> None:
        self._command(lambda c: c.on_arm(fraction), "arm")

    def on_gripper(self, action: str) -> None:
        self._command(lambda c: c.on_gripper(action), "gripper")

    def _command(self, apply: Callable[[CommandTracker], None], what: str) -> None:
        try:
            with self._lock:
                apply(self.commands)
        except ValueError as error:  # NaN and the like: a bug upstream, not a reason to crash
            self.rejected_commands += 1
            if self.rejected_commands == 1 or self.rejected_commands % 100 == 0:
                log.warning(
                    f"ignored a bad {what} command: {error}",
                    extra=kv(rejected=self.rejected_commands),
                )
            return
        self._wake.set()

    # --- lifecycle --------------------------------------------------------------------------------

    def start(self) -> None:
        if self._thread is not None:
            return
        self._publish_status()
        self._thread = threading.Thread(target=self.run, name="khepera-serial", daemon=True)
        self._thread.start()

    def stop(self, join_timeout_s: float = 1.0) -> None:
        """End the loop, stop the wheels, close the port, publish the 'stopped' status."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(join_timeout_s)
            if self._thread.is_alive():
                log.error("serial loop did not end in time; stopping the wheels anyway")
            self._thread = None
        self._stop_wheels_and_close()

    def run(self) -> None:
        while not self._stop.is_set():
            try:
                self.step()
            except Exception as error:  # the loop must outlive any bug in a round
                log.exception("serial loop round failed")
                self._failed("error", f"internal error: {error}")
                self._stop.wait(0.1)
            self._sleep()

    # --- one round --------------------------------------------------------------------------------

    def step(self) -> None:
        """One round (also callable directly, without the thread, in tests)."""
        self._wake.clear()  # commands arriving from here on wake the next wait at once
        now = self._clock()
        if not self.link.is_open:
            if not self.health.may_open(now):
                return
            self._open(now)
            if not self.link.is_open:
                return
        with self._lock:
            if self.commands.check_deadman(now):
                log.warning(
                    f"no wheel command for {self.settings.deadman_s:g} s: stopping the wheels",
                    extra=kv(stops=self.commands.deadman_stops),
                )
            requests = self.commands.pending()
        poll = now >= self._next_poll
        if poll:
            requests += POLL_REQUESTS
            self._next_poll = max(self._next_poll + self.settings.period_s, now)
        if requests:
            self._exchange(requests, poll)
        if self._clock() >= self._next_status:
            self._publish_status()

    def _open(self, now: float) -> None:
        try:
            self.link.open()
        except LinkClosed as error:
            self._report(self.health.open_failed(now, str(error)))
            log.debug("open failed", extra=kv(port=self.link.url, retry_in=self._retry_in()))
            return
        if self.health.opened():
            log.info(
                "port reopened", extra=kv(port=self.link.url, reconnects=self.health.reconnects)
            )
        with self._lock:
            self.commands.forget_robot_state()
        self._next_poll = now

    def _exchange(self, requests: list[Request], poll: bool) -> None:
        try:
            results = self.link.pipeline(requests, self.settings.timeout_s, return_errors=True)
        except LinkTimeout as error:
            self._failed("timeout", f"robot not answering: {error}")
            return
        except LinkClosed as error:
            self._failed("closed", str(error))
            return
        except KheperaProtocolError as error:  # noise on the line (the link has resynchronised)
            self._failed("error", f"garbled reply: {error}")
            return
        stamp = self._wall_ns()
        if misaligned(results):
            # nothing of this exchange is trusted: commands are written again, readings dropped
            bad = [x for x in results if isinstance(x, KheperaProtocolError)]
            self._report(self.health.refused(len(bad), f"garbled reply: {bad[0]}"))
            return
        with self._lock:
            for request, result in zip(requests, results, strict=True):
                if is_command(request) and isinstance(result, Reply):
                    self.commands.confirm(request)
        if poll:
            self._publish_readings(stamp, results)
        refused = refusals(results)
        if refused:
            self._report(self.health.refused(len(refused), f"robot refused: {refused[0]}"))
        else:
            self._report(self.health.succeeded())

    def _publish_readings(self, stamp: int, results: list) -> None:
        readings = collect(results)
        proximity = readings.proximity_message()
        if proximity is not None:
            self.sink.publish("sensors/proximity", stamp, proximity)
        if readings.encoders is not None:
            odo = self.odometry.update(
                readings.encoders.left, readings.encoders.right, self._clock()
            )
            self.sink.publish("sensors/odometry", stamp, odo)
        gripper = readings.gripper_message()
        if gripper is not None:
            self.sink.publish("sensors/gripper", stamp, gripper)
        self.polls += 1

    def _failed(self, kind: FailureKind, reason: str) -> None:
        change, close = self.health.failed(self._clock(), kind, reason)
        if close:
            self.link.close()
        self._report(change)

    # --- status -----------------------------------------------------------------------------------

    def _retry_in(self) -> str:
        return f"{max(0.0, self.health.retry_at - self._clock()):.2f}s"

    def _report(self, change: StateChange | None) -> None:
        if change is None:
            return
        sup = self.health
        counters = kv(
            port=self.link.url, timeouts=sup.timeouts, errors=sup.errors, reconnects=sup.reconnects
        )
        if change.new == "degraded":
            log.warning(f"serial link degraded: {change.reason}", extra=counters)
        elif change.new == "disconnected":
            log.warning(
                f"serial link down: {change.reason}; reconnecting with backoff", extra=counters
            )
        elif change.new == "ok":
            log.info(
                "robot answering" if change.old == "connecting" else "serial link ok again",
                extra=counters,
            )
        self._publish_status()

    def _publish_status(self) -> None:
        sup = self.health
        self.sink.publish(
            "bridge/status",
            self._wall_ns(),
            BridgeStatus(
                header=UNSTAMPED,
                state=sup.state,
                port=self.link.url,
                message=sup.message,
                timeouts=sup.timeouts,
                errors=sup.errors,
                reconnects=sup.reconnects,
            ),
        )
        self._next_status = self._clock() + self.settings.status_period_s

    def _sleep(self) -> None:
        now = self._clock()
        wake_at = [self._next_status]
        if self.link.is_open:
            wake_at.append(self._next_poll)
            with self._lock:
                due = self.commands.deadman_due()
            if due is not None:
                wake_at.append(due)
        else:
            wake_at.append(self.health.retry_at)
        self._wake.wait(max(0.0, min(wake_at) - now))

    # --- shutdown ---------------------------------------------------------------------------------

    def _stop_wheels_and_close(self) -> None:
        stopped = False
        try:
            if not self.link.is_open:
                self.link.open()  # one attempt: the robot may be back
            self.link.request(self.commands.stop_request, self.settings.timeout_s)
            stopped = True
        except KheperaProtocolError as error:
            log.error(f"could not stop the wheels at exit: {error}", extra=kv(port=self.link.url))
        finally:
            self.link.close()
        if stopped:
            log.info("wheels stopped, port closed", extra=kv(port=self.link.url))
        self.health.stopped()
        self._publish_status()
