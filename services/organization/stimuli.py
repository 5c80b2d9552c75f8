"""Declarative mapping from bus inputs to stimulus amplitudes.

A stimulus rule (``[[stimulus]]`` in the network file) names a neuron, a condition and two
amplitudes: ``amplitude`` while the condition holds and ``otherwise`` (default 0) while it does
not. A condition is a list of atoms that must all hold (``when``) or of which one must hold
(``when_any``). Atoms:

    always
    <source>.<field>                 truthy field (bools; numbers != 0; strings non-empty)
    not <source>.<field>
    <source>.<field> <op> <value>    op in < <= > >= == != ; value a number or a bare word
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
A missing message (none received yet) makes every atom on that source false.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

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
    # while StimulusMap.apply reads these inputs (they do not change meanwhile): each kind's
    # detection, found once instead of once per rule that asks
    _found: dict[str, Detection | None] | None = field(default=None, repr=False, compare=False)

    def detection(self, kind: str) -> Detection | None:
        """Detection of the current target ("object") or ground colour, if visible."""
        if self._found is None:
            return self._detection(kind)
        if kind not in self._found:
            self._found[kind] = self._detection(kind)
        return self._found[kind]

    def _detection(self, kind: str) -> Detection | None:
        color = self.target_color if kind == "object" else self.ground_color
        if color is None or self.detections is None:
            return None
        best = None
        for det in self.detections.detections:
            wanted = det.color == color or (color == ANY_COLOR and kind == "object")
            if (
                det.kind == kind
                and det.visible
                and wanted
                and (best is None or det.area > best.area)
            ):
                best = det
        return best


def _value(inputs: Inputs, source: str, name: str) -> object | None:
    if source == "internal":
        return getattr(inputs, name)
    if source in ("target", "ground"):
        det = inputs.detection("object" if source == "target" else "ground")
        return None if det is None else getattr(det, name)
    if source == "proximity":
        prox = inputs.proximity
        return None if prox is None or not prox.values else max(prox.values)
    msg = getattr(inputs, source)
    return None if msg is None else getattr(msg, name)


def parse_condition(text: str) -> Callable[[Inputs], bool]:
    """Compile ``atom [and atom ...]`` into one predicate on Inputs."""
    atoms = [parse_atom(part) for part in text.split(" and ")]
    if len(atoms) == 1:
        return atoms[0]
    return lambda inputs: all(atom(inputs) for atom in atoms)


def parse_atom(text: str) -> Callable[[Inputs], bool]:
    """Compile one atom into a predicate on Inputs; raises PredicateError naming what is valid."""
    words = text.split()
    if words == ["always"]:
        return lambda _inputs: True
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
        return lambda inputs: bool(_value(inputs, source, name)) != negate
    if negate:
        raise PredicateError(f"'not' applies only to a bare field, in {text!r}")
    op_text, raw = words[1], words[2]
    if op_text not in OPS:
        raise PredicateError(f"unknown operator {op_text!r} in {text!r}; valid: {' '.join(OPS)}")
    op = OPS[op_text]
    target: object
    try:
        target = float(raw)
    except ValueError:
        target = None if raw == "none" else raw
    if isinstance(target, str) and op_text not in ("==", "!="):
        raise PredicateError(f"{op_text!r} needs a number, got {raw!r} in {text!r}")

    def atom(inputs: Inputs) -> bool:
        value = _value(inputs, source, name)
        if value is None and target is not None:
            return op_text == "!="  # nothing known: only "differs from" holds
        if isinstance(target, float) and isinstance(value, str):
            return False
        return bool(op(value, target))

    return atom


@dataclass
class StimulusRule:
    """A neuron's sensory input: the amplitude it gets while its conditions hold (all, or any),
    ``otherwise`` else."""

    neuron: int
    atoms: list[Callable[[Inputs], bool]]
    require_all: bool
    amplitude: float
    otherwise: float = 0.0
    text: list[str] = field(default_factory=list)

    def holds(self, inputs: Inputs) -> bool:
        if len(self.atoms) == 1:  # most rules: all and any of one atom are the atom
            return self.atoms[0](inputs)
        if self.require_all:
            return all(atom(inputs) for atom in self.atoms)
        return any(atom(inputs) for atom in self.atoms)


class StimulusMap:
    """All rules of a network; ``apply`` writes s_beh for the current inputs."""

    def __init__(self, rules: list[StimulusRule], n: int):
        self.rules = rules
        self.n = n

    def apply(self, inputs: Inputs, out: np.ndarray) -> np.ndarray:
        # summed on plain floats in rule order (the same additions as on the array's elements,
        # without a numpy scalar per rule), then written at once
        total = [0.0] * self.n
        inputs._found = {}
        try:
            for rule in self.rules:
                total[rule.neuron] += rule.amplitude if rule.holds(inputs) else rule.otherwise
        finally:
            inputs._found = None
        out[:] = total
        return out
