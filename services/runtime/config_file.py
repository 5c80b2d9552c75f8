"""Reading a service's TOML configuration file, with errors that name the file, and decoding its
tables with msgspec into structs, with each refused field told as a :class:`Problem` (path, value,
what is allowed) that a service turns into its own named error."""

from __future__ import annotations

import re
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

import msgspec

T = TypeVar("T")


def read_toml(path: str | Path, error: type[Exception] = ValueError) -> dict[str, Any]:
    """The parsed file; an unreadable or invalid file raises ``error`` naming it and the cause."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise error(f"{path}: cannot read ({err.strerror or err})") from None
    except tomllib.TOMLDecodeError as err:
        raise error(f"{path}: not valid TOML ({err})") from None


# Bounds this large mean "any finite number": a float field constrained to them rejects the nan
# and inf that TOML allows, and its description leaves them out.
FLOAT_MAX = sys.float_info.max
Finite = Annotated[float, msgspec.Meta(ge=-FLOAT_MAX, le=FLOAT_MAX)]
Positive = Annotated[float, msgspec.Meta(gt=0, le=FLOAT_MAX)]


def one_of(values: tuple[str, ...]) -> Any:
    """A Literal of ``values`` whose errors list them in this order (msgspec sorts them)."""
    return Annotated[Literal[values], msgspec.Meta(description="one of " + ", ".join(values))]


# msgspec's messages read "Expected `int` <= 1023 - at `$.motion.ir_floor[2]`"; this takes them apart.
_AT = re.compile(r"^(?P<reason>.*?)(?: - at `\$(?P<path>.*)`)?$", re.S)
_STEP = re.compile(r"\.([^.\[]+)|\[(\d+|\.\.\.)\]")


@dataclass(frozen=True)
class Problem:
    """One field msgspec refused: where (keys and list indices from the decoded table), its
    value (``None`` when missing), and what the field allows."""

    path: tuple[str | int, ...]
    value: Any
    kind: str  # "unknown", "missing" or "invalid"
    allowed: str
    table: bool = False  # the refused value stands for a whole table

    @property
    def field(self) -> str:
        return ".".join(str(p) for p in self.path if isinstance(p, str))


class ProblemError(ValueError):
    """Raised by :func:`decode`; each configuration catches it and raises its own error class."""

    def __init__(self, problem: Problem):
        super().__init__(problem.kind)
        self.problem = problem


def decode(data: Any, type_: type[T]) -> T:
    """``data`` as ``type_``; a refused field raises :class:`ProblemError` with its :class:`Problem`."""
    try:
        return msgspec.convert(data, type_)
    except msgspec.ValidationError as err:
        raise ProblemError(problem(err, data, type_)) from None


def problem(err: msgspec.ValidationError, data: Any, type_: Any) -> Problem:
    match = _AT.match(str(err))
    assert match is not None
    reason = match["reason"]
    # msgspec writes a table's key as [...]: kept as -1, which no decoded table holds
    path: list[str | int] = [
        a or (int(b) if b.isdigit() else -1) for a, b in _STEP.findall(match["path"] or "")
    ]
    infos = [msgspec.inspect.type_info(type_)]
    for step in path:
        infos.append(_child(infos[-1], step))
    if not reason.startswith("Object "):
        # an item of a list or tuple refused: name the whole field (a table in an array stays)
        while path and not isinstance(path[-1], str) and not _is_table(infos[-1]):
            path.pop()
            infos.pop()
    info = infos[-1]
    field_name = re.search(r"field `(.+)`", reason)
    if reason.startswith("Object contains unknown field"):
        path.append(field_name[1] if field_name else "?")
        return Problem(
            tuple(path), _lookup(data, path), "unknown", _describe(info, fields_only=True)
        )
    if reason.startswith("Object missing required field"):
        path.append(field_name[1] if field_name else "?")
        return Problem(tuple(path), None, "missing", _describe(_child(info, path[-1])))
    return Problem(tuple(path), _lookup(data, path), "invalid", _describe(info), _is_table(info))


def _is_table(info: Any) -> bool:
    inner = info.type if isinstance(info, msgspec.inspect.Metadata) else info
    return isinstance(inner, msgspec.inspect.StructType)


def _lookup(data: Any, path: list[str | int]) -> Any:
    for step in path:
        try:
            data = data[step]
        except (KeyError, IndexError, TypeError):
            return None
    return data


def _child(info: Any, step: str | int) -> Any:
    inspect = msgspec.inspect
    if isinstance(info, inspect.Metadata):
        info = info.type
    if isinstance(info, inspect.StructType) and isinstance(step, str):
        return next((f.type for f in info.fields if f.encode_name == step), inspect.AnyType())
    if (
        isinstance(info, inspect.TupleType)
        and isinstance(step, int)
        and step < len(info.item_types)
    ):
        return info.item_types[step]
    if isinstance(info, inspect.ListType | inspect.VarTupleType | inspect.SetType):
        return info.item_type
    if isinstance(info, inspect.DictType):
        return info.value_type
    return inspect.AnyType()


def _bounds(info: Any) -> str:
    parts = [
        f"{op} {v}"
        for op, v in ((">", info.gt), (">=", info.ge), ("<", info.lt), ("<=", info.le))
        if v is not None and abs(v) < FLOAT_MAX
    ]
    return " and ".join(parts)


def _describe(info: Any, fields_only: bool = False) -> str:
    """What a msgspec type allows, in words (for the 'allowed:' part of an error)."""
    inspect = msgspec.inspect
    if isinstance(info, inspect.Metadata):
        return (info.extra_json_schema or {}).get("description") or _describe(
            info.type, fields_only
        )
    if isinstance(info, inspect.StructType):
        names = ", ".join(f.encode_name for f in info.fields)
        return names if fields_only else f"a table with fields {names}"
    if isinstance(info, inspect.FloatType):
        bounds = _bounds(info)
        finite = FLOAT_MAX in (info.le, info.lt) and not bounds
        return "a finite number" if finite else " ".join(filter(None, ("a number", bounds)))
    if isinstance(info, inspect.IntType):
        if info.ge is not None and info.le is not None:
            return f"an integer in {info.ge}..{info.le}"
        return " ".join(filter(None, ("an integer", _bounds(info))))
    if isinstance(info, inspect.LiteralType):
        return ", ".join(str(v) for v in info.values)
    if isinstance(info, inspect.StrType):
        return "a non-empty string" if info.min_length else "a string"
    if isinstance(info, inspect.BoolType):
        return "true or false"
    if isinstance(info, inspect.ListType | inspect.VarTupleType):
        least = f" (at least {info.min_length})" if info.min_length else ""
        item = (
            info.item_type.type if isinstance(info.item_type, inspect.Metadata) else info.item_type
        )
        if isinstance(item, inspect.StructType):
            return (
                f"an array of tables{least}, each with fields {_describe(item, fields_only=True)}"
            )
        return f"a list{least}, each {_describe(info.item_type)}"
    if isinstance(info, inspect.TupleType):
        return "[" + ", ".join(_describe(t) for t in info.item_types) + "]"
    if isinstance(info, inspect.DictType):
        return f"a table, each value {_describe(info.value_type)}"
    if isinstance(info, inspect.UnionType):
        # None stands for "left out" (TOML has no null), so it is no value to offer
        return " or ".join(_describe(t) for t in info.types if not isinstance(t, inspect.NoneType))
    return "any value"
