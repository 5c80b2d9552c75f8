"""A settings dataclass's fields as command-line options: each option's default is its field's
default, so the two cannot disagree, and the settings are made from the parsed options.

A field that is an option says so with ``field(default=..., metadata=option("help", ...))``
(one of seconds, ``seconds(default, "help")``);
``add_field_options`` adds ``--field-name`` for each (a bool defaulting to False is a switch; a
field annotated ``int``, ``float`` or ``Path``, or that or None, parses its value as that type, so
the annotation is not written again as ``type=``), ``settings_from_args`` builds the dataclass
from the parsed namespace. A bound is part of the field's annotation (``rate: Positive``,
``Annotated[int, at_least(1)]``): ``check_bounds(settings)``, which the settings'
``__post_init__`` calls, refuses a value outside it with the option's name."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple, TypeVar

T = TypeVar("T")
_KEY = "option"
_PARSED = (int, float, Path)  # annotations whose type parses the option's text


class Bound(NamedTuple):
    """What an option's value must be: ``relation`` ('>' or '>=') ``limit``."""

    relation: Literal[">", ">="]
    limit: float

    def holds(self, value: float) -> bool:
        return value > self.limit if self.relation == ">" else value >= self.limit


def above(limit: float) -> Bound:
    """The option's value must be > ``limit``."""
    return Bound(">", limit)


def at_least(limit: float) -> Bound:
    """The option's value must be >= ``limit``."""
    return Bound(">=", limit)


Positive = Annotated[float, above(0)]
NonNegative = Annotated[float, at_least(0)]
Count = Annotated[int, at_least(1)]  # one or more


def option(
    help: str | None = None,
    *,
    exclusive: str | None = None,
    short: str | None = None,
    unit: str | None = None,
    **argparse_options: Any,
) -> dict:
    """The metadata of a field that is an option: its help, its ``argparse`` options (type,
    metavar, choices, required, action ...; a ``default`` here is the command line's, where it
    differs from the field's), with ``exclusive`` the name of the group of options that exclude
    each other, with ``short`` its one-letter flag as well (``-o``), with ``unit`` the unit a
    bound's error names beside the numbers (``s``). ``type`` is needed only
    where the annotation does not give it (a parser of its own, or a type not in int, float,
    Path)."""
    spec = {"help": help, "exclusive": exclusive, "short": short, "unit": unit}
    return {_KEY: {**spec, **argparse_options}}


def seconds(default: float | None, help: str | None = None, **argparse_options: Any) -> Any:
    """A field that is an option of ``S`` seconds, ``default`` when not given (the dataclass
    field itself: ``timeout: float = seconds(5.0, "give up after S s")``)."""
    return dataclasses.field(
        default=default, metadata=option(help, metavar="S", unit="s", **argparse_options)
    )


def option_fields(settings: type) -> list[dataclasses.Field]:
    """The fields of ``settings`` that are options, in their order."""
    return [f for f in dataclasses.fields(settings) if _KEY in f.metadata]


def flag(f: dataclasses.Field) -> str:
    """The long option of field ``f`` (``queue_size`` -> ``--queue-size``)."""
    return "--" + f.name.replace("_", "-")


def bound(settings: type, name: str) -> Bound | None:
    """The bound the annotation of field ``name`` of ``settings`` carries (``X`` or ``X | None``)."""
    return _bounds(settings).get(name)


@functools.cache
def _bounds(settings: type) -> dict[str, Bound]:
    """Each field of ``settings`` whose annotation carries a bound -> that bound (the hints are
    resolved once per class: every settings instance checks its bounds when it is built)."""
    out = {}
    for name, hint in typing.get_type_hints(settings, include_extras=True).items():
        for part in (hint, *typing.get_args(hint)):
            found = [m for m in getattr(part, "__metadata__", ()) if isinstance(m, Bound)]
            if found:
                out[name] = found[0]
                break
    return out


def check_bounds(settings: Any) -> None:
    """Raise ValueError naming the first option of the dataclass instance ``settings`` whose
    value lies outside the bound its annotation declares (None, a value not given, is not)."""
    for f in option_fields(type(settings)):
        value, limit = getattr(settings, f.name), bound(type(settings), f.name)
        if value is not None and limit is not None and not limit.holds(value):
            unit = f" {f.metadata[_KEY]['unit']}" if f.metadata[_KEY]["unit"] else ""
            raise ValueError(
                f"{flag(f)} must be {limit.relation} {limit.limit:g}{unit}, got {value}{unit}"
            )


def _annotated_type(annotation: Any) -> type | None:
    """int, float or Path from ``X`` or ``X | None``; None for any other annotation."""
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        named = [a for a in typing.get_args(annotation) if a is not type(None)]
        annotation = named[0] if len(named) == 1 else None
    return annotation if annotation in _PARSED else None


def add_field_options(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    settings: type,
    names: Iterable[str] | None = None,
    help: Mapping[str, str] | None = None,
) -> None:
    """``--name`` for each option field of ``settings`` (or only ``names``, in that order); a
    command of its own may word the help of some differently (``help``: field -> text)."""
    by_name = {f.name: f for f in option_fields(settings)}
    hints = typing.get_type_hints(settings)
    groups: dict[str, Any] = {}
    for name in by_name if names is None else names:
        f = by_name[name]
        spec = dict(f.metadata[_KEY])
        exclusive, short = spec.pop("exclusive"), spec.pop("short")
        del spec["unit"]
        if help and name in help:
            spec["help"] = help[name]
        target = parser
        if exclusive is not None:
            if exclusive not in groups:
                groups[exclusive] = parser.add_mutually_exclusive_group()
            target = groups[exclusive]
        if f.default is False and "action" not in spec:
            spec["action"] = "store_true"
        elif f.default is not dataclasses.MISSING:
            spec.setdefault("default", f.default)
        if "action" not in spec and "type" not in spec and _annotated_type(hints[name]):
            spec["type"] = _annotated_type(hints[name])
        flags = ([short] if short else []) + [flag(f)]
        target.add_argument(*flags, **spec)


def settings_from_args(settings: type[T], args: argparse.Namespace, **given: Any) -> T:
    """``settings`` from the parsed options (and the fields in ``given``, which are not options
    or are given otherwise)."""
    values = {f.name: getattr(args, f.name) for f in option_fields(settings)}
    return settings(**{**values, **given})
