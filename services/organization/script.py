"""Goal scripts: goal changes scheduled at a step, a sim time, or when a neuron goes on or off.

A script is a TOML file of ``[[goal]]`` entries, applied in order (each entry is armed once the
one before it has fired)::

    [[goal]]                      # at the start
    set = "deliver"
    params = { object = "blue", ground = "lightyellow" }

    [[goal]]                      # once the grasp begins
    on = "closeGripper"           # or off = "...", at_step = N, at_time = SECONDS
    set = "push"
    params = { object = "blue", ground = "lightyellow" }

    [[goal]]
    at_time = 90.0
    cancel = true

The organization applies it itself (``--goals FILE``), from its own steps and neurons, so a
scripted change lands at the same step in every lockstep run. Pure: no bus, no I/O but the read.
"""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from nad.bus_schemas import GoalRequest
from nad.services.organization.goals import GoalBook, GoalError
from nad.services.organization.network import Network

TRIGGERS = ("at_step", "at_time", "on", "off")
FIELDS = {*TRIGGERS, "set", "params", "cancel"}


class ScriptError(ValueError):
    """A goal script that cannot be used; the message names the file, the entry and the field."""


@dataclass(frozen=True)
class ScriptEntry:
    """One goal request of a goal script and when it fires (at a step, at a time, or when a neuron
    goes on or off)."""

    trigger: str  # 'at_step' | 'at_time' | 'on' | 'off' ('at_step' 0 when none is given)
    value: float  # the step, the time in s, or the neuron's index
    request: GoalRequest

    def describe(self, labels: Sequence[str]) -> str:
        what = "cancel" if self.request.action == "cancel" else _goal_text(self.request)
        when = {
            "at_step": f"at step {int(self.value)}",
            "at_time": f"at t = {self.value:g} s",
            "on": f"when {labels[int(self.value)]} goes on",
            "off": f"when {labels[int(self.value)]} goes off",
        }[self.trigger]
        return f"{when}: {what}"


def _goal_text(req: GoalRequest) -> str:
    args = ", ".join(f"{k}={v}" for k, v in sorted(req.params.items()))
    return f"{req.goal}({args})"


def load_script(path: str | Path, net: Network) -> list[ScriptEntry]:
    """Read and check a goal script against ``net``; raises ScriptError naming the field."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as err:
        raise ScriptError(f"goal script {path}: cannot read it ({err.strerror or err})") from err
    except tomllib.TOMLDecodeError as err:
        raise ScriptError(f"goal script {path}: not valid TOML ({err})") from err
    return parse_script(data, net, str(path))


def parse_script(data: dict, net: Network, where: str = "goal script") -> list[ScriptEntry]:
    extra = sorted(set(data) - {"goal"})
    if extra:
        raise ScriptError(
            f"{where}: unknown table or key {', '.join(map(repr, extra))}; "
            "a script is a list of [[goal]] entries"
        )
    entries = data.get("goal")
    if (
        not isinstance(entries, list)
        or not entries
        or not all(isinstance(e, dict) for e in entries)
    ):
        raise ScriptError(f"{where}: needs at least one [[goal]] entry")
    book = GoalBook(net)
    return [_entry(e, net, book, f"{where}: goal[{i}]") for i, e in enumerate(entries, 1)]


def _entry(e: dict, net: Network, book: GoalBook, where: str) -> ScriptEntry:
    unknown = sorted(set(e) - FIELDS)
    if unknown:
        raise ScriptError(
            f"{where}: unknown field {', '.join(map(repr, unknown))}; "
            f"fields: {', '.join(sorted(FIELDS))}"
        )
    triggers = [t for t in TRIGGERS if t in e]
    if len(triggers) > 1:
        raise ScriptError(f"{where}: give one trigger, not {' and '.join(triggers)}")
    trigger = triggers[0] if triggers else "at_step"
    value = _trigger_value(trigger, e.get(trigger, 0), net, f"{where}.{trigger}")
    if ("set" in e) == (e.get("cancel") is True):
        raise ScriptError(f'{where}: give either set = "GOAL" or cancel = true')
    if "cancel" in e and e["cancel"] is not True:
        raise ScriptError(f"{where}.cancel: must be true (or leave it out), not {e['cancel']!r}")
    if "cancel" in e:
        if "params" in e:
            raise ScriptError(f"{where}.params: a cancel takes no parameters")
        return ScriptEntry(trigger, value, GoalRequest(action="cancel"))
    goal, params = e["set"], e.get("params", {})
    if not isinstance(goal, str):
        raise ScriptError(f"{where}.set: a goal name, not {goal!r}")
    if not isinstance(params, dict) or not all(isinstance(v, str) for v in params.values()):
        raise ScriptError(
            f'{where}.params: a table of NAME = "VALUE" strings, e.g. {{ object = "green" }}'
        )
    try:
        book.resolve(goal, params)
    except GoalError as err:
        raise ScriptError(f"{where}.set: {err}") from err
    return ScriptEntry(trigger, value, GoalRequest(action="set", goal=goal, params=dict(params)))


def _trigger_value(trigger: str, raw, net: Network, where: str) -> float:
    if trigger in ("on", "off"):
        if isinstance(raw, int) and not isinstance(raw, bool) and 0 <= raw < net.n:
            return float(raw)
        if isinstance(raw, str) and raw in net.index:
            return float(net.index[raw])
        close = difflib.get_close_matches(str(raw), net.labels, n=3)
        hint = (
            f"; did you mean {', '.join(close)}?"
            if close
            else " (a label or number of the network)"
        )
        raise ScriptError(f"{where}: no neuron {raw!r}{hint}")
    ok = isinstance(raw, int if trigger == "at_step" else (int, float)) and not isinstance(
        raw, bool
    )
    if not ok or raw < 0:
        kind = "a step number" if trigger == "at_step" else "a time in seconds"
        raise ScriptError(f"{where}: {kind} >= 0, not {raw!r}")
    return float(raw)


@dataclass
class ScriptRunner:
    """Which script entry fires when. The node asks ``due()`` before each step (with the step
    about to be taken and its sim time) and reports each step's activations to ``observe()``;
    a neuron trigger seen after step k fires before step k + 1. "Goes on" is a change: a
    neuron already on when its entry is armed must go off and on again."""

    entries: list[ScriptEntry]
    next: int = 0
    fired: list[tuple[int, ScriptEntry]] = field(default_factory=list)
    _last = None  # the activations after the last step (none yet: every neuron at rest)
    _was_on: bool = False  # the armed entry's neuron at the last step
    _neuron_fired: bool = False

    @property
    def done(self) -> bool:
        return self.next >= len(self.entries)

    def due(self, step: int, time_s: float) -> GoalRequest | None:
        """The request to apply before ``step`` (at sim time ``time_s``), if one is due. One per
        step: the core takes one request per step, and each must show in the goal history."""
        if self.done:
            return None
        e = self.entries[self.next]
        hit = {
            "at_step": step >= e.value,
            "at_time": time_s >= e.value - 1e-9,
            "on": self._neuron_fired,
            "off": self._neuron_fired,
        }[e.trigger]
        if not hit:
            return None
        self.fired.append((step, e))
        self.next += 1
        self._arm()
        return e.request

    def _arm(self) -> None:
        self._neuron_fired = False
        if not self.done and self.entries[self.next].trigger in ("on", "off"):
            neuron = int(self.entries[self.next].value)
            self._was_on = self._last is not None and bool(self._last[neuron] > 0)

    def observe(self, u) -> None:
        """After a step: has the armed entry's neuron gone on (or off) since it was armed?"""
        self._last = u
        if self.done or self._neuron_fired:
            return
        e = self.entries[self.next]
        if e.trigger not in ("on", "off"):
            return
        now = bool(u[int(e.value)] > 0)
        wanted = e.trigger == "on"
        if now == wanted and self._was_on != wanted:
            self._neuron_fired = True
        self._was_on = now
