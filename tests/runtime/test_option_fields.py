"""A settings dataclass's fields as command-line options (services/runtime/option_fields.py)."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from nad.services.runtime.option_fields import add_field_options, option, settings_from_args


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
