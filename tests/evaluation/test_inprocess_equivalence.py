"""The in-process runner of ``nad eval`` and the whole system on the bus give the same streams.

A lockstep ``nad run`` recording (the committed golden task-1A one, and fresh task-2A runs made
here as separate processes, ideal and under the ``webcam`` realism profile) is compared message by
message with an in-process run of the same scenario and goal: every org/state, org/behaviors,
motion/state and cmd/* body must be equal (and, under webcam, every vision/detections body: the
camera effects, late and dropped frames, IR, wheel and link effects act the same in both).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import msgspec
import pytest

from nad.tools.evaluation.core_replay import load_streams
from nad.tools.evaluation.inprocess import InProcessSystem

REPO = Path(__file__).resolve().parents[2]
COMPARED = ("org/state", "org/behaviors", "motion/state", "cmd/wheels", "cmd/arm", "cmd/gripper")


def _body(msg) -> dict:
    d = msgspec.to_builtins(msg)
    d.pop("header")
    return d


def _first_difference(recording: Path, scenario: str, goal: str, params: dict[str, str],
                      realism: str | None = None, compared: tuple[str, ...] = COMPARED) -> str | None:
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


def test_the_golden_task1a_recording_equals_an_in_process_run():
    problem = _first_difference(REPO / "tests" / "data" / "task1a.mcap", "task1a", "deliver",
                                {"object": "green", "ground": "lightblue"})
    assert problem is None, problem


@pytest.mark.timeout(180)
def test_a_fresh_nad_run_of_task2a_equals_an_in_process_run(tmp_path):
    run = subprocess.run([sys.executable, "-m", "nad.tools.nad", "run", "--scenario", "task2a",
                          "--no-plots", "--timeout", "60", "--out", str(tmp_path)],
                         cwd=REPO, capture_output=True, text=True, timeout=150)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    problem = _first_difference(tmp_path / "run.mcap", "task2a", "push",
                                {"object": "blue", "ground": "lightyellow"})
    assert problem is None, problem


@pytest.mark.timeout(180)
def test_a_fresh_nad_run_under_the_webcam_profile_equals_an_in_process_run(tmp_path):
    run = subprocess.run([sys.executable, "-m", "nad.tools.nad", "run", "--scenario", "task2a",
                          "--realism", "webcam", "--no-plots", "--timeout", "40", "--out", str(tmp_path)],
                         cwd=REPO, capture_output=True, text=True, timeout=150)
    # under webcam the goal may or may not be reached in 40 s: the streams must agree either way
    assert run.returncode in (0, 1) and (tmp_path / "run.mcap").exists(), run.stdout[-2000:] + run.stderr[-2000:]
    problem = _first_difference(tmp_path / "run.mcap", "task2a", "push",
                                {"object": "blue", "ground": "lightyellow"}, realism="webcam",
                                compared=(*COMPARED, "vision/detections"))
    assert problem is None, problem
    # and the profile reached the simulator: the ideal world's run is another one
    assert _first_difference(tmp_path / "run.mcap", "task2a", "push", {"object": "blue", "ground": "lightyellow"},
                             compared=("vision/detections",)) is not None
