"""NAME=VALUE pairs: one parser and one error text for every command line that takes them."""

from __future__ import annotations

import argparse

import pytest

from nad.services.runtime.pairs import parse_pairs
from nad.tools.commands.goal_cli import goal_params


def test_pairs_split_at_the_first_equals_and_are_stripped():
    assert parse_pairs([" object = green ", "url=a=b", "object=red", "note="], "--x") == {
        "object": "red",
        "url": "a=b",
        "note": "",
    }
    assert parse_pairs(None, "--x") == {}


@pytest.mark.parametrize("item", ["green", "=green", " =x"])
def test_an_item_without_a_name_or_an_equals_is_refused_with_the_option(item):
    with pytest.raises(ValueError) as err:
        parse_pairs(["a=1", item], "--goal-param")
    assert (
        str(err.value)
        == f"--goal-param {item!r}: expected NAME=VALUE (a name, then '=', then the value)"
    )


def test_nad_goal_parses_with_it():
    args = argparse.Namespace(object="green", ground=None, param=["ground = lightblue"])
    assert goal_params(args) == {"object": "green", "ground": "lightblue"}
    with pytest.raises(ValueError, match=r"^--param 'x': expected NAME=VALUE"):
        goal_params(argparse.Namespace(object=None, ground=None, param=["x"]))


def test_the_organization_and_the_recorder_refuse_with_the_same_text():
    from nad.services.organization import node as org_node
    from nad.services.recorder.settings import RecorderSettings, add_arguments

    def _recorder_args(argv: list[str]) -> argparse.Namespace:
        parser = argparse.ArgumentParser()
        add_arguments(parser)
        return parser.parse_args(argv)

    from nad.tools.evaluation.inprocess import service_settings

    with pytest.raises(
        ValueError,
        match=r"^--goal-param 'x': expected NAME=VALUE \(a name, then '=', then the value\)$",
    ):
        service_settings("organization", org_node, ["--goal", "deliver", "--goal-param", "x"])
    with pytest.raises(
        ValueError, match=r"^--meta 'x': expected NAME=VALUE \(a name, then '=', then the value\)$"
    ):
        RecorderSettings.from_args(
            _recorder_args(["-o", "unused.mcap", "--meta", "scenario=task1a", "--meta", "x"])
        )
