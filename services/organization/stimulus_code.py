"""A network's stimulus rules as one Python function, made once when the network is compiled.

Evaluated rule by rule (``stimuli.interpreted``), each atom looks its value up by source and
field name, and a tick spends most of its stimulus time in those look-ups and calls. The
function made here reads every value the rules ask for once, into a local variable, and holds
each neuron's sum as one expression of those variables, so a tick is one call. Its source is kept
(``StimulusMap.source``) and shown in tracebacks, where each neuron's line carries its rules'
text as a comment: an error names the rule. It writes s_beh with one ``struct.pack_into``
(packed.py): the neurons with rules as doubles, those without as pad bytes, which ``pack_into``
zero-fills (a test keeps that true).

What the function gives equals the rules' meaning for every input, bit for bit (tests compare it
with ``stimuli.interpreted`` on random inputs):
- an atom's value is read as ``Atom.holds`` reads it, once (the inputs do not change meanwhile);
- a comparison with a number is guarded against "nothing known" (None) as ``Atom.holds`` is:
  false, except ``!=``, which holds; ``== none`` is ``is None`` (the values are numbers, bools,
  names or None, none of which equals None otherwise);
- a neuron's sum adds its rules' terms in rule order, from the first term rather than from 0.0:
  the amplitudes are stored with ``+ 0.0``, which turns -0.0 into 0.0 and changes nothing else,
  so no term is -0.0 and ``0.0 + t == t`` exactly;
- a packed double is the float's 8 bytes as they are (-0.0 and NaN included).
"""

from __future__ import annotations

import linecache
import math
import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from nad.services.organization.packed import layout
from nad.services.organization.stimuli import (
    ALWAYS,
    FIELDS,
    Atom,
    Condition,
    Inputs,
    StimulusRule,
)

# how the function's preamble reads a message, and a field of it, per source
_MESSAGES = {
    "gripper": "inputs.gripper",
    "motion": "inputs.motion",
    "target": 'inputs.detection("object")',
    "ground": 'inputs.detection("ground")',
}
_WHOLE = {  # sources whose one value is the whole look-up
    ("internal", "target_color"): "inputs.target_color",
    ("internal", "ground_color"): "inputs.ground_color",
    ("proximity", "max"): "inputs.proximity_max()",
}


class _Writer:
    """The function's source: the preamble's look-ups (each once), then the returned sums."""

    def __init__(self) -> None:
        self.preamble: list[str] = []
        self._read: set[str] = set()
        self.constants: dict[str, float] = {}  # non-finite amplitudes, bound by name

    def value(self, source: str, name: str) -> str:
        """The local variable holding ``source.name``, read in the preamble on first use."""
        if name not in FIELDS.get(source, ()):  # only the language's names become code
            raise ValueError(f"no field {source}.{name} in the stimulus language")
        var = f"{source}_{name}"
        if var not in self._read:
            self._read.add(var)
            if (source, name) in _WHOLE:
                self.preamble.append(f"    {var} = {_WHOLE[source, name]}")
            else:
                if source not in self._read:
                    self._read.add(source)
                    self.preamble.append(f"    {source} = {_MESSAGES[source]}")
                self.preamble.append(f"    {var} = None if {source} is None else {source}.{name}")
        return var

    def number(self, x: float) -> str:
        """A literal of ``x + 0.0`` (no -0.0; as a comparand it equals x); a non-finite one is
        a named constant."""
        x = float(x) + 0.0
        if math.isfinite(x):
            return repr(x)
        name = f"k{len(self.constants)}"
        self.constants[name] = x
        return name

    def atom(self, atom: Atom) -> str:
        if atom.source == "always":
            return "True"
        var = self.value(atom.source, atom.name)
        if atom.op is None:
            return f"not {var}" if atom.negate else var
        if atom.target is None:  # == none, != none
            return f"{var} is None" if atom.op == "==" else f"{var} is not None"
        target = repr(atom.target) if isinstance(atom.target, str) else self.number(atom.target)
        if atom.op in ("==", "!="):
            # None == x is false and None != x true, as Atom.holds gives for "nothing known"
            return f"{var} {atom.op} {target}"
        return f"({var} is not None and {var} {atom.op} {target})"

    def condition(self, cond: Condition, bracket: bool = False) -> str:
        """The atoms' conjunction (``bracket``: in brackets if it has more than one atom)."""
        text = " and ".join(self.atom(atom) for atom in cond.atoms)
        return f"({text})" if bracket and len(cond.atoms) > 1 else text

    def rule(self, rule: StimulusRule) -> str:
        """The rule's term: its amplitude if its conditions hold (all, or any), else otherwise."""
        amplitude, otherwise = self.number(rule.amplitude), self.number(rule.otherwise)
        if rule.conditions[0].atoms == (ALWAYS,) and len(rule.conditions) == 1:
            return amplitude
        if rule.require_all:
            holds = " and ".join(self.condition(cond) for cond in rule.conditions)
        else:  # "and" binds tighter than "or": the brackets are only for the reader
            holds = " or ".join(self.condition(cond, bracket=True) for cond in rule.conditions)
        return f"({amplitude} if {holds} else {otherwise})"

    def lines(self) -> list[str]:
        """The preamble; a function that reads both the target's and the ground's detection
        finds them in one pass (``Inputs.subject_detections``), where the first was read."""
        reads = {f"    {source} = {_MESSAGES[source]}": source for source in ("target", "ground")}
        at = [i for i, line in enumerate(self.preamble) if line in reads]
        if len(at) < 2:
            return self.preamble
        lines = list(self.preamble)
        lines[at[0]] = "    target, ground = inputs.subject_detections()"
        del lines[at[1]]
        return lines


def generate(rules: list[StimulusRule], n: int, labels: list[str] | None = None) -> tuple:
    """The source of ``stimuli(inputs, out)``, which writes s_beh into ``out`` (n contiguous
    doubles): a neuron's rules summed, 0.0 for a neuron without rules; the struct format of
    that write, and the constants the source names."""
    writer = _Writer()
    by_neuron: dict[int, list[StimulusRule]] = {}
    for rule in rules:
        by_neuron.setdefault(rule.neuron, []).append(rule)
    sums = []
    for i, own in sorted(by_neuron.items()):
        term = " + ".join(writer.rule(rule) for rule in own)  # in rule order
        label = f"{i} {labels[i]}" if labels else str(i)
        said = "; ".join(_said(rule) for rule in own)
        sums.append(f"        {term},  # {_one_line(f'{label}: {said}')}")
    lines = [
        "def stimuli(inputs, out):",
        *writer.lines(),
        "    # one write of all of s_beh: each neuron's sum at its place, 0.0 between (layout)",
        "    pack_into(",
        "        out,",
        "        0,",
        *sums,
        "    )",
    ]
    return "\n".join(lines) + "\n", layout(sorted(by_neuron), n), writer.constants


def _one_line(text: str) -> str:
    """``text`` for a comment: labels and rule texts are the network file's words, and a line
    break in them would end the comment and make the rest code; every run of whitespace
    (line breaks of any kind included) becomes one space."""
    return " ".join(text.split())


def _said(rule: StimulusRule) -> str:
    return ("when " if rule.require_all else "when_any ") + ", ".join(rule.text)


Stimuli = Callable[[Inputs, Any], None]  # (inputs, a writable buffer of n doubles)


def build(
    rules: list[StimulusRule], n: int, labels: list[str] | None = None, name: str = "network"
) -> tuple[str, Stimuli]:
    """The source and the function of ``rules`` (its tracebacks show the source)."""
    source, fmt, constants = generate(rules, n, labels)
    filename = f"<stimuli of {name}>"
    namespace: dict = {**constants, "pack_into": struct.Struct(fmt).pack_into}
    exec(compile(source, filename, "exec"), namespace)  # our own source, of checked atoms
    # kept in linecache (with no mtime, so checkcache keeps it): tracebacks show the rule's line
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    return source, namespace["stimuli"]


class StimulusMap:
    """All rules of a network as one function; ``apply`` writes s_beh for the current inputs."""

    def __init__(
        self,
        rules: list[StimulusRule],
        n: int,
        labels: list[str] | None = None,
        name: str = "network",
    ):
        self.rules = rules
        self.n = n
        self.source, self.function = build(rules, n, labels, name)

    def apply(self, inputs: Inputs, out: np.ndarray) -> np.ndarray:
        """s_beh into ``out``, a C-contiguous float64 array of n values (all of it written)."""
        self.function(inputs, out)
        return out
