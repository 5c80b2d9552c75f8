"""Whole-system runs shared by the tests that read them, and the argument lists they share.

A lockstep ``nad run`` computes the same every time (tests/e2e/test_tasks.py and
test_goal_scripts.py show it), so two tests that read the same run, each asserting its own
things, can read one: the session's ``lockstep_run`` fixture (tests/conftest.py) runs each argument
list once. A whole-system run is the suite's dearest thing. A test that compares two runs for
determinism makes its second run itself.
"""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tests.helpers.procs import REPO

__all__ = ["EPOCH_1A", "TASKS", "WEBCAM_2A", "NadRun", "SharedRuns", "nad_run", "task_args"]

# task -> (scenario, goal, object, ground): the paper's four tasks
TASKS = {
    "1A": ("task1a", "deliver", "green", "lightblue"),
    "1B": ("task1b", "deliver", "green", "lightblue"),
    "2A": ("task2a", "push", "blue", "lightyellow"),
    "2B": ("task2b", "deliver", "blue", "lightyellow"),
}
# task 2A under the webcam profile: the goal may or may not be reached in 40 s
WEBCAM_2A = ("--scenario", "task2a", "--realism", "webcam", "--no-plots", "--timeout", "40")
# task 1A with the recording's log times on an epoch base (Foxglove and the ROS 2 export read it)
EPOCH_1A = ("--scenario", "task1a", "--no-plots", "--epoch-time", "--timeout", "60")


def task_args(task: str) -> tuple[str, ...]:
    scenario, goal, obj, ground = TASKS[task]
    return ("--scenario", scenario, "--goal", goal, "--object", obj, "--ground", ground, "--timeout", "120",
            "--no-plots")


@dataclass(frozen=True)
class NadRun:
    """One finished ``nad run``: its process (stdout, stderr, return code), its ``--out``
    folder (run.mcap, summary.json, logs/), when it started (epoch ns) and how long it took."""

    proc: subprocess.CompletedProcess
    out: Path
    started_ns: int
    wall_s: float


def nad_run(out: Path, *args: str, timeout_s: float = 400) -> NadRun:
    """``nad run ARGS --out OUT --summary-json OUT/summary.json``, to its end."""
    started, t0 = time.time_ns(), time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "nad.tools.nad", "run", *args, "--out", str(out),
                           "--summary-json", str(out / "summary.json")],
                          capture_output=True, text=True, cwd=REPO, timeout=timeout_s)
    return NadRun(proc, out, started, time.monotonic() - t0)


class SharedRuns:
    """Each argument list run once (:func:`nad_run`) into a folder of its own, on first use."""

    def __init__(self, tmp_path_factory):
        self._tmp = tmp_path_factory
        self._done: dict[tuple[str, ...], NadRun] = {}

    def __call__(self, *args: str) -> NadRun:
        if args not in self._done:
            self._done[args] = nad_run(self._tmp.mktemp("nad-run"), *args)
        return self._done[args]
