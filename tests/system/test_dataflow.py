"""The dataflow (nad.services.dataflow) is the one declaration of who reads, writes and asks what:
the nodes fire on its inputs, publish only what it declares, and the launch description, stop
stages, firing order and bus tables come from it."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from nad.bus_schemas.registry import BY_SUFFIX
from nad.services import dataflow
from nad.services.dataflow import ROLES, firing_order, inputs, role, stop_stages
from nad.tools.evaluation import inprocess
from nad.tools.launch.system import PROFILES, Options, RobotGoal, processes, service_of
from tests.helpers.source_tree import nodes, package_sources


def test_every_key_a_role_names_is_in_the_registry():
    for r in ROLES:
        for suffix in (*r.inputs, *r.reads, *r.publishes, *r.asks, *r.answers):
            assert suffix in BY_SUFFIX, f"{r.name}: {suffix!r} is no registry key"
        for suffix in r.asks + r.answers:
            assert BY_SUFFIX[suffix].query, f"{r.name}: {suffix} is no query"


def test_every_process_of_a_run_is_a_role_and_takes_its_restart_policy():
    for o in (Options(), Options(robots=(RobotGoal("r1"), RobotGoal("r2")))):
        for p in processes(o, set(PROFILES)):
            if p.name == "router":
                continue
            service, _robot = service_of(p.name, o)
            assert role(service).service, f"{p.name} is a tool's role, not a service's"
            assert p.restarts == role(service).restarts


def test_the_nodes_fire_on_the_declared_inputs_and_publish_only_what_is_declared(monkeypatch):
    published: dict[str, set[str]] = {}
    original = inprocess.LocalNode.publisher

    def recording(self, suffix, **kw):
        published.setdefault(self.name, set()).add(suffix)
        return original(self, suffix, **kw)

    monkeypatch.setattr(inprocess.LocalNode, "publisher", recording)
    system = inprocess.InProcessSystem(
        "task1a", "deliver", {"object": "green", "ground": "lightblue"}
    )
    for _ in range(3):
        system.step()
    for name, node in system.nodes.items():
        assert node.tick_inputs == dict(inputs(name)), name
        assert set(node.queries) <= set(role(name).answers), name
    for name, suffixes in published.items():
        assert suffixes <= set(role(name).publishes), (
            f"{name} publishes {suffixes - set(role(name).publishes)}"
        )
    assert system.order == firing_order(system.nodes) == ["vision", "organization", "motion"]


def test_stop_stages_put_the_clock_first_and_the_router_last():
    stages = stop_stages(
        ["router", "recorder", "motion", "vision", "organization", "sim", "bridge", "console"]
    )
    assert stages[0] == ["sim"] and stages[-1] == ["router"] and stages[-2] == ["recorder"]
    assert set(stages[2]) == {"motion", "vision", "organization", "console"}


@pytest.mark.parametrize("suffix", list(BY_SUFFIX))
def test_every_key_has_a_producer_and_a_reader(suffix):
    assert dataflow.producers(suffix), f"nobody publishes {suffix}"
    assert dataflow.consumers(suffix), f"nobody reads {suffix}"


def test_the_readme_shows_the_dataflow_as_declared():
    from nad.tools.docgen import dataflow_doc

    assert dataflow_doc.PART.current() == dataflow_doc.generate(), (
        "run: python -m nad.tools.docgen.dataflow_doc --write"
    )
    for r in ROLES:
        assert f"**{r.name}**" in dataflow_doc.generate()


def _role_name_collections(path: Path, names: set[str]) -> list[str]:
    """Tuples, lists, sets and dict keys in ``path`` written as two or more role names and
    nothing else: a list of services that is not derived from the declarations."""
    found = []
    for node in nodes(path):
        items = node.keys if isinstance(node, ast.Dict) else getattr(node, "elts", None)
        if not isinstance(node, ast.Tuple | ast.List | ast.Set | ast.Dict) or len(items) < 2:
            continue
        words = [i.value for i in items if isinstance(i, ast.Constant)]
        if len(words) == len(items) and all(w in names for w in words):
            found.append(f"{path}:{node.lineno} {words}")
    return found


def test_no_list_of_services_is_written_again_outside_the_declarations():
    names = {r.name for r in ROLES}
    written = [
        hit
        for path in package_sources()
        if path != Path(dataflow.__file__).resolve()
        for hit in _role_name_collections(path, names)
    ]
    assert written == [], "derive these from nad.services.dataflow: " + "; ".join(written)
