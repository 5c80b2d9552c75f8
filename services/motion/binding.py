"""The declarative binding of motor neuron labels to motion modes (data in ``bindings.toml``).

The core never branches on labels: it asks :func:`resolve` which modes the active labels switch
on, and each mode's dynamics reads the resulting :class:`ActiveModes`.
"""

from __future__ import annotations

import functools
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

SUBJECT_MODES = ("explore", "pursue", "approach", "avoid")
ARM_MODES = {"arm_up": 0.0, "arm_down": 1.0}  # mode -> arm attractor position
GRIPPER_MODES = ("open", "close")
MODES = SUBJECT_MODES + tuple(ARM_MODES) + GRIPPER_MODES
SUBJECTS = ("target", "ground")
_SUFFIX = re.compile(r"[_-]?\d+$")


class BindingError(ValueError):
    """A binding table entry is invalid; the message names the source, the label and what is allowed."""


@dataclass(frozen=True)
class Binding:
    """What one behavior drives in motion control: a mode (explore, approach, ...) and the subject
    it acts on, if any."""

    mode: str
    subject: str | None = None


@dataclass(frozen=True)
class ActiveModes:
    """Which dynamics run this tick, and toward what."""

    explore: frozenset[str] = frozenset()
    pursue: frozenset[str] = frozenset()
    approach: frozenset[str] = frozenset()
    avoid: frozenset[str] = frozenset()
    arm_attractors: tuple[float, ...] = ()
    gripper: frozenset[str] = field(default_factory=frozenset)

    @property
    def moves(self) -> bool:
        """Some locomotion dynamics is on (otherwise the wheels rest)."""
        return bool(self.explore or self.pursue or self.approach or self.avoid)

    def labels(self) -> list[str]:
        """Readable, sorted mode names for MotionState.modes, e.g. ``pursue:target``."""
        out = [f"{m}:{s}" for m in SUBJECT_MODES for s in sorted(getattr(self, m))]
        out += [f"arm:{'down' if a else 'up'}" for a in sorted(set(self.arm_attractors))]
        out += [f"gripper:{g}" for g in sorted(self.gripper)]
        return out


def resolve(labels: Iterable[str], table: Mapping[str, Binding]) -> ActiveModes:
    """The modes switched on by the active motor neuron ``labels``; unknown labels do nothing."""
    subjects: dict[str, set[str]] = {m: set() for m in SUBJECT_MODES}
    arm: list[float] = []
    gripper: set[str] = set()
    for label in labels:
        binding = lookup(label, table)
        if binding is None:
            continue
        if binding.mode in subjects:
            subjects[binding.mode].add(binding.subject or "target")
        elif binding.mode in ARM_MODES:
            arm.append(ARM_MODES[binding.mode])
        else:
            gripper.add(binding.mode)
    return ActiveModes(
        **{m: frozenset(s) for m, s in subjects.items()},
        arm_attractors=tuple(sorted(arm)),
        gripper=frozenset(gripper),
    )


def lookup(label: str, table: Mapping[str, Binding]) -> Binding | None:
    """The binding of ``label``, or of its base label without a numeric suffix (``doArmUp2``)."""
    found = table.get(label)
    if found is None:
        base = _SUFFIX.sub("", label)
        found = table.get(base) if base != label else None
    return found


def parse_bindings(data: Any, source: str) -> dict[str, Binding]:
    """Validate a ``{label: {mode, subject}}`` table."""
    if not isinstance(data, dict):
        raise BindingError(
            f"{source}: field 'bindings' must be a table of label = {{mode, subject}}"
        )
    table: dict[str, Binding] = {}
    for label, entry in data.items():
        where = f"{source}: field 'bindings.{label}"
        if not isinstance(entry, dict) or set(entry) - {"mode", "subject"} or "mode" not in entry:
            raise BindingError(
                f"{where}' must be {{ mode = ..., subject = ... }} with only those keys"
            )
        mode, subject = entry["mode"], entry.get("subject")
        if mode not in MODES:
            raise BindingError(f"{where}.mode' is {mode!r}; allowed: {', '.join(MODES)}")
        if mode in SUBJECT_MODES and subject not in SUBJECTS:
            raise BindingError(
                f"{where}.subject' is {subject!r}; mode {mode!r} needs one of {', '.join(SUBJECTS)}"
            )
        if mode not in SUBJECT_MODES and subject is not None:
            raise BindingError(f"{where}.subject' is given but mode {mode!r} takes no subject")
        table[label] = Binding(mode, subject)
    return table


def default_bindings() -> dict[str, Binding]:
    """The table of ``bindings.toml``, a new dict each call. The file is read every time and
    parsed once per contents: every run of a process builds a MotionConfig, and parsing the
    TOML was most of motion's set-up (the Bindings are frozen, so the dicts may share them)."""
    text = resources.files("nad.services.motion").joinpath("bindings.toml").read_text("utf-8")
    return dict(_parsed_bindings(text))


@functools.lru_cache(maxsize=4)
def _parsed_bindings(text: str) -> dict[str, Binding]:
    """``text``'s table, kept: never handed out, only copied (default_bindings)."""
    return parse_bindings(tomllib.loads(text)["bindings"], "services/motion/bindings.toml")
