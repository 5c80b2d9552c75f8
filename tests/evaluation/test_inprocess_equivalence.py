"""The in-process runner of ``nad eval`` and the whole system on the bus give the same streams.

A lockstep ``nad run`` recording (the committed golden task-1A one, and fresh task-2A runs made
here as separate processes, ideal and under the ``webcam`` realism profile) is compared message by
message with an in-process run of the same scenario and goal: every org/state, org/behaviors,
motion/state and cmd/* body must be equal (and, under webcam, every vision/detections body: the
camera effects, late and dropped frames, IR, wheel and link effects act the same in both).
"""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest

from nad.tools.evaluation.core_replay import load_streams
from nad.tools.evaluation.inprocess import InProcessSystem
from tests.helpers.runs import WEBCAM_2A, task_args

COMPARED_RUNS = True  # a nad run compared with an in-process run: after every other module, alone (tests/conftest.py)
REPO = Path(__file__).resolve().parents[2]
COMPARED = ("org/state", "org/behaviors", "motion/state", "cmd/wheels", "cmd/arm", "cmd/gripper")


def _body(msg) -> dict:
    d = msgspec.to_builtins(msg)
    d.pop("header")
    return d


def _first_difference(
    recording: Path,
    scenario: str,
    goal: str,
    params: dict[str, str],
    realism: str | None = None,
    compared: tuple[str, ...] = COMPARED,
) -> str | None:
    streams = load_streams(recording)
    ticks = len(streams["clock"])
    assert ticks > 100, "the recording is too short to compare"
    system = InProcessSystem(scenario, goal, params, realism=realism)
    got: dict[str, dict[int, object]] = {s: {} for s in compared}
    for suffix in compared:
        system.subscribe(suffix, lambda m, _k, s=suffix: got[s].__setitem__(m.header.stamp, m))
    for _ in range(ticks):
        system.step()
    for suffix in compared:
        recorded = streams[suffix]
        # every tick's message, but for the tick in flight when nad run stopped the clock
        assert len(recorded) >= ticks - 1, f"{suffix}: {len(recorded)} messages for {ticks} ticks"
        for stamp in sorted(recorded):
            mine = got[suffix].get(stamp)
            if mine is None:
                return f"{suffix} at {stamp}: not produced in-process"
            if _body(recorded[stamp]) != _body(mine):
                return f"{suffix} at {stamp / 1e9:.3f} s differs"
    return None


@pytest.mark.e2e  # the whole system run to its goal in one process
def test_the_golden_task1a_recording_equals_an_in_process_run():
    problem = _first_difference(
        REPO / "tests" / "data" / "task1a.mcap",
        "task1a",
        "deliver",
        {"object": "green", "ground": "lightblue"},
    )
    assert problem is None, problem


@pytest.mark.timeout(180)
def test_a_fresh_nad_run_of_task2a_equals_an_in_process_run(lockstep_run):
    run = lockstep_run(
        *task_args("2A")
    )  # the session's run of task 2A (tests/e2e/test_tasks.py reads it too)
    assert run.proc.returncode == 0, run.proc.stdout[-2000:] + run.proc.stderr[-2000:]
    tmp_path = run.out
    problem = _first_difference(
        tmp_path / "run.mcap", "task2a", "push", {"object": "blue", "ground": "lightyellow"}
    )
    assert problem is None, problem


@pytest.mark.timeout(180)
def test_a_fresh_nad_run_under_the_webcam_profile_equals_an_in_process_run(lockstep_run):
    run = lockstep_run(
        *WEBCAM_2A
    )  # the session's webcam run (tests/e2e/test_realism_runs.py reads it too)
    tmp_path = run.out
    # under webcam the goal may or may not be reached in 40 s: the streams must agree either way
    assert run.proc.returncode in (0, 1) and (tmp_path / "run.mcap").exists(), (
        run.proc.stdout[-2000:] + run.proc.stderr[-2000:]
    )
    problem = _first_difference(
        tmp_path / "run.mcap",
        "task2a",
        "push",
        {"object": "blue", "ground": "lightyellow"},
        realism="webcam",
        compared=(*COMPARED, "vision/detections"),
    )
    assert problem is None, problem
    # and the profile reached the simulator: the ideal world's run is another one
    assert (
        _first_difference(
            tmp_path / "run.mcap",
            "task2a",
            "push",
            {"object": "blue", "ground": "lightyellow"},
            compared=("vision/detections",),
        )
        is not None
    )
