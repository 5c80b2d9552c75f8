"""Whole-system runs shared by the tests that read them, and the argument lists they share.

A lockstep ``nad run`` computes the same every time (tests/e2e/test_tasks.py and
test_goal_scripts.py show it), so two tests that read the same run, each asserting its own
things, can read one: the session's ``lockstep_run`` fixture (tests/conftest.py) runs each argument
list once. A whole-system run is the suite's dearest thing. A test that compares two runs for
determinism makes its second run itself (``lockstep_run.alone``).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from tests.helpers.procs import REPO

__all__ = ["EPOCH_1A", "GOAL_1A", "TASKS", "WEBCAM_2A", "NadRun", "RunsAhead", "SharedRuns", "nad_run", "task_args"]

# task -> (scenario, goal, object, ground): the paper's four tasks
TASKS = {
    "1A": ("task1a", "deliver", "green", "lightblue"),
    "1B": ("task1b", "deliver", "green", "lightblue"),
    "2A": ("task2a", "push", "blue", "lightyellow"),
    "2B": ("task2b", "deliver", "blue", "lightyellow"),
}
# task 1A's goal on a service's command line (nad-organization, nad-robot)
GOAL_1A = ("--goal", "deliver", "--goal-param", "object=green", "--goal-param", "ground=lightblue")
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


def nad_run(out: Path, *args: str, timeout_s: float = 400, started: list | None = None) -> NadRun:
    """``nad run ARGS --out OUT --summary-json OUT/summary.json``, to its end (``started``: the
    process is appended to it, for whoever must be able to stop it)."""
    started_ns, t0 = time.time_ns(), time.monotonic()
    argv = [sys.executable, "-m", "nad.tools.nad", "run", *args, "--out", str(out),
            "--summary-json", str(out / "summary.json")]
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO) as p:
        if started is not None:
            started.append(p)
        try:
            stdout, stderr = p.communicate(timeout=timeout_s)
        except BaseException:
            p.kill()
            p.wait()
            raise
    proc = subprocess.CompletedProcess(argv, p.returncode, stdout, stderr)
    return NadRun(proc, out, started_ns, time.monotonic() - t0)


class RunsAhead:
    """Lockstep runs started ahead of the tests that read them, ``workers`` at a time.

    A lockstep run's processes take turns within a tick, so one run leaves much of a second core
    idle: two at once take little longer than one. Only for lockstep runs that are judged by
    themselves (see :class:`SharedRuns`; a real-time run is load-sensitive). ``close`` stops what
    still runs."""

    def __init__(self, workers: int = 2):
        self._pool = ThreadPoolExecutor(workers, thread_name_prefix="nad-run")
        self._procs: list[subprocess.Popen] = []
        self._closing = threading.Event()

    def submit(self, out: Path, *args: str) -> Future[NadRun]:
        def run() -> NadRun:
            if self._closing.is_set():
                raise RuntimeError("closed")
            return nad_run(out, *args, started=self._procs)
        return self._pool.submit(run)

    def __enter__(self) -> RunsAhead:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._closing.set()
        self._pool.shutdown(wait=False, cancel_futures=True)
        for p in self._procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)  # nad run stops its services in order
        for p in self._procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self._pool.shutdown(wait=True)


class SharedRuns:
    """Each argument list run once (:func:`nad_run`) into a folder of its own: ahead
    (:meth:`ahead`, two at a time, see :class:`RunsAhead`) for a module that is about to read it,
    or on first use, alone.

    Only a run that is judged by itself may go ahead. A run compared message by message with
    another (the determinism tests, the in-process equivalence) runs alone: a lockstep input
    that waits past its bound (seconds, on a starved host) fires late and changes what follows,
    and two runs at once on a loaded host made that happen once."""

    def __init__(self, tmp_path_factory, workers: int = 2):
        self._tmp = tmp_path_factory
        self._runs: dict[tuple[str, ...], Future[NadRun]] = {}
        self._ahead = RunsAhead(workers)

    def ahead(self, *args: str) -> None:
        if args not in self._runs:
            self._runs[args] = self._ahead.submit(self._tmp.mktemp("nad-run"), *args)

    def alone(self, *args: str) -> NadRun:
        """A run of ``args`` of its own (the second of a determinism test), once every run started
        ahead has ended."""
        self.settle()
        return nad_run(self._tmp.mktemp("nad-run"), *args)

    def __call__(self, *args: str) -> NadRun:
        if args not in self._runs:
            done: Future[NadRun] = Future()
            done.set_result(self.alone(*args))
            self._runs[args] = done
        return self._runs[args].result()

    def settle(self) -> None:
        """Until every run started ahead has ended (a module's runs stay within its time)."""
        for run in self._runs.values():
            run.exception()

    def close(self) -> None:
        self._ahead.close()
