"""An evaluation's runs in local worker processes: forked from a fork server that has imported
what a run needs, a worker that dies survived, and Ctrl-C that stops the batch at once.

A worker can die under a run (the kernel's OOM killer, a crash in a compiled library, a
signal): the pool then fails every run it still held. The runs are not lost: a fresh pool takes
every unfinished one again. Each run marks itself started in a folder of the batch, so the runs
that were under way when the worker died are known; a run under way at two deaths is the
cause, and is given up as an error that says so, instead of killing every pool after it.

Ctrl-C (or any exception in the caller) drops the runs that have not started, so that the
caller ends after the runs under way, not after the whole batch.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import tempfile
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from nad.tools.evaluation.runner import RunResult

# a run under way when its worker died is run again once; under way at a second death, it is
# taken for the cause and given up
DEATHS_PER_RUN = 2

# What every run imports, imported once in the pool's fork server (see pool_context).
WORKER_MODULES = [
    "nad.tools.evaluation.batch",
    "nad.tools.evaluation.inprocess",
    "nad.sim.world",
    "nad.services.sim.node",
    "nad.services.sim.settings",
    "nad.services.organization.node",
    "nad.services.vision.node",
    "nad.services.motion.node",
]


def pool_context() -> multiprocessing.context.BaseContext:
    """The workers' start method: forked from a fork server, a clean single-threaded process
    started afresh (as a spawned worker is, independent of whatever the parent imported) that
    has imported WORKER_MODULES once. Spawned, each worker imported numpy, cv2, pymunk and the
    services itself: ~0.49 CPU s before its first tick (the project's modules compiled from
    source where no bytecode is written), against ~0.07 s forked; the server stays, idle,
    for the next pool of this process. Spawn where there is no fork server (Windows)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(WORKER_MODULES)
    return ctx


def run_marked(run: Callable[[Any], RunResult], job: Any, index: int, marks: str) -> RunResult:
    """On a worker: mark run ``index`` started (an empty file in ``marks``), then run it."""
    (Path(marks) / str(index)).touch()
    return run(job)


def execute_in_pool(
    jobs: list[Any],
    workers: int,
    run: Callable[[Any], RunResult],
    gave_up: Callable[[Any, str], RunResult],
) -> Iterator[tuple[int, RunResult]]:
    """(index, result) of every job as they end, run by ``run`` (a module-level function) in
    ``workers`` processes; a job under way at DEATHS_PER_RUN deaths of its worker ends as
    ``gave_up(job, reason)``."""
    left = dict(enumerate(jobs))
    deaths: Counter[int] = Counter()
    with tempfile.TemporaryDirectory(prefix="nad-eval-started-") as marks:
        while left:
            pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=pool_context())
            try:
                futures = {
                    pool.submit(run_marked, run, job, i, marks): i for i, job in left.items()
                }
                for fut in cf.as_completed(futures):
                    i = futures[fut]
                    result = fut.result()  # BrokenProcessPool once a worker has died
                    del left[i]
                    yield i, result
            except BrokenProcessPool:
                pass  # the runs left go to a fresh pool, but for those given up below
            finally:
                # also on Ctrl-C: the runs not started are dropped, those under way end
                pool.shutdown(wait=True, cancel_futures=True)
            if not left:
                break
            for mark in Path(marks).iterdir():
                mark.unlink()
                i = int(mark.name)
                if i not in left:
                    continue  # it ended and its result came
                deaths[i] += 1
                if deaths[i] >= DEATHS_PER_RUN:
                    yield (
                        i,
                        gave_up(
                            left.pop(i),
                            f"its worker process died under it {deaths[i]} times (killed by a "
                            "signal or out of memory, or a crash in a compiled library)",
                        ),
                    )
