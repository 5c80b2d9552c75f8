"""A settings dataclass's fields as command-line options (services/runtime/option_fields.py)."""

from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import pytest

from nad.services.recorder.settings import RecorderSettings
from nad.services.runtime.option_fields import (
    Count,
    Positive,
    add_field_options,
    bound,
    check_bounds,
    flag,
    option,
    option_fields,
    seconds,
    settings_from_args,
)
from nad.services.sim.settings import SimSettings


@dataclass(frozen=True)
class Toy:
    out: str = field(metadata=option("file to write", short="-o", required=True))
    fast: bool = field(default=False, metadata=option("go fast", exclusive="speed"))
    rate: float = field(default=2.5, metadata=option("rate", exclusive="speed"))
    names: tuple[str, ...] = field(default=("a",), metadata=option("names", action="append"))
    limit: int | None = field(default=None, metadata=option("at most N"))
    path: Path | None = field(default=None, metadata=option("where"))
    label: str = field(default="x", metadata=option("a label"))
    kept: int = 7  # not an option


def _parser(**kw) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="toy")
    add_field_options(parser, Toy, **kw)
    return parser


def test_the_defaults_are_the_fields_and_the_settings_are_made_from_the_options():
    args = _parser().parse_args(["-o", "x"])
    assert (args.out, args.fast, args.rate) == ("x", False, 2.5)
    toy = settings_from_args(Toy, _parser().parse_args(["--out", "y", "--rate", "4"]), names=("b",))
    assert toy == Toy(out="y", fast=False, rate=4.0, names=("b",), kept=7)


def test_exclusive_options_exclude_each_other_and_a_required_one_is_required(capsys):
    with pytest.raises(SystemExit):
        _parser().parse_args(["-o", "x", "--fast", "--rate", "3"])
    assert "not allowed with argument" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        _parser().parse_args([])
    assert "-o/--out" in capsys.readouterr().err


def test_a_subset_in_its_own_order_with_a_command_s_own_help():
    text = _parser(names=("rate", "out"), help={"rate": "ticks per second"}).format_help()
    assert text.index("--rate") < text.index("--out") and "ticks per second" in text
    assert "--fast" not in text and "--kept" not in text


def test_the_annotation_gives_the_type_the_value_is_parsed_as():
    args = _parser().parse_args(["-o", "x", "--rate", "4", "--limit", "3", "--path", "p/q"])
    assert (args.rate, args.limit, args.path, args.label) == (4.0, 3, Path("p/q"), "x")
    with pytest.raises(SystemExit):
        _parser().parse_args(["-o", "x", "--limit", "many"])


@dataclass(frozen=True)
class Bounded:
    rate: Positive = field(default=1.0, metadata=option("rate"))
    count: Count = field(default=1, metadata=option("count"))
    limit: Positive | None = field(default=None, metadata=option("limit"))
    timeout: Positive = seconds(2.0, "give up after S s")

    def __post_init__(self) -> None:
        check_bounds(self)


def test_a_bound_in_the_annotation_refuses_a_value_outside_it_by_the_option_s_name():
    assert Bounded(rate=0.5, count=1).limit is None  # None: an optional value not given
    for wrong, message in (
        ({"rate": 0.0}, "--rate must be > 0, got 0.0"),
        ({"rate": math.nan}, "--rate must be > 0, got nan"),
        ({"count": 0}, "--count must be >= 1, got 0"),
        ({"limit": -1.0}, "--limit must be > 0, got -1.0"),
        ({"timeout": -0.5}, "--timeout must be > 0 s, got -0.5 s"),  # seconds name their unit
    ):
        with pytest.raises(ValueError, match=re.escape(message)):
            Bounded(**wrong)
    args = argparse.Namespace(rate=2.0, count=3, limit=None, timeout=2.0)
    assert settings_from_args(Bounded, args) == Bounded(rate=2.0, count=3)


# every settings class whose options declare bounds, with the fields it needs besides
BOUNDED_SETTINGS = [
    (SimSettings, {"scenario": "task1a"}),
    (RecorderSettings, {"out": Path("run.mcap")}),
]


@pytest.mark.parametrize(("settings", "needed"), BOUNDED_SETTINGS, ids=lambda s: str(s)[:20])
def test_every_bound_a_service_declares_is_held(settings, needed):
    valid = settings(**needed)
    declared = [(f, b) for f in option_fields(settings) if (b := bound(settings, f.name))]
    assert len(declared) >= 3, "the service's bounds are declared in its fields' annotations"
    for f, b in declared:
        outside = b.limit if b.relation == ">" else b.limit - 1
        with pytest.raises(ValueError, match=f"^{flag(f)} must be {b.relation}"):
            replace(valid, **{f.name: outside})
        replace(valid, **{f.name: b.limit + 1})  # inside
