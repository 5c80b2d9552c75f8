"""Network files: the Khepera network of Table 1, and one bad file per validation rule."""

import copy

import pytest

from nad.services.organization.core import DEFAULT_NETWORK
from nad.services.organization.network import NetworkError, compile_network, load_network
from tests.helpers.networks import neuron
from tests.helpers.networks import small_network as base

TABLE1_SPOTS = {
    0: "default",
    1: "targetRemote",
    6: "armDown",
    12: "successReadyToWork",
    29: "successFreeArm",
    30: "and1",
    48: "and19",
    49: "or1",
    56: "or8",
    57: "determineAnyTarget",
    75: "doArmUp",
    84: "freeArm",
    85: "iDeterminedAnyTarget",
    87: "iDeterminedGreenTarget",
    92: "iDeterminedLightblueGround",
    104: "iDelivered",
    105: "iPushed",
}


def test_khepera_network_has_the_106_neurons_of_table_1():
    net = load_network(DEFAULT_NETWORK)
    assert net.n == 106
    for number, label in TABLE1_SPOTS.items():
        assert net.labels[number] == label
    cats = net.categories
    assert [
        cats.count(c) for c in ("perceptual", "motor", "success", "inter", "intention", "default")
    ] == [6, 28, 23, 27, 21, 1]
    # every intention neuron is a settable goal source
    intentions = set(net.of_category("intention"))
    assert {i for i in range(net.n) if net.M[i] > 0} == intentions
    reachable = {i for g in net.goals.values() if g.intention is not None for i in [g.intention]}
    reachable |= {i for values in net.parameter_values.values() for i in values.values()}
    assert reachable == intentions
    assert len(net.sha256) == 64


def mutate(fn):
    data = copy.deepcopy(base())
    fn(data)
    return data


BAD = [
    ("unknown-field", lambda d: neuron(d, "raise").update(colour="red"), "colour"),
    ("unknown-field", lambda d: d.update(extras={}), "extras"),
    ("unknown-field", lambda d: d["stimulus"][0].update(gain=1.0), "gain"),
    ("unknown-label", lambda d: neuron(d, "raise")["and"].update(nobody=0.2), "nobody"),
    ("duplicate-label", lambda d: neuron(d, "armUp").update(label="default"), "default"),
    ("duplicate-number", lambda d: neuron(d, "armUp").update(number=0), "0"),
    ("numbering", lambda d: neuron(d, "iRaised").update(number=9), "missing"),
    ("unknown-category", lambda d: neuron(d, "armUp").update(category="sensor"), "sensor"),
    ("excite-and-inhibit", lambda d: neuron(d, "raise")["and"].update(raised=0.2), "raised"),
    (
        "self-inhibition",
        lambda d: neuron(d, "raise")["inhibited_by"].update({"raise": 0.3}),
        "raise",
    ),
    ("negative-A", lambda d: neuron(d, "raise")["and"].update(default=-0.25), "default"),
    ("negative-H", lambda d: neuron(d, "raise").update({"or": {"armUp": -0.1}}), "armUp"),
    ("negative-gamma", lambda d: neuron(d, "raise")["inhibited_by"].update(raised=-0.5), "raised"),
    (
        "cycle",
        lambda d: neuron(d, "default").update({"or": {"raised": 0.1}}),
        "default -> raise -> raised -> default",
    ),
    (
        "source-feeds-downstream",
        lambda d: d["neuron"].append(
            {"number": 5, "label": "after", "category": "inter", "and": {"iRaised": 0.2}}
        ),
        "after",
    ),
    ("motor-without-success", lambda d: neuron(d, "raise").pop("inhibited_by"), "raise"),
    ("dt-over-tau", lambda d: d["parameters"].update(dt=1.5), "dt/tau"),
    ("wrong-type", lambda d: neuron(d, "raise").update(self="high"), "self"),
    ("stimulus-predicate", lambda d: d["stimulus"][1].update(when="gripper.height < 2"), "height"),
    ("stimulus-condition", lambda d: d["stimulus"][1].update(when_any=["always"]), "exactly one"),
    ("stimulus-amplitude", lambda d: d["stimulus"][1].update(otherwise=float("nan")), "finite"),
    (
        "unknown-label",
        lambda d: d["stimulus"].append({"neuron": "ghost", "when": "always", "amplitude": 0.1}),
        "ghost",
    ),
    ("not-a-source", lambda d: d["goal"]["raise"].update(intention="raised"), "raised"),
    ("unknown-parameter", lambda d: d["goal"]["raise"].update(params=["object"]), "object"),
    (
        "binding-not-motor",
        lambda d: d.update(binding=[{"neuron": "armUp", "set": "target_color", "value": "red"}]),
        "armUp",
    ),
    (
        "unknown-variable",
        lambda d: d.update(binding=[{"neuron": "raise", "set": "speed", "value": "1"}]),
        "speed",
    ),
]


def test_base_network_is_valid():
    net = compile_network(base(), path="base.toml")
    assert net.labels == ["default", "armUp", "raise", "raised", "iRaised"]
    assert net.A[2, 0] == 0.25 and net.A[2, 2] == 0.25 and net.gamma[2, 3] == 0.5
    assert net.M[4] == 0.75


@pytest.mark.parametrize(
    "rule, change, mentions", BAD, ids=[f"{r}-{i}" for i, (r, _, _) in enumerate(BAD)]
)
def test_bad_network_fails_with_its_named_rule(rule, change, mentions):
    with pytest.raises(NetworkError) as info:
        compile_network(mutate(change), path="bad.toml")
    err = info.value
    assert err.rule == rule
    assert str(err).startswith("bad.toml")
    assert mentions in str(err)


def test_unknown_field_error_names_file_neuron_and_field(tmp_path):
    text = DEFAULT_NETWORK.read_text().replace(
        'label = "doArmUp"', 'label = "doArmUp"\nspeed = 2', 1
    )
    path = tmp_path / "khepera_bad.toml"
    path.write_text(text)
    with pytest.raises(NetworkError) as info:
        load_network(path)
    message = str(info.value)
    assert str(path) in message and "'doArmUp'" in message and "'speed'" in message


def test_toml_syntax_error_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[[neuron]\nnumber = 0\n")
    with pytest.raises(NetworkError) as info:
        load_network(path)
    assert info.value.rule == "toml-syntax" and str(path) in str(info.value)


def test_a_robot_process_runs_the_default_network_without_scipy():
    """A small network's dynamics runs on dense arrays: the world process's services (simulator,
    organization, vision, motion) and a step of the default network never import scipy, whose
    import is a large part of a robot process's start-up. Its CSR matrices still come on
    demand, with the same entries."""
    import subprocess
    import sys

    probe = (
        "import sys\n"
        "import nad.services.sim.node, nad.services.vision.node, nad.services.motion.node\n"
        "import nad.services.organization.node\n"
        "from nad.services.organization.core import OrganizationCore\n"
        "core = OrganizationCore.from_file()\n"
        "core.step()\n"
        "print(','.join(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n"
        "net = core.net\n"
        "print(net.A.nnz, net.H.nnz, net.gamma.nnz, 'scipy.sparse' in sys.modules)\n"
        "assert (net.A.toarray() == net.couplings.dense('a')).all()\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    before, after = done.stdout.splitlines()
    assert before == "", f"imported {before}"
    a, h, g, loaded = after.split()
    assert int(a) > 0 and int(h) > 0 and int(g) > 0 and loaded == "True"
