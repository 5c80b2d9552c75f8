"""``nad run`` supervises its processes: kill -9 of one mid-run (task 1A, lockstep) and it is
started again with the same command line, the restart is reported, the goal is still reached,
and the recording has no hole the loss accounting does not show."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from nad.bus_schemas import topic
from nad.services.recorder.reader import info, open_recording
from nad.services.recorder.recover import recover
from nad.services.runtime import Node
from tests.helpers.procs import REPO
from tests.helpers.supervision import Supervised, service_pids, supervised_run, wait_new_pid

KILL_AT_STEP = 120
SIM_STREAMS = ("sim/truth", "sensors/proximity", "camera/image")


def _seqs(path: Path, suffix: str) -> list[int]:
    from nad.bus_schemas.header import peek_header  # JSON or msgpack (the camera frame)

    return [peek_header(m.payload).seq for m in open_recording(path) if m.key.endswith(suffix)]


def _kill_in_turn(robot: str, services: tuple[str, ...]) -> Callable[[Node, int], None]:
    def kill(node: Node, port: int) -> None:
        step = [0]
        node.subscribe("org/behaviors", lambda m, _k: step.__setitem__(0, m.step))
        for i, service in enumerate(services):
            kill_at = KILL_AT_STEP + 30 * i
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and step[0] < kill_at:
                node.poll(0.02)
            # the router's command line names its port, the services' their robot
            marker = f"127.0.0.1:{port}" if service == "router" else robot
            pids = service_pids(marker, f"nad.services.{service}")
            assert step[0] >= kill_at and len(pids) == 1, (service, step, pids)
            os.kill(pids[0], signal.SIGKILL)
            if i + 1 < len(services):
                wait_new_pid(marker, f"nad.services.{service}", pids[0])

    return kill


# Each case one whole run. The three lockstep services are killed in turn in one run (each once
# the one before runs again, at steps 120, 150 and 180): every restart path is its own, the run
# to the goal after them is the same.
CASES = [("vision", "motion", "organization"), ("recorder",), ("router",)]


def _case_job(services: tuple[str, ...]) -> Callable[[Path, list], Supervised]:
    robot = f"sup{services[0][:3]}{os.getpid()}"  # marks this run's processes
    return lambda folder, started: supervised_run(
        folder, started, robot, (), _kill_in_turn(robot, services)
    )


def _script_job(folder: Path, started: list) -> Supervised:
    robot = f"supscr{os.getpid()}"
    script = REPO / "services" / "organization" / "scripts" / "deliver-then-push.toml"

    def kill(node: Node, _port: int) -> None:
        pushing = []
        node.subscribe(
            "org/goal/status", lambda m, _k: pushing.append(m.step) if m.goal == "push" else None
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not pushing:
            node.poll(0.02)
        node.poll(0.3)
        pids = service_pids(robot, "nad.services.organization")
        assert pushing and len(pids) == 1
        os.kill(pids[0], signal.SIGKILL)

    return supervised_run(
        folder, started, robot, ("--scenario", "task2a", "--goals", str(script)), kill
    )


def queue_ahead(runs, items) -> None:
    """Each selected case's run queued at the session's start (tests/conftest.py): a supervised
    run is judged by itself."""
    for item in items:
        if hasattr(item, "callspec"):
            services = item.callspec.params["services"]
            runs.job(("supervision", services), _case_job(services))
        elif item.name == "test_a_restarted_organization_goes_on_with_its_goal_script":
            runs.job(("supervision", "script"), _script_job)


@pytest.mark.timeout(400)
@pytest.mark.parametrize("services", CASES, ids=lambda s: "+".join(s))
def test_a_killed_service_is_restarted_and_the_goal_still_reached(services, lockstep_run, tmp_path):
    run = lockstep_run.result(("supervision", services), _case_job(services))
    out = run.out
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    stdout, stderr = run.stdout, run.stderr
    restarts = stdout.split("\nrestarts\n", 1)[1].split("\n\n", 1)[0]
    for service in services:
        assert (
            f"{service} killed by SIGKILL near step" in stderr
            and "restarted with the same command line" in stderr
        )
        assert f"  {service:<13} killed by SIGKILL near step" in restarts, restarts
        assert (
            "--- restarted after killed by SIGKILL ---"
            in (out / "logs" / f"{service}.log").read_text()
        )
    assert len([line for line in restarts.splitlines() if " killed by " in line]) == len(
        services
    ), restarts
    assert "\ngoal deliver reached at step" in stdout
    waited = {
        line.split()[0]: int(line.split("; ")[1].split()[0])
        for line in stdout.split("ticks that waited in vain\n", 1)[1]
        .split("\nrecorder:")[0]
        .splitlines()
    }
    if services != ("recorder",):  # its lockstep peers waited for it, bounded
        assert sum(waited.values()) > 0, waited
    assert "deliver: yes, green inside lightblue, released, arm up" in stdout
    if "organization" in services:
        assert "restarted organization given its goal again: deliver" in stderr
    if services == ("recorder",):
        assert "run.mcap  unfinished (killed): nad recover" in stdout
        _check_split_recording(out, tmp_path)
        return
    loss = info(out / "run.mcap").loss
    if services == ("router",):  # messages in flight were lost, and counted; no publisher restarted
        assert f"total: missing {loss.missing}, dropped 0" in stdout
        assert all(s.epochs == 1 for s in loss.streams)
        return
    for s in loss.streams:  # nothing lost in between: one stream per publisher incarnation
        assert s.missing == 0, s
        # a restarted publisher counts from seq 0 again: a new epoch (a duplicate if it had sent
        # only seq 0 before, like the organization's one goal status)
        if not s.key.endswith("/log"):  # log lines come only when something is said
            assert s.epochs + s.duplicates == (2 if s.source in services else 1), s


def _check_split_recording(out: Path, tmp_path: Path) -> None:
    """The killed recorder's file is unfinished; the restarted one wrote run-1.mcap. Between them
    the only hole is the one the second file's first seq shows."""
    first = tmp_path / "first.mcap"
    recover(out / "run.mcap", first)
    second = out / "run-1.mcap"
    loss, first_loss = info(second).loss, info(first).loss
    for suffix in SIM_STREAMS:
        a, b = _seqs(first, suffix), _seqs(second, suffix)
        if topic(suffix).delivery == "control":  # every message matters: no hole at all
            assert a == list(range(len(a))) and b == list(range(b[0], b[0] + len(b)))
        else:  # latest (camera frames): one may be skipped under load, never repeated or reordered
            assert a == sorted(set(a)) and b == sorted(set(b)), (a[:3], b[:3])
        assert b[0] > a[-1] + 1  # the outage
        for seqs, report in ((a, first_loss), (b, loss)):  # every hole within a file is counted
            key = next(s for s in report.streams if s.key.endswith(suffix) and s.source == "sim")
            holes = seqs[-1] - seqs[0] + 1 - len(seqs)
            assert key.first_seq == seqs[0] and key.missing == holes, key


@pytest.mark.timeout(400)
def test_a_restarted_organization_goes_on_with_its_goal_script(lockstep_run):
    """deliver -> push after the grasp; the organization killed once push is set: the new one
    is given push again and does not replay the script (no third goal)."""
    run = lockstep_run.result(("supervision", "script"), _script_job)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    stdout, stderr = run.stdout, run.stderr
    assert "restarted organization given its goal again: push" in stderr
    goals = stdout.split("\ngoals\n", 1)[1].split("\n\n", 1)[0].splitlines()[1:]
    assert len(goals) == 2 and "deliver(" in goals[0] and "push(" in goals[1], goals
    assert "reached at step" in goals[1] and "organization restarted 1x" in goals[1]
    assert "push: yes, blue inside lightyellow" in stdout
