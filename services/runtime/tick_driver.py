"""Firing a node's tick handler per its time mode, and lockstep inputs a node waits for itself.

:class:`LockstepInputs` collects, per tick, the inputs stamped for it (a :class:`LockstepGate`
fed by the node's subscriptions). :class:`TickDriver` fires ``fn(tick, msgs)``: on the wall clock,
on each ``nad/clock`` tick with the newest inputs, or in lockstep once a tick's inputs are in.
The simulator, which is the clock, uses :class:`LockstepInputs` directly to wait for commands.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from nad.bus_schemas.sensors import Clock
from nad.services.runtime.log import kv
from nad.services.runtime.ticker import LockstepGate, Tick, TimeMode

if TYPE_CHECKING:
    from nad.services.runtime.node import Node

TickHandler = Callable[[Tick, dict[str, Any]], None]
# Logged for every lockstep tick fired without all its inputs (a peer slow, dead or restarting).
LATE_TICK = "lockstep tick fired after timeout without inputs"
# Logged by the simulator (the clock) for every lockstep tick it stepped without all the commands.
COMMANDS_LATE = "commands missing, stepping with the last ones"
_WAIT_SLICE_S = 0.005  # a waiting loop's longest sleep between checks of the gate's timeout


class LockstepInputs:
    """The node's subscriptions to ``inputs`` (suffix -> lag in ticks, 0 or 1), gathered per tick.

    ``on_arrival`` runs after each input is filed (the tick driver fires ready ticks there).
    ``routes`` (input name -> (suffix, robot)) subscribes inputs of other robots under names of
    their own (the simulator of several robots); by default each name is a suffix of the node's robot."""

    def __init__(
        self,
        node: Node,
        inputs: Mapping[str, int],
        timeout_s: float,
        on_arrival: Callable[[], None] | None = None,
        routes: Mapping[str, tuple[str, str | None]] | None = None,
    ):
        self.gate = LockstepGate(inputs, timeout_s=timeout_s)
        self._on_arrival = on_arrival
        for name in inputs:
            if routes:
                suffix, robot = routes[name]
                node.subscribe(suffix, self._filer(name), robot=robot)
            else:
                node.subscribe(name, self._filer(name))

    def _filer(self, name: str):
        def on_input(msg, _key: str) -> None:
            self.gate.on_input(name, msg.header.stamp, msg)
            if self._on_arrival is not None:
                self._on_arrival()

        return on_input

    def open(self, tick: Tick) -> None:
        """Start waiting for ``tick``'s inputs."""
        self.gate.on_clock(tick.index, tick.stamp, tick.dt)

    def ready(self) -> list[tuple[Tick, dict[str, Any]]]:
        return self.gate.ready()

    def wait(self, node: Node, tick: Tick) -> tuple[Tick, dict[str, Any]] | None:
        """Open ``tick`` and dispatch the node's inbox until its inputs are in or the gate's
        timeout passed (the tick then lists what is missing); None if the node stops first."""
        self.open(tick)
        while not node.stopping:
            ready = self.gate.ready()
            if ready:
                return ready[-1]
            node.poll(_WAIT_SLICE_S)
        return None


class TickDriver:
    """Calls a service's tick handler with its newest inputs: on the wall clock, on every sim tick,
    or in lockstep once a tick's inputs have arrived."""

    def __init__(
        self,
        node: Node,
        inputs: Mapping[str, int],
        fn: TickHandler,
        period_s: float,
        lockstep_timeout_s: float,
    ):
        self.node, self.fn = node, fn
        self.names = tuple(inputs)
        self.lockstep: LockstepInputs | None = None
        self._fresh: dict[str, Any] = {}
        self._wall_tick = 0
        self._period_s = period_s
        if node.time_mode is TimeMode.LOCKSTEP:
            self.lockstep = LockstepInputs(
                node, inputs, lockstep_timeout_s, on_arrival=self.fire_ready
            )
        else:
            for suffix in inputs:
                node.subscribe(suffix, self._keeper(suffix))
        if node.time_mode is TimeMode.WALL:
            node.every(period_s, self._on_wall_period)

    def _keeper(self, suffix: str):
        def keep(msg, _key: str) -> None:
            self._fresh[suffix] = msg

        return keep

    def _take_fresh(self) -> dict[str, Any]:
        return {s: self._fresh.pop(s, None) for s in self.names}

    def on_clock(self, msg: Clock) -> None:
        tick = Tick(msg.tick, msg.header.stamp, msg.dt)
        if self.lockstep is not None:
            self.node.tick_time.clock_seen(tick.index)
            self.lockstep.open(tick)
            self.fire_ready()
        else:
            self._fire(tick, self._take_fresh())

    def _on_wall_period(self) -> None:
        self._fire(Tick(self._wall_tick, time.time_ns(), self._period_s), self._take_fresh())
        self._wall_tick += 1

    def fire_ready(self) -> None:
        """Lockstep: fire every tick whose inputs are in (or whose wait timed out)."""
        if self.lockstep is None:
            return
        for tick, msgs in self.lockstep.ready():
            if tick.missing:
                self.node.log.warning(
                    LATE_TICK, extra=kv(tick=tick.index, missing=",".join(tick.missing))
                )
            self._fire(tick, msgs)

    def _fire(self, tick: Tick, msgs: dict[str, Any]) -> None:
        started = self.node.tick_time.fired(tick.index)
        try:
            self.fn(tick, {s: msgs.get(s) for s in self.names})
        except Exception:
            self.node.drops.handler_failed("tick handler failed", tick=tick.index)
        finally:
            self.node.tick_time.done(started)
