"""A process's runs share the organization's checked settings while the network file's contents
stay the same, and check a changed file afresh."""

from __future__ import annotations

import shutil

from nad.services.organization import DEFAULT_NETWORK
from nad.services.organization import node as org_node
from nad.tools.evaluation.inprocess import service_settings
from nad.tools.evaluation.runner import params_the_goal_takes

GOAL = ["--goal", "deliver", "--goal-param", "object=green", "--goal-param", "ground=lightblue"]


def test_settings_are_kept_by_network_contents(tmp_path):
    network = tmp_path / "net.toml"
    shutil.copy(DEFAULT_NETWORK, network)
    argv = ["--network", str(network), *GOAL]
    first = service_settings("organization", org_node, argv)
    assert service_settings("organization", org_node, argv) is first
    assert service_settings("organization", org_node, [*argv, "--seed", "3"]) is not first
    network.write_text(network.read_text() + "\n# changed\n")
    again = service_settings("organization", org_node, argv)
    assert again is not first and again.network.sha256 != first.network.sha256
    # another file with the same contents is its own network (its path is part of it)
    other = tmp_path / "other.toml"
    shutil.copy(network, other)
    moved = service_settings("organization", org_node, ["--network", str(other), *GOAL])
    assert moved is not again and moved.network.path == str(other)


def test_goal_parameters_follow_a_changed_network_file(tmp_path):
    network = tmp_path / "net.toml"
    shutil.copy(DEFAULT_NETWORK, network)
    own = {"object": "green", "ground": "lightblue"}
    assert params_the_goal_takes(own, "determine_target", network) == {"object": "green"}
    text = network.read_text()
    assert 'params = ["object"]' in text
    network.write_text(text.replace('params = ["object"]', 'params = ["object", "ground"]', 1))
    assert params_the_goal_takes(own, "determine_target", network) == own


def test_runs_with_other_goal_parameters_share_the_compiled_network(tmp_path):
    network = tmp_path / "net.toml"
    shutil.copy(DEFAULT_NETWORK, network)
    first = service_settings("organization", org_node, ["--network", str(network), *GOAL])
    other_goal = [
        "--goal",
        "deliver",
        "--goal-param",
        "object=red",
        "--goal-param",
        "ground=lightyellow",
    ]
    second = service_settings("organization", org_node, ["--network", str(network), *other_goal])
    assert second is not first and second.goal != first.goal
    assert second.network is first.network  # the same file contents: compiled once
    network.write_text(network.read_text() + "\n# changed\n")
    third = service_settings("organization", org_node, ["--network", str(network), *GOAL])
    assert third.network is not first.network
    assert third.network.sha256 != first.network.sha256


def test_a_kept_parser_gives_each_command_line_its_own_values():
    from nad.services.sim.settings import SimSettings
    from nad.services.vision import node as vision_node
    from nad.tools.evaluation.inprocess import _service_args

    debug = _service_args("nad-vision", vision_node.add_arguments, ["--debug-every", "3"])
    plain = _service_args("nad-vision", vision_node.add_arguments, [])
    assert (debug.debug_every, plain.debug_every) == (3, 10)
    a = SimSettings.from_argv(["--scenario", "task1a", "--tick", "0.05"])
    b = SimSettings.from_argv(["--scenario", "task1b", "--tick", "0.045"])
    assert (a.scenario, a.tick, b.scenario, b.tick) == ("task1a", 0.05, "task1b", 0.045)
