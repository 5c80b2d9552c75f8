"""One declaration of the system (tools.system): compose.yaml is generated from it, valid per the
Compose specification, and its command lines run as local processes to a reached goal."""

from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
import yaml

from nad.bus_schemas import GoalStatus, SimTruth, decode
from nad.services.recorder.reader import open_recording
from nad.sim.scenario import load_scenario
from nad.tools.evaluation.judge import Evidence, judge, patches_of
from nad.tools.launch.system import PROFILES, Options, compose_text, processes
from tests.helpers.procs import REPO, ProcessGroup, free_port, wait_listening

COMPOSE = REPO / "compose.yaml"
SCHEMA = REPO / "tests" / "data" / "compose" / "compose-spec.json"


def _compose() -> dict:
    return yaml.safe_load(COMPOSE.read_text())


def test_compose_yaml_is_generated_from_the_launch_description():
    assert COMPOSE.read_text() == compose_text(), (
        "regenerate: python -m nad.tools.launch.system > compose.yaml"
    )


def test_compose_yaml_is_valid_per_the_compose_specification():
    jsonschema.Draft7Validator(json.loads(SCHEMA.read_text())).validate(_compose())


def test_compose_keeps_to_loopback_ends_its_run_and_never_overwrites_a_recording():
    services = _compose()["services"]
    assert services["router"]["ports"] == ["127.0.0.1:7447:7447"]
    assert all(p.startswith("127.0.0.1:") for s in services.values() for p in s.get("ports", []))
    assert (
        "--until-goal" in services["sim"]["command"] and "--duration" in services["sim"]["command"]
    )
    assert services["sim"]["restart"] == "no"
    rec = services["recorder"]["command"]
    assert "--next-free" in rec and "--overwrite" not in rec
    assert all(s["restart"].startswith("on-failure:") for n, s in services.items() if n != "sim")
    assert {p for s in services.values() for p in s.get("profiles", [])} == set(PROFILES)


def test_the_image_is_small_unprivileged_and_holds_only_the_package():
    docker = (REPO / "Dockerfile").read_text().splitlines()
    assert (
        docker[[i for i, line in enumerate(docker) if line.startswith("FROM")][0]]
        == "FROM python:3.11-slim"
    )
    assert any(line.startswith("USER nad") for line in docker)
    copied = {line.split()[1] for line in docker if line.startswith("COPY")}
    assert copied == {"pyproject.toml", "bus_schemas", "services", "sim", "tools"}
    ignore = (REPO / ".dockerignore").read_text().splitlines()
    assert [line for line in ignore if line and not line.startswith("#")][
        0
    ] == "*"  # .git, .venv, runs stay out


WANTED = ["router", "recorder", "organization", "vision", "motion", "sim"]


def _compose_locally(
    tmp_path: Path, started: list
) -> tuple[int | None, int | None, str, str, Path]:
    """The sim + record profiles as local processes: the compose command lines, with the
    containers' endpoints and paths replaced by loopback ones and a temporary directory. To the
    simulator's end, then the recorder stopped: (the simulator's and the recorder's return codes,
    their logs, the folder). Every process it starts ends, also on failure."""
    procs = ProcessGroup(tmp_path)
    try:
        port = free_port()
        endpoint = f"tcp/127.0.0.1:{port}"
        bin_dir = Path(sys.executable).parent
        services = _compose()["services"]
        for name in WANTED:
            svc = services[name]
            argv = [
                a.replace("tcp/0.0.0.0:7447", endpoint).replace("/data/", f"{tmp_path}/")
                for a in svc["command"]
            ]
            env = {
                k: v.replace("tcp/router:7447", endpoint)
                for k, v in svc.get("environment", {}).items()
            }
            started.append(procs.start(name, [str(bin_dir / argv[0]), *argv[1:]], env=env))
            if name == "router":
                wait_listening(port)
        sim, recorder = (
            procs.procs[WANTED.index("sim")][1],
            procs.procs[WANTED.index("recorder")][1],
        )
        try:
            sim.wait(timeout=120)  # --until-goal: it ends by itself
        except subprocess.TimeoutExpired:
            return None, None, procs.errors("sim"), "", tmp_path
        recorder.send_signal(signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):  # within docker's stop grace (10 s),
            recorder.wait(timeout=10)  # with the rest of the system still publishing
        return (
            sim.returncode,
            recorder.poll(),
            procs.errors("sim"),
            procs.errors("recorder"),
            tmp_path,
        )
    finally:
        procs.stop_all()


def queue_ahead(runs, items) -> None:
    """The local run queued at the session's start (tests/conftest.py): it is judged by itself."""
    if any(
        item.name == "test_every_service_command_of_compose_runs_locally_to_a_reached_goal"
        for item in items
    ):
        runs.job(("compose locally",), _compose_locally)


@pytest.mark.timeout(400)
def test_every_service_command_of_compose_runs_locally_to_a_reached_goal(jobs):
    services = _compose()["services"]
    assert {
        n
        for n, s in services.items()
        if not s.get("profiles") or s["profiles"][0] in ("sim", "record")
    } == set(WANTED)
    sim_rc, recorder_rc, sim_errors, recorder_errors, tmp_path = jobs.result(
        ("compose locally",), _compose_locally
    )
    assert sim_rc == 0, sim_errors[-2000:]
    assert recorder_rc == 0, recorder_errors[-2000:]  # stopped within docker's grace
    statuses, truth = [], None
    for m in open_recording(tmp_path / "run.mcap"):
        if m.key.endswith("org/goal/status"):
            statuses.append(decode(GoalStatus, m.payload, m.key))
        elif m.key.endswith("sim/truth"):
            truth = decode(SimTruth, m.payload, m.key)
    assert [(s.goal, s.state) for s in statuses] == [("deliver", "active"), ("deliver", "reached")]
    params = {"object": "green", "ground": "lightblue"}
    verdict = judge(
        "deliver",
        Evidence(truth, params, patches_of(load_scenario("task1a")), "green", "lightblue"),
    )
    assert verdict.ok, verdict.reason


def test_the_readme_architecture_names_every_process_of_the_launch_description():
    readme = (REPO / "README.md").read_text()
    architecture = readme.split("## Architecture", 1)[1].split("\n## ", 1)[0]
    for p in processes(Options(), set(PROFILES)):
        assert p.command in architecture, f"README's architecture does not name {p.command}"
