"""Network files decoded by msgspec: types, required and unknown fields fail with a NetworkError
that names the file, the neuron (where there is one), the field, its value and what is allowed."""

from __future__ import annotations

import copy

import pytest

from nad.services.organization.network import NetworkError, compile_network
from tests.helpers.networks import neuron
from tests.helpers.networks import small_network as base


def change(fn):
    data = copy.deepcopy(base())
    fn(data)
    return data


CASES = [
    (
        lambda d: d["parameters"].update(tau="x"),
        "wrong-type",
        None,
        "tau",
        "parameters.tau is 'x'; allowed: a number",
    ),
    (
        lambda d: d["parameters"].update(seed=1.5),
        "wrong-type",
        None,
        "seed",
        "parameters.seed is 1.5; allowed: an integer",
    ),
    (
        lambda d: d["parameters"].update(tau=2.0, gain=1),
        "unknown-field",
        None,
        "gain",
        "unknown field 'gain' in [parameters]; allowed: tau, dt, h, c_mot, beta, noise, seed",
    ),
    (
        lambda d: neuron(d, "raise")["and"].update(default="x"),
        "wrong-type",
        "raise",
        "and",
        "neuron.and is {'default': 'x'}; allowed: a table, each value a number",
    ),
    (
        lambda d: neuron(d, "armUp").pop("label"),
        "wrong-type",
        "#1",
        "label",
        "neuron.label is missing; allowed: a non-empty string",
    ),
    (
        lambda d: neuron(d, "armUp").update(number=True),
        "wrong-type",
        "armUp",
        "number",
        "neuron.number is True; allowed: an integer",
    ),
    (
        lambda d: d["stimulus"][0].update(when=[]),
        "wrong-type",
        "default",
        "when",
        "stimulus.when is []; allowed: a string or a list (at least 1), each a string",
    ),
    (
        lambda d: d["goal"]["raise"].update(after=1),
        "unknown-field",
        None,
        "after",
        "unknown field 'after' in [goal.raise]; allowed: intention, params, description",
    ),
    (
        lambda d: d["goal"].update(bad=3),
        "wrong-type",
        None,
        "bad",
        "goal.bad is 3; allowed: a table with fields intention, params, description",
    ),
    (
        lambda d: d.update(binding=[{"neuron": "raise", "set": "target_color", "value": ""}]),
        "wrong-type",
        "raise",
        "value",
        "binding.value is ''; allowed: a non-empty string",
    ),
    (
        lambda d: d.update(goal_stimulus={"duration": 1.5}),
        "wrong-type",
        None,
        "duration",
        "goal_stimulus.duration is 1.5; allowed: an integer",
    ),
    (
        lambda d: d.update(network={"name": 3}),
        "wrong-type",
        None,
        "name",
        "network.name is 3; allowed: a string",
    ),
    (
        lambda d: d["neuron"].append(3),
        "wrong-type",
        "#5",
        None,
        "neuron is 3; allowed: a table with fields number, label, category, self, and, or, inhibited_by, goal_source, "
        "patience, description",
    ),
]


@pytest.mark.parametrize("fn, rule, who, field, detail", CASES, ids=[c[4][:30] for c in CASES])
def test_a_refused_field_names_file_neuron_field_value_and_allowed(fn, rule, who, field, detail):
    with pytest.raises(NetworkError) as info:
        compile_network(change(fn), path="n.toml")
    err = info.value
    assert (err.rule, err.neuron, err.field) == (rule, who, field)
    assert str(err).startswith("n.toml") and str(err).endswith(detail), str(err)


def test_numbers_given_as_integers_compile_as_floats():
    net = compile_network(change(lambda d: d["parameters"].update(tau=2, beta=100)), path="n.toml")
    assert net.params.tau == 2.0 and isinstance(net.params.tau, float) and net.params.beta == 100.0
