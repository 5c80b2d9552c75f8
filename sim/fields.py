"""Scenario field types and errors that name the file, the table and the field."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Any, TypeVar

import msgspec

from nad.services.runtime.config_file import ProblemError, decode

T = TypeVar("T")
NonEmpty = Annotated[str, msgspec.Meta(min_length=1)]


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file, the field and what is allowed."""


def span(lo: float, hi: float, lo_open: bool = False) -> msgspec.Meta:
    """The bounds of a number in [lo, hi], or (lo, hi] with ``lo_open``:
    ``Annotated[float, span(0.0, 1.0)]`` (a call, not a type, so the annotation names the float)."""
    return msgspec.Meta(gt=lo, le=hi) if lo_open else msgspec.Meta(ge=lo, le=hi)


def fail(source: str, where: str, key: str | None, problem: str) -> ScenarioError:
    field = f"[{where}]" + (f" field '{key}'" if key else "")
    return ScenarioError(f"{source}: {field}: {problem}")


def _table(path: tuple[str | int, ...]) -> str:
    """A table's name as errors write it: 'top level', 'robot', 'bricks #2'."""
    if not path:
        return "top level"
    if len(path) > 1 and isinstance(path[1], int):
        return f"{path[0]} #{path[1] + 1}"
    return ".".join(str(p) for p in path)


def decode_scenario(data: Any, type_: type[T], source: str) -> T:
    """``data`` as ``type_``; a refused field raises a ScenarioError naming table and field."""
    try:
        return decode(data, type_)
    except ProblemError as err:
        p = err.problem
    if p.table:  # a whole table refused: name the table itself
        raise fail(source, _table(p.path), None, f"must be {p.allowed}, got {p.value!r}") from None
    where, key = _table(p.path[:-1]), str(p.path[-1])
    if p.kind == "unknown":
        raise fail(source, where, key, f"unknown field; allowed: {p.allowed}") from None
    if p.kind == "missing":
        raise fail(source, where, key, "missing (required)") from None
    raise fail(source, where, key, f"must be {p.allowed}, got {p.value!r}") from None


def inside(
    source: str, where: str, x: float, y: float, width: float, depth: float, margin: float
) -> None:
    """Fail unless (x, y) lies inside a width x depth arena, at least margin from its walls."""
    for key, value, side in (("x", x, width), ("y", y, depth)):
        if not (margin <= value <= side - margin):
            allowed = f"[{margin:.3f}, {side - margin:.3f}]"
            raise fail(source, where, key, f"must lie in {allowed} (inside the arena), got {value}")


def read_toml_file(
    path: Path, error: type[Exception], what: str, shipped: tuple[str, list[str]]
) -> dict[str, Any]:
    """The parsed TOML file of a scenario or profile (``what``); ``error`` names the file and the
    cause, and for a file it cannot read the shipped ones (``shipped``: their kind and names)."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        kind, names = shipped
        raise error(
            f"{path}: cannot read {what} ({exc.strerror}); shipped {kind}: {', '.join(names)}"
        ) from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
