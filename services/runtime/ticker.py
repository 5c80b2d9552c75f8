"""When a node fires: on the wall clock, on each ``nad/clock`` tick, or in lockstep.

In lockstep a node fires once per clock tick, when every declared input stamped with that tick has
arrived (an input with lag 1 must carry the previous tick's stamp). So a closed loop in
simulation computes the same thing whatever the machine load. A tick whose inputs do not all
arrive within ``timeout_s`` fires anyway with what it has, and says so: never a hang, never a
skipped tick.

:class:`LockstepGate` is pure (no bus, no threads); the node feeds it and polls it.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from nad.services.runtime.log import logged_fields

MAX_EARLY_TICKS = 1000  # ticks of inputs held while their clock has not arrived


class TimeMode(enum.Enum):
    """What clock a service's ticks follow."""

    WALL = "wall"  # fire every period on the wall clock
    SIM = "sim"  # fire on every nad/clock tick with the latest inputs
    LOCKSTEP = "lockstep"  # fire on every tick once its inputs have arrived


@dataclass(frozen=True)
class Tick:
    """One control tick: its index, stamp and length, and the inputs that were missing."""

    index: int
    stamp: int  # ns
    dt: float  # s
    missing: tuple[str, ...] = ()  # inputs that had not arrived (lockstep timeout only)


@dataclass
class _Pending:
    tick: Tick
    arrived_at: float
    inputs: dict[str, Any] = field(default_factory=dict)
    warned: bool = False


class LockstepGate:
    """Collects inputs per tick and releases ticks in order when complete.

    inputs: input name -> lag in ticks (0 = stamped with this tick, 1 = with the previous one).
    """

    def __init__(
        self,
        inputs: Mapping[str, int],
        timeout_s: float = 2.0,
        now: Callable[[], float] = time.monotonic,
    ):
        if any(lag not in (0, 1) for lag in inputs.values()):
            raise ValueError("lockstep input lag must be 0 or 1")
        self.inputs = dict(inputs)
        self.timeout_s = timeout_s
        self._now = now
        self._pending: list[_Pending] = []
        self._by_stamp: dict[int, dict[str, Any]] = {}  # early arrivals, keyed by stamp
        self._stamps: dict[int, int] = {}  # tick index -> stamp
        self._last_fired: int | None = None
        self.late_fires = 0
        self.stale = 0

    def on_clock(self, index: int, stamp: int, dt: float) -> None:
        if self._last_fired is not None and index <= self._last_fired:
            return  # a repeated or old clock message
        if any(p.tick.index == index for p in self._pending):
            return
        self._stamps[index] = stamp
        self._pending.append(_Pending(Tick(index, stamp, dt), self._now()))
        self._pending.sort(key=lambda p: p.tick.index)

    def on_input(self, name: str, stamp: int, msg: Any) -> None:
        if name not in self.inputs:
            return
        for p in self._pending:
            if self._wanted_stamp(p.tick, name) == stamp:
                p.inputs[name] = msg
                return
        if self._stamps and stamp < min(self._stamps.values()) and not self._pending:
            self.stale += 1
            return
        self._by_stamp.setdefault(stamp, {})[name] = msg
        if len(self._by_stamp) > MAX_EARLY_TICKS:  # inputs but no clock: keep memory bounded
            del self._by_stamp[min(self._by_stamp)]
            self.stale += 1

    def _wanted_stamp(self, tick: Tick, name: str) -> int | None:
        if self.inputs[name] == 0:
            return tick.stamp
        return self._stamps.get(tick.index - 1)

    def _required(self, tick: Tick) -> list[str]:
        # A lag-1 input of the first tick this node sees cannot exist yet.
        return [n for n, lag in self.inputs.items() if lag == 0 or (tick.index - 1) in self._stamps]

    def ready(self) -> list[tuple[Tick, dict[str, Any]]]:
        """Ticks to fire now, in order, each with its inputs (absent ones missing from the dict)."""
        out = []
        while self._pending:
            p = self._pending[0]
            for name in self.inputs:
                want = self._wanted_stamp(p.tick, name)
                early = self._by_stamp.get(want) if want is not None else None
                if early and name in early and name not in p.inputs:
                    p.inputs[name] = early.pop(name)
            missing = tuple(n for n in self._required(p.tick) if n not in p.inputs)
            if missing and self._now() - p.arrived_at < self.timeout_s:
                break
            if missing:
                self.late_fires += 1
            self._pending.pop(0)
            self._last_fired = p.tick.index
            tick = Tick(p.tick.index, p.tick.stamp, p.tick.dt, missing)
            out.append((tick, p.inputs))
            self._forget_before(p.tick.index - 1)
        return out

    def _forget_before(self, index: int) -> None:
        keep_from = self._stamps.get(index)
        for i in [i for i in self._stamps if i < index]:
            del self._stamps[i]
        if keep_from is not None:
            for s in [s for s in self._by_stamp if s < keep_from]:
                del self._by_stamp[s]


# The line a ticking node logs (info) on close; bench/bench_lockstep.py reads it back.
TICK_TIME = "tick time"


class TickTime:
    """Where a node's ticks go: ``compute`` (in its tick handler) and, in lockstep, ``wait`` (from
    the tick's clock arriving to the tick firing: inputs not yet in). Two clock reads a tick."""

    _MAX_PENDING = 10_000  # clock arrivals held for ticks not yet fired

    def __init__(self) -> None:
        self.ticks = 0
        self.compute_s = self.wait_s = 0.0
        self._clock: dict[int, float] = {}

    def clock_seen(self, tick: int) -> None:
        if len(self._clock) < self._MAX_PENDING:
            self._clock[tick] = time.perf_counter()

    def fired(self, tick: int) -> float:
        """The tick handler starts now; returns the start, for :meth:`done`."""
        now = time.perf_counter()
        seen = self._clock.pop(tick, None)
        if seen is not None:
            self.wait_s += now - seen
        return now

    def done(self, started: float) -> None:
        self.add(time.perf_counter() - started, 0.0)

    def add(self, compute_s: float, wait_s: float) -> None:
        """One tick of a node that times itself (the simulator)."""
        self.ticks += 1
        self.compute_s += compute_s
        self.wait_s += wait_s

    def fields(self) -> dict[str, float | int]:
        return {
            "ticks": self.ticks,
            "compute_ms": round(self.compute_s * 1e3, 2),
            "wait_ms": round(self.wait_s * 1e3, 2),
        }


def tick_times(log_text: str) -> dict[str, float] | None:
    """The fields of the last :data:`TICK_TIME` line in a node's log text, or None."""
    found = None
    for line in log_text.splitlines():
        fields = logged_fields(line, TICK_TIME + " ")
        if fields and "ticks" in fields:
            found = {name: float(value) for name, value in fields.items() if value}
    return found
