"""Typed access to one TOML table, with errors that name the file, the table and the field."""

from __future__ import annotations

import math
from typing import Any


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file, the field and what is allowed."""


REQUIRED = object()


class Table:
    """One TOML table being read: typed field access plus a check for unknown fields."""

    def __init__(self, data: Any, where: str, source: str, allowed: tuple[str, ...]):
        self.where, self.source, self.allowed = where, source, allowed
        if not isinstance(data, dict):
            self.fail(None, f"must be a table, got {type(data).__name__}")
        unknown = [k for k in data if k not in allowed]
        if unknown:
            self.fail(unknown[0], f"unknown field; allowed: {', '.join(allowed)}")
        self.data = data

    def fail(self, key: str | None, problem: str):
        field = f"[{self.where}]" + (f" field '{key}'" if key else "")
        raise ScenarioError(f"{self.source}: {field}: {problem}")

    def _get(self, key: str, default: Any) -> Any:
        if key in self.data:
            return self.data[key]
        if default is REQUIRED:
            self.fail(key, "missing (required)")
        return default

    def number(self, key: str, default: Any = REQUIRED, lo: float = -math.inf,
               hi: float = math.inf, lo_open: bool = False) -> float:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            self.fail(key, f"must be a finite number, got {value!r}")
        bad_lo = value <= lo if lo_open else value < lo
        if bad_lo or value > hi:
            low = f"> {lo}" if lo_open else f">= {lo}"
            self.fail(key, f"must be {low} and <= {hi}, got {value!r}")
        return float(value)

    def integer(self, key: str, default: Any = REQUIRED, lo: int = -(2**63), hi: int = 2**63) -> int:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            self.fail(key, f"must be an integer in [{lo}, {hi}], got {value!r}")
        return value

    def text(self, key: str, default: Any = REQUIRED, choices: tuple[str, ...] | None = None) -> Any:
        value = self._get(key, default)
        if value is None and default is None:
            return None
        if not isinstance(value, str) or not value:
            self.fail(key, f"must be a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            self.fail(key, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def points(self, key: str) -> tuple[tuple[float, float], ...]:
        value = self._get(key, REQUIRED)
        ok = isinstance(value, list) and len(value) >= 3 and all(
            isinstance(p, list) and len(p) == 2
            and all(isinstance(c, int | float) and not isinstance(c, bool) for c in p)
            for p in value
        )
        if not ok:
            self.fail(key, "must be a list of at least 3 [x, y] points (m)")
        return tuple((float(p[0]), float(p[1])) for p in value)


def array(data: dict, key: str, source: str) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise ScenarioError(f"{source}: '{key}' must be an array of tables ([[{key}]])")
    return value


def inside(t: Table, key_x: str, key_y: str, x: float, y: float, width: float, depth: float,
           margin: float) -> None:
    """Fail unless (x, y) lies inside a width x depth arena, at least margin from its walls."""
    if not (margin <= x <= width - margin):
        t.fail(key_x, f"must lie in [{margin:.3f}, {width - margin:.3f}] (inside the arena), got {x}")
    if not (margin <= y <= depth - margin):
        t.fail(key_y, f"must lie in [{margin:.3f}, {depth - margin:.3f}] (inside the arena), got {y}")
