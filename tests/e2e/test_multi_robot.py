"""Two robots in one arena through ``nad run``: each delivers its own brick to its own patch at
the same time, ``nad echo --robot r2`` hears only r2, the lockstep run is the same twice, and
``nad goal --robot r2`` reaches r2's organization only; a killed organization of one robot is
restarted and given its goal again."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nad.bus_schemas import SimTruth, decode
from nad.services.recorder.reader import open_recording
from tests.helpers.probe import probe
from tests.helpers.procs import REPO, ProcessGroup, free_port, wait_listening

COMPARED_RUNS = True  # two duo runs compared: after every other module, alone (tests/conftest.py)
RUN = [
    sys.executable,
    "-m",
    "nad.tools.nad",
    "run",
    "--scenario",
    "duo",
    "--timeout",
    "90",
    "--no-plots",
]
TASKS = {"r1": ("green", "lightblue"), "r2": ("blue", "lightyellow")}


def _last_truths(out) -> dict[str, SimTruth]:
    last = {}
    for m in open_recording(out / "run.mcap"):
        if m.key.endswith("/sim/truth"):
            last[m.key.split("/")[1]] = decode(SimTruth, m.payload)
    return last


@pytest.fixture(scope="module")
def duo(tmp_path_factory, lockstep_run):
    """One lockstep run of duo through ``nad run`` with ``nad echo --robot r2`` listening
    meanwhile: (its stdout, the echo, its output directory). Both processes end, also on failure.
    It is compared with a second run: no run started ahead runs beside it (tests/helpers/runs.py)."""
    with lockstep_run.background.exclusive():
        return _duo(tmp_path_factory.mktemp("duo"))


def _duo(out: Path) -> tuple:
    port = free_port()
    with open(out / "run.out", "wb") as stdout:
        run = subprocess.Popen(
            [*RUN, "--out", str(out / "run"), "--port", str(port)],
            stdout=stdout,
            stderr=subprocess.STDOUT,
            cwd=REPO,
        )
    try:
        wait_listening(port, 30)
        echo = subprocess.run(
            [
                sys.executable,
                "-m",
                "nad.tools.nad",
                "echo",
                "--robot",
                "r2",
                "org/behaviors",
                "--count",
                "40",
                "--timeout",
                "60",
                "--connect",
                f"tcp/127.0.0.1:{port}",
            ],
            capture_output=True,
            text=True,
            cwd=REPO,
            timeout=120,
        )
        run.wait(timeout=300)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait(timeout=10)
    return run.returncode, (out / "run.out").read_text(errors="replace"), echo, out / "run"


def test_two_robots_deliver_two_bricks_to_two_patches_at_once(duo):
    rc, stdout, _, out = duo
    assert rc == 0, stdout[-4000:]
    reached = {}
    for name, (obj, ground) in TASKS.items():
        found = re.search(rf"^{name}: goal deliver reached at step (\d+)", stdout, flags=re.M)
        assert found, stdout[-3000:]
        reached[name] = int(found.group(1))
        assert f"deliver: yes, {obj} inside {ground}" in stdout
    # at the same time: both goals are set at step 0 and each robot is done before the other's half-time
    assert all(
        f"     0     0.00  deliver(ground={g}, object={o})" in stdout for o, g in TASKS.values()
    )
    assert max(reached.values()) < 2 * min(reached.values())

    truths = _last_truths(out)
    assert set(truths) == {"r1", "r2"}
    for name, (obj, ground) in TASKS.items():
        brick = next(b for b in truths[name].bricks if b.color == obj)
        assert brick.patch == ground and not brick.grasped
    assert abs(truths["r1"].robot.x - truths["r2"].robot.x) > 0.3  # each stayed in its half


def test_nad_echo_with_robot_r2_hears_only_r2(duo):
    _, _, echo, _ = duo
    keys = re.findall(r"^--- (\S+)$", echo.stdout, flags=re.M)
    assert echo.returncode == 0 and len(keys) == 40, echo.stdout[-1000:] + echo.stderr
    assert set(keys) == {"nad/r2/org/behaviors"}
    # the target colour is named once a search behavior is on (step 10 in this run); 40 steps hold it
    assert '"target_color": "blue"' in echo.stdout and '"green"' not in echo.stdout


def _streams(out) -> list[tuple[int, str, str]]:
    return sorted(
        (
            json.loads(m.payload)["header"]["stamp"],
            m.key,
            json.dumps(
                {k: v for k, v in json.loads(m.payload).items() if k != "header"}, sort_keys=True
            ),
        )
        for m in open_recording(out / "run.mcap")
        if m.key.endswith(("sim/truth", "org/behaviors", "cmd/wheels"))
    )


def test_two_lockstep_runs_of_two_robots_are_identical(duo, tmp_path, nothing_beside):
    """A second run (no one listening this time) computes the same as the first."""
    r = subprocess.run(
        [*RUN, "--out", str(tmp_path / "b")], capture_output=True, text=True, cwd=REPO, timeout=300
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    runs = [_streams(duo[3]), _streams(tmp_path / "b")]
    assert {key.split("/")[1] for _, key, _ in runs[0]} == {"r1", "r2"}
    # nad run stops the simulator by signal once both goals settled, so one run may record a
    # tick more than the other at its very end: compare every tick both recorded
    common = min(runs[0][-1][0], runs[1][-1][0])
    a, b = ([m for m in run if m[0] <= common] for run in runs)
    assert len(a) > 1500 and common >= 360 * 45_000_000  # past both deliveries
    assert a == b


def test_nad_goal_with_robot_reaches_that_robots_organization_only(procs, router):
    procs.python(
        "org-r2",
        "-m",
        "nad.services.organization",
        "--robot",
        "r2",
        "--connect",
        f"tcp/127.0.0.1:{router}",
        "--log-level",
        "warning",
    )

    def goal(robot: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [
                sys.executable,
                "-m",
                "nad.tools.nad",
                "goal",
                "--robot",
                robot,
                "deliver",
                "--object",
                "blue",
                "--ground",
                "lightyellow",
                "--timeout",
                "1",
                "--connect",
                f"tcp/127.0.0.1:{router}",
            ],
            capture_output=True,
            text=True,
            cwd=REPO,
            timeout=60,
        )

    # up and answering: its token is declared after its queryable
    with probe(router, robot="r2") as node:
        assert not node.wait_for(["organization"], timeout_s=30), procs.errors("org-r2")[-2000:]
    r2 = goal("r2")
    assert r2.returncode == 0 and r2.stdout.startswith("accepted"), r2.stdout + r2.stderr
    r1 = goal("r1")
    assert r1.returncode == 1 and "nad/r1/org/goal" in r1.stderr  # nobody answers for r1


def _child_pid(parent: int, module: str, robot: str) -> int | None:
    """The pid of the process under ``parent`` running ``module`` for ``robot``."""
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            argv = proc.joinpath("cmdline").read_bytes().split(b"\0")
            ppid = int(proc.joinpath("stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == parent and module.encode() in argv and robot.encode() in argv:
            return int(proc.name)
    return None


def _killed_organization(folder: Path, started: list) -> tuple[int, str, str]:
    """A duo run with r2's organization killed at step 120: (return code, stdout, stderr). Every
    process it starts ends, also on failure."""
    group = ProcessGroup(folder)
    port = free_port()
    try:
        run = group.python("run", *RUN[1:], "--out", str(folder / "run"), "--port", str(port))
        started.append(run)
        wait_listening(port, 30)
        step = [0]
        with probe(port, robot="r2") as node:
            node.subscribe("org/behaviors", lambda m, _k: step.__setitem__(0, m.step))
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and step[0] < 120:
                node.poll(0.02)
        pid = _child_pid(run.pid, "nad.services.organization", "r2")
        assert step[0] >= 120 and pid is not None, step
        os.kill(pid, signal.SIGKILL)
        return run.wait(timeout=180), group.output("run"), group.errors("run")
    finally:
        group.stop_all()


def queue_ahead(runs, items) -> None:
    """The killed-organization run queued at the session's start (tests/conftest.py): it is
    judged by itself."""
    if any(item.name == KILLED for item in items):
        runs.job(("duo", "killed organization"), _killed_organization)


KILLED = "test_a_killed_organization_of_one_robot_is_restarted_and_both_goals_are_still_reached"


@pytest.mark.timeout(400)
def test_a_killed_organization_of_one_robot_is_restarted_and_both_goals_are_still_reached(
    lockstep_run,
):
    rc, stdout, stderr = lockstep_run.result(("duo", "killed organization"), _killed_organization)
    assert rc == 0, stdout[-3000:] + stderr[-2000:]
    assert "organization-r2 killed by SIGKILL near step" in stderr
    assert "restarted organization given its goal again: deliver" in stderr
    assert "r1: goal deliver reached" in stdout and "r2: goal deliver reached" in stdout
    assert (
        "deliver: yes, green inside lightblue" in stdout
        and "deliver: yes, blue inside lightyellow" in stdout
    )
    assert (
        "organization restarted 1x"
        in stdout.split("goals of robot r2", 1)[1].split("outcome", 1)[0]
    )
