"""Whole-system runs shared by the tests that read them, and the argument lists they share.

A lockstep ``nad run`` computes the same every time (tests/e2e/test_tasks.py and
test_goal_scripts.py show it), so two tests that read the same run, each asserting its own
things, can read one: the session's ``lockstep_run`` fixture (tests/conftest.py) runs each argument
list once. A whole-system run is the suite's dearest thing. A test that compares two runs for
determinism makes its second run itself (``lockstep_run.alone``).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.pool
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from tests.helpers.procs import NAD, REPO

__all__ = [
    "DELIVER_1A",
    "EPOCH_1A",
    "GOAL_1A",
    "TASK_1A",
    "TASKS",
    "WEBCAM_2A",
    "Background",
    "goal_args",
    "NadRun",
    "SIM_1A_REAL_TIME",
    "SharedRuns",
    "nad_command",
    "nad_run",
    "task_args",
]

# task -> (scenario, goal, object, ground): the paper's four tasks
TASKS = {
    "1A": ("task1a", "deliver", "green", "lightblue"),
    "1B": ("task1b", "deliver", "green", "lightblue"),
    "2A": ("task2a", "push", "blue", "lightyellow"),
    "2B": ("task2b", "deliver", "blue", "lightyellow"),
}
# task 1A's goal on a service's command line (nad-organization, nad-robot)
GOAL_1A = ("--goal", "deliver", "--goal-param", "object=green", "--goal-param", "ground=lightblue")


# task 1A's goal on ``nad run``'s command line, and the task with its scenario
def goal_args(goal: str, obj: str, ground: str) -> tuple[str, ...]:
    """A goal on ``nad run``'s (and ``nad eval``'s) command line."""
    return ("--goal", goal, "--object", obj, "--ground", ground)


DELIVER_1A = goal_args("deliver", "green", "lightblue")
TASK_1A = ("--scenario", "task1a", *DELIVER_1A)
# the simulator (nad-sim) on task 1A in real time
SIM_1A_REAL_TIME = ("--scenario", "task1a", "--rate", "1")
# task 2A under the webcam profile: the goal may or may not be reached in 40 s
WEBCAM_2A = ("--scenario", "task2a", "--realism", "webcam", "--no-plots", "--timeout", "40")
# task 1A with the recording's log times on an epoch base (Foxglove and the ROS 2 export read it)
EPOCH_1A = ("--scenario", "task1a", "--no-plots", "--epoch-time", "--timeout", "60")


def task_args(task: str) -> tuple[str, ...]:
    scenario, *goal = TASKS[task]
    return ("--scenario", scenario, *goal_args(*goal), "--timeout", "120", "--no-plots")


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
    argv = [*NAD, "run", *args, "--out", str(out), "--summary-json", str(out / "summary.json")]
    proc = _to_the_end(argv, timeout_s, [] if started is None else started)
    return NadRun(proc, out, started_ns, time.monotonic() - t0)


def _to_the_end(argv: list[str], timeout_s: float, started: list) -> subprocess.CompletedProcess:
    """``argv`` from the repository, its output captured, to its end (killed if the wait ends
    otherwise); the process is appended to ``started`` for whoever must be able to stop it."""
    # The environment as a copy, never the process's own: this runs in the background threads
    # of SharedRuns while a test's monkeypatch.setenv rewrites the environment in the main
    # thread, and a child started with vfork (the GIL released) that reads the C environ
    # array while it is reallocated gets EFAULT from exec ("[Errno 14] Bad address", once in CI).
    env = dict(os.environ)
    with subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=env
    ) as p:
        started.append(p)
        try:
            stdout, stderr = p.communicate(timeout=timeout_s)
        except BaseException:
            p.kill()
            p.wait()
            raise
    return subprocess.CompletedProcess(argv, p.returncode, stdout, stderr)


def nad_command(
    *args: str, timeout_s: float = 400
) -> Callable[[Path, list], tuple[subprocess.CompletedProcess, Path]]:
    """A job (:meth:`SharedRuns.job`): ``nad ARGS`` with every ``{out}`` in them replaced by the
    job's folder, to its end: (the process, the folder)."""

    def run(folder: Path, started: list) -> tuple[subprocess.CompletedProcess, Path]:
        argv = [*NAD, *(a.replace("{out}", str(folder)) for a in args)]
        return _to_the_end(argv, timeout_s, started), folder

    return run


class Background:
    """Jobs (whole-system runs and the like) started ahead of the tests that read them, in the
    order they were queued, on threads beside the test that runs meanwhile.

    A lockstep run's processes take turns within a tick, so one run leaves much of a second core
    idle: one job runs beside the tests (``idle`` at a time), two while a test waits for one
    (``busy``); a job a test waits for goes first. Only jobs that are judged by themselves go
    here (see :class:`SharedRuns`). :meth:`exclusive` holds back every job (a run compared with
    another, a test that load disturbs); :meth:`close` stops what still runs."""

    def __init__(self, idle: int = 1, busy: int = 2):
        self.idle, self.busy = idle, busy
        self._cond = threading.Condition()
        self._queue: list[tuple[Callable[[list], object], Future]] = []
        self._running = self._waiting = self._held = 0
        self._closing = False
        self._wanted: set[Future] = set()
        self.procs: list[subprocess.Popen] = []  # every process a job started, for close

    def submit(self, fn: Callable[[list], object]) -> Future:
        """``fn(procs)`` queued; it appends each process it starts to ``procs``."""
        future: Future = Future()
        with self._cond:
            self._queue.append((fn, future))
            self._dispatch()
        return future

    def wait(self, future: Future) -> object:
        """``future``'s result; while waiting, one more job may run, and this one goes first."""
        with self._cond:
            self._waiting += 1
            self._wanted.add(future)
            for i, (_fn, f) in enumerate(self._queue):
                if f is future:
                    self._queue.insert(0, self._queue.pop(i))
                    break
            self._dispatch()
        try:
            return future.result()
        finally:
            with self._cond:
                self._waiting -= 1
                self._wanted.discard(future)

    @contextmanager
    def exclusive(self, wait_running: bool = True) -> Iterator[None]:
        """No job starts meanwhile (and, with ``wait_running``, none runs: it waits for them)."""
        with self._cond:
            self._held += 1
            while wait_running and self._running:
                self._cond.wait()
        try:
            yield
        finally:
            with self._cond:
                self._held -= 1
                self._dispatch()

    def _dispatch(self) -> None:  # under self._cond
        limit = 0 if self._held or self._closing else (self.busy if self._waiting else self.idle)
        if (
            self._held
            and not self._closing
            and self._waiting
            and self._queue
            and self._queue[0][1] in self._wanted
        ):
            limit = (
                self._running + 1
            )  # a test that holds every job back waits for this one: it runs
        while self._queue and self._running < limit:
            fn, future = self._queue.pop(0)
            if not future.set_running_or_notify_cancel():
                continue
            self._running += 1
            threading.Thread(
                target=self._run, args=(fn, future), name="nad-ahead", daemon=True
            ).start()

    def _run(self, fn: Callable[[list], object], future: Future) -> None:
        try:
            future.set_result(fn(self.procs))
        except BaseException as err:  # the test that reads it raises it
            future.set_exception(err)
        finally:
            with self._cond:
                self._running -= 1
                self._cond.notify_all()
                self._dispatch()

    def close(self) -> None:
        with self._cond:
            self._closing = True
            for _fn, future in self._queue:
                future.cancel()
            self._queue.clear()
        for p in list(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)  # nad run stops its services in order
        for p in list(self.procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        deadline = time.monotonic() + 60  # a job's thread ends once its processes have
        with self._cond:
            while self._running and time.monotonic() < deadline:
                self._cond.wait(timeout=1)


class SharedRuns:
    """Each argument list run once (:func:`nad_run`) into a folder of its own: ahead
    (:meth:`ahead`, see :class:`Background`) for a test that is to read it, or on first use,
    alone. Other jobs of a test's own (a run with a process killed mid-way, an in-process run)
    go ahead through :meth:`job`.

    Only a run that is judged by itself may go ahead. A run compared message by message with
    another (the determinism tests, the in-process equivalence) runs alone: a lockstep input
    that waits past its bound (seconds, on a starved host) fires late and changes what follows,
    and two runs at once on a loaded host made that happen once.

    A test module queues what it will read at the session's start (a module-level function
    ``queue_ahead(runs, items)``, called by tests/conftest.py with the module's selected tests),
    so its runs go on while earlier modules' tests run."""

    def __init__(self, tmp_path_factory, background: Background | None = None):
        self._tmp = tmp_path_factory
        self._runs: dict[tuple, Future] = {}
        self.background = background or Background()
        self._pool_lock = threading.Lock()
        self._worker: multiprocessing.pool.Pool | None = None

    def folder(self, name: str) -> Path:
        """A new folder of the session's (for a file a run's arguments name)."""
        return self._tmp.mktemp(name)

    def ahead(self, *args: str) -> None:
        if args not in self._runs:
            out = self._tmp.mktemp("nad-run")
            self._runs[args] = self.background.submit(
                lambda procs: nad_run(out, *args, started=procs)
            )

    def job(self, key: tuple, fn: Callable[[Path, list], object]) -> None:
        """``fn(folder, procs)`` ahead under ``key`` (read by :meth:`result`); ``procs`` gets each
        process it starts."""
        if key not in self._runs:
            folder = self._tmp.mktemp("job")
            self._runs[key] = self.background.submit(lambda procs: fn(folder, procs))

    def call(self, key: tuple, fn: Callable, *args) -> None:
        """``fn(*args)`` ahead under ``key`` in a worker process (a pool of as many as may run at
        once, spawned once for the session): for a CPU-bound in-process run, which would hold this process's
        interpreter. ``fn`` and its result must pickle."""
        if key not in self._runs:
            self._runs[key] = self.background.submit(
                lambda _procs: self._pool().apply_async(fn, args).get(600)
            )

    def _pool(self) -> multiprocessing.pool.Pool:
        with self._pool_lock:
            if self._worker is None:
                self._worker = multiprocessing.get_context("spawn").Pool(self.background.busy)
            return self._worker

    def result(self, key: tuple, fn: Callable[[Path, list], object] | None = None) -> object:
        """The result of the job ``key`` (queued now with ``fn`` if it was not)."""
        if key not in self._runs:
            if fn is None:
                raise KeyError(key)
            self.job(key, fn)
        return self.background.wait(self._runs[key])

    def alone(self, *args: str) -> NadRun:
        """A run of ``args`` of its own (the second of a determinism test), with no job running."""
        with self.background.exclusive():
            return nad_run(self._tmp.mktemp("nad-run"), *args)

    def __call__(self, *args: str) -> NadRun:
        if args not in self._runs:
            done: Future[NadRun] = Future()
            done.set_result(self.alone(*args))
            self._runs[args] = done
        return self.background.wait(self._runs[args])  # type: ignore[return-value]

    def close(self) -> None:
        if self._worker is not None:
            self._worker.terminate()  # ends a call in progress too; close then waits for none
        self.background.close()
        if self._worker is not None:
            self._worker.join()
