"""Which of a scenario's own goal parameters a goal takes (nad run and nad eval pass only those)."""

from __future__ import annotations

from nad.tools.evaluation.runner import params_the_goal_takes

OWN = {"object": "green", "ground": "lightblue"}  # a scenario made for deliver


def test_a_goal_gets_only_the_parameters_it_takes():
    assert params_the_goal_takes(OWN, "deliver") == OWN
    assert params_the_goal_takes(OWN, "grasp") == {"object": "green"}


def test_a_goal_without_parameters_gets_none():
    assert params_the_goal_takes(OWN, "raise_arm") == {}
    assert params_the_goal_takes(OWN, "lower_arm") == {}


def test_an_unknown_goal_or_unreadable_network_keeps_them_all(tmp_path):
    assert params_the_goal_takes(OWN, "no_such_goal") == OWN  # the organization names it
    broken = tmp_path / "broken.toml"
    broken.write_text("[goal\n")
    assert params_the_goal_takes(OWN, "grasp", broken) == OWN
    assert params_the_goal_takes(OWN, "grasp", tmp_path / "missing.toml") == OWN
