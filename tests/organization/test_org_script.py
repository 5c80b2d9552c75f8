"""Goal scripts: parsed with errors naming the field, fired at the step their trigger says."""

from __future__ import annotations

import numpy as np
import pytest

from nad.services.organization.core import OrganizationCore
from nad.services.organization.network import load_network
from nad.services.organization.node import DEFAULT_NETWORK
from nad.services.organization.script import ScriptError, ScriptRunner, load_script, parse_script


@pytest.fixture(scope="module")
def net():
    return load_network(DEFAULT_NETWORK)


def _entries(net, *goals: dict):
    return parse_script({"goal": list(goals)}, net, "s.toml")


def _runner(net, *goals: dict) -> ScriptRunner:
    return ScriptRunner(_entries(net, *goals))


GRASP_BLUE = {"set": "grasp", "params": {"object": "blue"}}


@pytest.mark.parametrize(
    ("entry", "says"),
    [
        ({"set": "delivr"}, "goal[1].set: unknown goal 'delivr'"),
        (
            {"set": "deliver", "params": {"object": "green"}},
            "goal[1].set: goal 'deliver' needs parameter 'ground'",
        ),
        ({"set": "push", "params": {"object": 3}}, "goal[1].params: a table"),
        (
            {"on": "closeGriper", "cancel": True},
            "goal[1].on: no neuron 'closeGriper'; did you mean closeGripper",
        ),
        ({"off": 999, "cancel": True}, "goal[1].off: no neuron 999"),
        ({"at_step": -1, "cancel": True}, "goal[1].at_step: a step number >= 0"),
        ({"at_time": "soon", "cancel": True}, "goal[1].at_time: a time in seconds"),
        (
            {"at_step": 1, "at_time": 2.0, "cancel": True},
            "goal[1]: give one trigger, not at_step and at_time",
        ),
        ({"cancel": True, "set": "push"}, "goal[1]: give either set"),
        ({"cancel": False}, "goal[1]: give either set"),
        ({"cancel": True, "when": 3}, "goal[1]: unknown field 'when'"),
    ],
)
def test_a_bad_entry_is_refused_naming_its_field(net, entry, says):
    with pytest.raises(ScriptError) as err:
        _entries(net, entry)
    assert says in str(err.value) and str(err.value).startswith("s.toml: ")


def test_a_file_that_is_not_a_script_is_refused(net, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[goal\n")
    with pytest.raises(ScriptError, match="not valid TOML"):
        load_script(bad, net)
    bad.write_text("[task]\ngoal = 'push'\n")
    with pytest.raises(ScriptError, match="unknown table or key 'task'"):
        load_script(bad, net)
    with pytest.raises(ScriptError, match="cannot read it"):
        load_script(tmp_path / "missing.toml", net)


def test_entries_fire_in_order_at_their_step_time_and_neuron_edge(net):
    close = net.index["closeGripper"]
    runner = _runner(
        net,
        GRASP_BLUE,
        {
            "on": "closeGripper",
            "set": "push",
            "params": {"object": "blue", "ground": "lightyellow"},
        },
        {"at_time": 1.0, "cancel": True},
    )
    u = -np.ones(net.n)
    assert runner.due(0, 0.0).goal == "grasp"
    for step in range(1, 5):
        runner.observe(u)
        assert runner.due(step, step * 0.045) is None
    u[close] = 1.0
    runner.observe(u)  # on after step 5: fires before step 6
    assert runner.due(6, 0.27).goal == "push"
    assert runner.due(7, 0.315) is None  # the cancel waits for its time
    assert runner.due(22, 0.99) is None
    assert runner.due(23, 1.035).action == "cancel"
    assert runner.done and [s for s, _ in runner.fired] == [0, 6, 23]


def test_a_neuron_already_on_when_armed_must_go_off_and_on_again(net):
    close = net.index["closeGripper"]
    runner = _runner(
        net,
        GRASP_BLUE,
        {"at_step": 1, "set": "grasp", "params": {"object": "red"}},
        {"on": close, "cancel": True},
    )
    on, off = -np.ones(net.n), -np.ones(net.n)
    on[close] = 1.0
    assert runner.due(0, 0.0) is not None
    runner.observe(on)
    assert runner.due(1, 0.045) is not None  # armed while closeGripper is on
    runner.observe(on)
    assert runner.due(2, 0.09) is None
    runner.observe(off)
    runner.observe(on)
    assert runner.due(4, 0.18).action == "cancel"


def test_two_entries_due_at_once_take_one_step_each_and_both_show_in_the_history(net):
    core = OrganizationCore(net)
    runner = _runner(net, GRASP_BLUE, {"cancel": True})
    states = []
    for _ in range(3):
        req = runner.due(core.step_count, 0.0)
        if req is not None:
            assert core.request(req).accepted
        result = core.step()
        runner.observe(result.u)
        states += [(e.goal, e.state, e.step) for e in result.events]
    assert states == [("grasp", "active", 0), ("grasp", "cancelled", 1)]


def test_a_cancel_with_no_goal_is_reported_too(net):
    core = OrganizationCore(net)
    core.request(parse_script({"goal": [{"cancel": True}]}, net)[0].request)
    assert [(e.goal, e.state, e.reason) for e in core.step().events] == [
        ("", "cancelled", "no goal was set")
    ]
