"""Declarative mapping from bus inputs to stimulus amplitudes.

A stimulus rule (``[[stimulus]]`` in the network file) names a neuron, a condition and two
amplitudes: ``amplitude`` while the condition holds and ``otherwise`` (default 0) while it does
not. A condition is a list of atoms that must all hold (``when``) or of which one must hold
(``when_any``). Atoms:

    always
    <source>.<field>                 truthy field (bools; numbers != 0; strings non-empty)
    not <source>.<field>
    <source>.<field> <op> <number>   op in < <= > >= == != (a number field)
    <source>.<field> == <word>       also != ; a name field (internal) against a bare word
    <source>.<field> == none         also != ; the field has no value (no message yet)
    <atom> and <atom> ...            all of them (lets ``when_any`` hold conjunctions)

Sources and fields:
    gripper   arm, opening, object_present                           (GripperState)
    target    visible, at_bottom, distance, angle, area, bottom_row  (Detection of the current
    ground    ... same fields ...                                     target / ground colour)
    motion    target_distance, target_bearing, ground_distance, ground_bearing,
              target_reached, ground_reached, heading_rate, speed    (MotionState)
    internal  target_color, ground_color                             (set by determine-* neurons)
    proximity max                                                    (largest IR reading)

Stimuli are applied continuously (every step, from the latest message of each kind), not as the
paper's 5-step pulses: continuous percepts keep every AND context saturated (short
pulses with different phases lose their overlap in an AND).
A missing message (none received yet) makes every atom on that source false, except the ones
that ask for a difference (``!=``) or for ``none``.

This module is the language: the atoms parsed and checked, and what each means, evaluated
directly on the inputs (``Atom.holds``). A network's rules run every tick as one function made
from them (``stimulus_code.py``), which tests check against this meaning.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from nad.bus_schemas import Detection, Detections, GripperState, MotionState, Proximity

FIELDS: dict[str, tuple[str, ...]] = {
    "gripper": ("arm", "opening", "object_present"),
    "target": ("visible", "at_bottom", "distance", "angle", "area", "bottom_row"),
    "ground": ("visible", "at_bottom", "distance", "angle", "area", "bottom_row"),
    "motion": (
        "target_distance",
        "target_bearing",
        "ground_distance",
        "ground_bearing",
        "target_reached",
        "ground_reached",
        "heading_rate",
        "speed",
    ),
    "internal": ("target_color", "ground_color"),
    "proximity": ("max",),
}
OPS: dict[str, Callable[[Any, Any], Any]] = {  # Any: a comparison of numbers or of names
    "<=": operator.le,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    ">": operator.gt,
}
ORDERINGS = ("<", "<=", ">", ">=")
# the sources whose fields hold names (colours); every other field holds a number or a bool
NAME_SOURCES = ("internal",)
ANY_COLOR = "any"


class PredicateError(ValueError):
    """An atom that does not parse; the message lists what is allowed."""


@dataclass
class Inputs:
    """The latest value of every input (None = nothing received yet) and the internal variables."""

    gripper: GripperState | None = None
    detections: Detections | None = None
    motion: MotionState | None = None
    proximity: Proximity | None = None
    target_color: str | None = None
    ground_color: str | None = None

    def detection(self, kind: str) -> Detection | None:
        """Detection of the current target ("object") or ground colour, if visible: the largest."""
        target, ground = self.subject_detections()
        return target if kind == "object" else ground if kind == "ground" else None

    def subject_detections(self) -> tuple[Detection | None, Detection | None]:
        """The largest visible detection of the target colour (an object; any colour for
        ``any``) and of the ground colour, in one pass over the detections."""
        target_color, ground_color = self.target_color, self.ground_color
        if self.detections is None or (target_color is None and ground_color is None):
            return None, None
        any_color = target_color == ANY_COLOR
        target = ground = None
        for det in self.detections.detections:
            kind = det.kind
            if kind == "object":
                if (
                    target_color is not None
                    and det.visible
                    and (any_color or det.color == target_color)
                    and (target is None or det.area > target.area)
                ):
                    target = det
            elif (
                kind == "ground"
                and ground_color is not None
                and det.visible
                and det.color == ground_color
                and (ground is None or det.area > ground.area)
            ):
                ground = det
        return target, ground

    def proximity_max(self) -> int | None:
        """The largest IR reading (None: no message yet, or one without readings)."""
        prox = self.proximity
        return None if prox is None or not prox.values else max(prox.values)


def value_of(inputs: Inputs, source: str, name: str) -> object | None:
    """The value an atom on ``source.name`` reads (None: nothing known)."""
    if source == "internal":
        return getattr(inputs, name)
    if source in ("target", "ground"):
        det = inputs.detection("object" if source == "target" else "ground")
        return None if det is None else getattr(det, name)
    if source == "proximity":
        return inputs.proximity_max()
    msg = getattr(inputs, source)
    return None if msg is None else getattr(msg, name)


@dataclass(frozen=True)
class Atom:
    """One checked atom: a field's truth (``op`` None, maybe negated) or a comparison of the
    field with ``target`` (a number, a name, or None for ``none``)."""

    text: str
    source: str
    name: str
    op: str | None = None
    target: float | str | None = None
    negate: bool = False

    def holds(self, inputs: Inputs) -> bool:
        """What the atom means, read off ``inputs`` directly (the compiled rules must agree)."""
        if self.source == "always":
            return True
        value = value_of(inputs, self.source, self.name)
        if self.op is None:
            return bool(value) != self.negate
        if value is None and self.target is not None:
            return self.op == "!="  # nothing known: only "differs from" holds
        return bool(OPS[self.op](value, self.target))


ALWAYS = Atom("always", "always", "")


@dataclass(frozen=True)
class Condition:
    """``atom [and atom ...]``: all of its atoms hold."""

    text: str
    atoms: tuple[Atom, ...]

    def __call__(self, inputs: Inputs) -> bool:
        return all(atom.holds(inputs) for atom in self.atoms)


def parse_condition(text: str) -> Condition:
    """Parse ``atom [and atom ...]``; raises PredicateError naming what is valid."""
    return Condition(text, tuple(parse_atom(part) for part in text.split(" and ")))


def parse_atom(text: str) -> Atom:
    """Parse one atom; raises PredicateError naming what is valid."""
    words = text.split()
    if words == ["always"]:
        return ALWAYS
    negate = bool(words) and words[0] == "not"
    if negate:
        words = words[1:]
    if len(words) not in (1, 3):
        raise PredicateError(
            f"cannot parse {text!r}: expected 'always', '<source>.<field>', 'not <source>.<field>' "
            f"or '<source>.<field> <op> <value>' with op in {' '.join(OPS)}"
        )
    source, _, name = words[0].partition(".")
    if source not in FIELDS:
        raise PredicateError(f"unknown source {source!r} in {text!r}; valid: {', '.join(FIELDS)}")
    if name not in FIELDS[source]:
        raise PredicateError(
            f"unknown field {name!r} of {source!r} in {text!r}; valid: {', '.join(FIELDS[source])}"
        )
    if len(words) == 1:
        return Atom(text, source, name, negate=negate)
    if negate:
        raise PredicateError(f"'not' applies only to a bare field, in {text!r}")
    op, raw = words[1], words[2]
    if op not in OPS:
        raise PredicateError(f"unknown operator {op!r} in {text!r}; valid: {' '.join(OPS)}")
    return Atom(text, source, name, op, _comparand(text, source, op, raw))


def _comparand(text: str, source: str, op: str, raw: str) -> float | str | None:
    """The value an atom compares with, checked against its field's kind and operator: a
    comparison that could only be false (or fail) is an error in the file, not a silent rule."""
    target: float | str | None
    try:
        target = float(raw)
    except ValueError:
        target = None if raw == "none" else raw
    if op in ORDERINGS and not isinstance(target, float):
        raise PredicateError(f"{op!r} needs a number, got {raw!r} in {text!r}")
    if source in NAME_SOURCES and isinstance(target, float):
        raise PredicateError(
            f"{source} fields hold names: compare them with == or != to a word or none, "
            f"got {raw!r} in {text!r}"
        )
    if source not in NAME_SOURCES and isinstance(target, str):
        raise PredicateError(
            f"{source} fields hold numbers: compare them with a number or none, "
            f"got {raw!r} in {text!r}"
        )
    return target


@dataclass
class StimulusRule:
    """A neuron's sensory input: the amplitude it gets while its conditions hold (all, or any),
    ``otherwise`` else."""

    neuron: int
    conditions: list[Condition]
    require_all: bool
    amplitude: float
    otherwise: float = 0.0

    def holds(self, inputs: Inputs) -> bool:
        if self.require_all:
            return all(cond(inputs) for cond in self.conditions)
        return any(cond(inputs) for cond in self.conditions)

    @property
    def text(self) -> list[str]:
        return [cond.text for cond in self.conditions]


def interpreted(rules: list[StimulusRule], n: int, inputs: Inputs) -> list[float]:
    """s_beh by the rules' meaning, rule by rule in order (the reference for the compiled form)."""
    total = [0.0] * n
    for rule in rules:
        total[rule.neuron] += rule.amplitude if rule.holds(inputs) else rule.otherwise
    return total
