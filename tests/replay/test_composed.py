"""Composed mode (``nad run --composed``: organization, vision and motion of each robot in one
nad-robot process, handing each other their messages in memory; ``--composed world``: the
simulator in that process too) gives the separate processes' results message for message: task
1A equals the golden recording both ways, and a two-robot run (duo, the simulator apart or in the
robots' one process) equals the in-process system of ``nad eval``, robot by robot. Every message is on the bus (the
recorder heard them all, under the same keys and sources)."""

from __future__ import annotations

import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import msgspec
import pytest

from nad.bus_schemas import decode
from nad.bus_schemas.registry import robot_of_key, topic_for_key
from nad.services.recorder.reader import open_recording
from nad.tools.evaluation.inprocess import InProcessSystem

REPO = Path(__file__).resolve().parents[2]
COMPARED_RUNS = True  # composed runs compared with the golden and the in-process system: last, alone (tests/conftest.py)
GOLDEN = REPO / "tests" / "data" / "task1a.mcap"
# what the robot's services publish (sim/truth is the simulator's, and grew a field since the golden)
COMPARED = (
    "org/state",
    "org/behaviors",
    "org/goal/status",
    "vision/detections",
    "motion/state",
    "cmd/wheels",
    "cmd/arm",
    "cmd/gripper",
)
SOURCES = {
    "org/state": "organization",
    "org/behaviors": "organization",
    "org/goal/status": "organization",
    "vision/detections": "vision",
    "motion/state": "motion",
    "cmd/wheels": "motion",
}


def _streams(path: Path) -> dict[str | None, dict[str, dict[int, object]]]:
    """robot -> suffix -> stamp -> message, of a recording."""
    out: dict[str | None, dict[str, dict[int, object]]] = defaultdict(lambda: defaultdict(dict))
    for rec in open_recording(path):
        t = topic_for_key(rec.key)
        if t is not None and not t.query and t.suffix in (*COMPARED, "clock"):
            msg = decode(t.type, rec.payload, rec.key)
            out[robot_of_key(rec.key)][t.suffix][msg.header.stamp] = msg
    return out


def _body(msg) -> dict:
    d = msgspec.to_builtins(msg)
    d.pop("header")
    return d


def _difference(
    expected: dict[str, dict[int, object]], got: dict[str, dict[int, object]], ticks: int
) -> str | None:
    for suffix in COMPARED:
        want, have = expected[suffix], got[suffix]
        if (
            suffix != "org/goal/status"
        ):  # one a tick, but for the tick in flight when the run stopped
            assert len(have) >= ticks - 1, f"{suffix}: {len(have)} messages for {ticks} ticks"
        for stamp in sorted(set(want) & set(have)):
            if _body(want[stamp]) != _body(have[stamp]):
                return f"{suffix} at {stamp / 1e9:.3f} s differs"
        if len(set(want) & set(have)) < min(len(want), len(have)) - 1:
            return f"{suffix}: stamps differ ({len(want)} expected, {len(have)} recorded)"
    return None


def _run(out: Path, composition: str = "robot", *args: str) -> subprocess.CompletedProcess:
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "nad.tools.nad",
            "run",
            "--composed",
            composition,
            "--no-plots",
            "--timeout",
            "60",
            "--out",
            str(out),
            *args,
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=170,
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    return run


@pytest.mark.timeout(180)
def test_a_composed_run_of_task1a_equals_the_golden_recording(tmp_path):
    _run(tmp_path)
    logs = {p.stem for p in (tmp_path / "logs").glob("*.log")}
    assert logs == {"router", "recorder", "robot", "sim"}, (
        logs
    )  # one process for the robot's services
    recorded = _streams(tmp_path / "run.mcap")
    got = recorded["khepera"]
    golden = _streams(GOLDEN)["khepera"]
    problem = _difference(
        golden, got, len(recorded[None]["clock"])
    )  # the clock's key is no robot's
    assert problem is None, problem
    for suffix, source in SOURCES.items():  # on the bus as each service's own
        assert {m.header.source for m in got[suffix].values()} == {source}, suffix


@pytest.mark.timeout(180)
def test_the_simulator_composed_with_the_robot_gives_the_golden_recording(tmp_path):
    _run(tmp_path, "world")
    logs = {p.stem for p in (tmp_path / "logs").glob("*.log")}
    assert logs == {"router", "recorder", "world"}, logs  # the simulator in the robot's process
    recorded = _streams(tmp_path / "run.mcap")
    got, clock = recorded["khepera"], recorded[None]["clock"]
    golden = _streams(GOLDEN)["khepera"]
    assert len(clock) > 300  # task 1A is reached near tick 366
    problem = _difference(golden, got, len(clock))
    assert problem is None, problem
    for suffix, source in SOURCES.items():  # on the bus as each service's own
        assert {m.header.source for m in got[suffix].values()} == {source}, suffix
    assert {m.header.source for m in clock.values()} == {"sim"}


def _equals_the_in_process_system(recording: Path) -> None:
    """Every robot's streams of a duo recording equal those of ``nad eval``'s in-process system
    (itself equal to separate processes: tests/evaluation/test_inprocess_equivalence.py), tick for tick."""
    recorded = _streams(recording)
    ticks = len(recorded[None]["clock"])
    system = InProcessSystem("duo", None)
    mine: dict[str, dict[str, dict[int, object]]] = {r: defaultdict(dict) for r in ("r1", "r2")}
    for r, streams in mine.items():
        for suffix in COMPARED:
            system.subscribe(
                suffix,
                lambda m, _k, s=suffix, d=streams: d[s].__setitem__(m.header.stamp, m),
                robot=r,
            )
    for _ in range(ticks):
        system.step()
    for r in ("r1", "r2"):
        problem = _difference(mine[r], recorded[r], ticks)
        assert problem is None, f"robot {r}: {problem}"
        for suffix, source in SOURCES.items():  # on the bus as each robot's service's own
            assert {m.header.source for m in recorded[r][suffix].values()} == {source}, suffix


@pytest.mark.timeout(180)
def test_a_composed_run_of_two_robots_equals_the_in_process_system(tmp_path):
    run = _run(tmp_path, "robot", "--scenario", "duo")
    assert {p.stem for p in (tmp_path / "logs").glob("robot-*.log")} == {"robot-r1", "robot-r2"}
    assert run.stdout.count("goal deliver reached") == 2, run.stdout[-2000:]
    _equals_the_in_process_system(tmp_path / "run.mcap")


@pytest.mark.timeout(180)
def test_the_simulator_and_two_robots_in_one_process_equal_the_in_process_system(tmp_path):
    run = _run(tmp_path, "world", "--scenario", "duo")
    logs = {p.stem for p in (tmp_path / "logs").glob("*.log")}
    assert logs == {"router", "recorder", "world"}, logs  # the world and both robots: one process
    assert run.stdout.count("goal deliver reached") == 2, run.stdout[-2000:]
    _equals_the_in_process_system(tmp_path / "run.mcap")
