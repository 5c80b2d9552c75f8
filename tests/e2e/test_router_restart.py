"""The router killed and started again mid-run (real time, services started by hand): every
service reconnects and the goal is still reached; the simulator's deadman stops the wheels while
no commands come, instead of driving on with the last ones."""

from __future__ import annotations

import signal
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from nad.services.runtime import BusSettings, Node
from nad.sim.scenario import load_scenario
from nad.tools.evaluation.judge import Evidence, judge, patches_of
from tests.helpers.procs import ProcessGroup, bus_env, free_port, router_args, wait_listening
from tests.helpers.runs import GOAL_1A, SIM_1A_REAL_TIME

OUTAGE_S = 2.0


@dataclass
class Outage:
    """What a run with the router killed and restarted showed: the simulator's return code and
    log, the truth and goal statuses heard, the tick the router was killed at."""

    sim_rc: int | None
    sim_errors: str
    truth: list
    statuses: list
    killed_at: int


def _router_outage(folder: Path, started: list) -> Outage:
    """Task 1A in real time, services started by hand; the router killed at tick 150 and started
    again OUTAGE_S later. Every process it starts ends, also on failure."""
    procs = ProcessGroup(folder)
    try:
        port = free_port()
        env = bus_env(port)
        router = procs.python("router", *router_args(port))
        wait_listening(port)
        for name in ("organization", "vision", "motion"):
            extra = list(GOAL_1A) if name == "organization" else []
            procs.python(name, "-m", f"nad.services.{name}", "--sim-time", *extra, env=env)
        started.extend(p for _n, p in procs.procs)
        statuses, truth = [], []
        with Node("watch", settings=BusSettings(connect=(f"tcp/127.0.0.1:{port}",))) as node:
            node.subscribe("org/goal/status", lambda m, _k: statuses.append(m))
            node.subscribe("sim/truth", lambda m, _k: truth.append(m))
            node.announce()
            sim = procs.service(
                "sim",
                *SIM_1A_REAL_TIME,
                "--duration",
                "120",
                "--until-goal",
                "--wait-for",
                "organization,vision,motion,watch",
                env=env,
            )
            started.append(sim)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and (not truth or truth[-1].tick < 150):
                node.poll(0.05)
            assert truth and truth[-1].tick >= 150
            router.send_signal(signal.SIGKILL)
            router.wait(timeout=10)
            killed_at = truth[-1].tick
            time.sleep(OUTAGE_S)  # the outage itself, not a wait for readiness
            started.append(procs.python("router2", *router_args(port)))
            wait_listening(port)
            deadline = time.monotonic() + 90
            while time.monotonic() < deadline and sim.poll() is None:
                node.poll(0.05)
            node.poll(0.5)
        return Outage(sim.returncode, procs.errors("sim"), truth, statuses, killed_at)
    finally:
        procs.stop_all()


def queue_ahead(runs, items) -> None:
    """The run queued at the session's start (tests/conftest.py): it is judged by itself."""
    if items:
        runs.job(("router outage",), _router_outage)


@pytest.mark.timeout(400)
def test_services_survive_a_router_restart_and_reach_the_goal(lockstep_run):
    run = lockstep_run.result(("router outage",), _router_outage)
    truth, statuses = run.truth, run.statuses
    assert run.sim_rc == 0, run.sim_errors[-2000:]
    assert truth[-1].tick > run.killed_at + 50, "no data after the router came back"
    assert ("deliver", "reached") in [(s.goal, s.state) for s in statuses], [
        (s.goal, s.state) for s in statuses
    ]
    verdict = judge(
        "deliver",
        Evidence(
            truth[-1],
            {"object": "green", "ground": "lightblue"},
            patches_of(load_scenario("task1a")),
            "green",
            "lightblue",
        ),
    )
    assert verdict.ok, verdict.reason
    assert "no wheel command for the deadman time: wheels stopped" in run.sim_errors
