"""Many evaluation runs: scenario lists, parallel execution and the summary of their outcomes."""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path

from nad.tools.evaluation.pool import execute_in_pool
from nad.tools.evaluation.runner import OUTCOMES, RunResult, error_result, run_one


class ScenarioListError(ValueError):
    """A scenario argument that names nothing runnable."""


def expand_scenarios(
    items: Iterable[str], *, seed: int = 0, generated_dir: Path | None = None
) -> list[str]:
    """Files, folders (their ``*.toml``, sorted), list files (``.txt``: one entry a line),
    shipped names, and ``random:N`` (N arenas drawn from ``seed``, written to ``generated_dir``)."""
    from nad.sim.scenario import available_scenarios

    out: list[str] = []
    for item in items:
        path = Path(item)
        if item.startswith("random:"):
            count = item.partition(":")[2]
            if not count.isdigit() or int(count) < 1:
                raise ScenarioListError(f"{item!r}: expected random:N with N >= 1")
            out += _generate(int(count), seed, generated_dir or Path("runs") / "arenas")
        elif path.is_dir():
            found = sorted(str(p) for p in path.glob("*.toml"))
            if not found:
                raise ScenarioListError(f"{item}: folder holds no .toml scenario")
            out += found
        elif path.suffix == ".txt" and path.is_file():
            lines = [ln.strip() for ln in path.read_text().splitlines()]
            out += expand_scenarios(
                [ln for ln in lines if ln and not ln.startswith("#")],
                seed=seed,
                generated_dir=generated_dir,
            )
        elif path.is_file() or item in available_scenarios():
            out.append(item)
        else:
            raise ScenarioListError(
                f"{item!r} is no scenario file, folder, list (.txt), shipped "
                f"name ({', '.join(available_scenarios())}) or random:N"
            )
    return out


def _generate(count: int, seed: int, folder: Path) -> list[str]:
    from nad.sim.generate import write_scenarios

    return [str(p) for p in write_scenarios(folder, seed, count)]


@dataclass(frozen=True)
class Job:
    """One evaluation run to do: scenario, goal and parameters, the network file (None: built in),
    the timeout (sim s) and an optional realism profile."""

    scenario: str
    goal: str
    params: dict[str, str]
    network: str | None
    timeout: float
    realism: str | None = None  # a profile name or path instead of the scenario's [realism]
    # the files' contents, for a worker that shares no files with this host (a Dask cluster):
    # (what, file name, text), what = scenario | network | realism
    files: tuple[tuple[str, str, str], ...] = ()


def carried(job: Job) -> Job:
    """``job`` with the contents of its scenario, network and realism files (read here: a worker
    elsewhere needs none of them; a shipped realism profile or the built-in network stays a name)."""
    from nad.sim.realism.spec import PROFILE_DIR, profile_path
    from nad.sim.scenario import scenario_path

    paths = [("scenario", scenario_path(job.scenario))]
    if job.network is not None:
        paths.append(("network", Path(job.network)))
    if job.realism is not None and profile_path(job.realism).parent != PROFILE_DIR:
        paths.append(("realism", profile_path(job.realism)))
    return replace(job, files=tuple((what, path.name, path.read_text()) for what, path in paths))


def run_job(job: Job) -> RunResult:
    """One job's result, on whatever process runs it (the files it carries written first)."""
    if not job.files:
        return run_one(
            job.scenario,
            job.goal,
            job.params,
            network=job.network,
            timeout=job.timeout,
            realism=job.realism,
        )
    # on the worker: the carried files written to a folder of its own, the result under the job's names
    with tempfile.TemporaryDirectory(prefix="nad-eval-") as tmp:
        at = {what: Path(tmp) / what / name for what, name, _text in job.files}
        for what, _name, text in job.files:
            at[what].parent.mkdir()
            at[what].write_text(text)
        result = run_one(
            str(at["scenario"]),
            job.goal,
            job.params,
            network=str(at["network"]) if "network" in at else job.network,
            timeout=job.timeout,
            realism=str(at["realism"]) if "realism" in at else job.realism,
        )
    result.scenario = job.scenario
    result.reason = result.reason.replace(str(at["scenario"]), job.scenario)
    return result


def run_jobs(
    jobs: list[Job],
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[RunResult, int, int], None] | None = None,
    run: Callable[[Job], RunResult] = run_job,
) -> list[RunResult]:
    """Every job's result, in the jobs' order; runs in ``workers`` processes (tools/evaluation/
    pool.py: a worker that dies is survived), or on a Dask distributed cluster at ``scheduler``
    (``tcp://HOST:PORT``), each by ``run`` (a module-level function: workers import it).
    Ctrl-C raises Interrupted with the results so far."""
    results: dict[int, RunResult] = {}
    try:
        for index, result in _execute(jobs, workers, scheduler, run):
            results[index] = result
            if progress is not None:
                progress(result, len(results), len(jobs))
    except KeyboardInterrupt:
        raise Interrupted([results[i] for i in sorted(results)], len(jobs)) from None
    return [results[i] for i in range(len(jobs))]


class Interrupted(Exception):
    """Ctrl-C during a batch: ``done`` holds the results of the runs that ended before it (in
    the jobs' order), of ``total``."""

    def __init__(self, done: list[RunResult], total: int) -> None:
        super().__init__(f"interrupted after {len(done)} of {total} runs")
        self.done, self.total = done, total


def _gave_up(job: Job, reason: str) -> RunResult:
    return error_result(job.scenario, job.goal, job.params, reason)


def _execute(
    jobs: list[Job], workers: int, scheduler: str | None, run: Callable[[Job], RunResult]
) -> Iterator[tuple[int, RunResult]]:
    if scheduler is not None:
        yield from _execute_dask(jobs, scheduler, run)
    elif workers <= 1:
        for i, job in enumerate(jobs):
            yield i, run(job)
    else:
        yield from execute_in_pool(jobs, workers, run, _gave_up)


def _execute_dask(
    jobs: list[Job], scheduler: str, run: Callable[[Job], RunResult]
) -> Iterator[tuple[int, RunResult]]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ScenarioListError(
            "--scheduler needs the 'dask' extra: pip install 'nad[dask]'"
        ) from None
    with Client(scheduler, timeout=10) as client:
        # each job carries its files: a worker in another folder or on another machine needs none
        futures = client.map(run, [carried(job) for job in jobs], pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            i = index[fut.key]
            try:
                result = fut.result()
            except Exception as err:  # the scheduler gave the run up (KilledWorker: workers died)
                result = _gave_up(jobs[i], f"on the cluster: {type(err).__name__}: {err}")
            yield i, result


@dataclass(frozen=True)
class Summary:
    """A batch's outcome counts with median and 90th percentile time to goal (sim s, None without
    a success)."""

    total: int
    counts: dict[str, int]
    median_time: float | None
    p90_time: float | None

    @property
    def success_rate(self) -> float:
        return self.counts["success"] / self.total if self.total else 0.0


def summarize(results: list[RunResult]) -> Summary:
    counts = Counter(r.outcome for r in results)
    times = sorted(
        r.time_to_goal for r in results if r.outcome == "success" and r.time_to_goal is not None
    )
    median = statistics.median(times) if times else None
    p90 = times[min(len(times) - 1, int(round(0.9 * (len(times) - 1))))] if times else None
    return Summary(len(results), {o: counts.get(o, 0) for o in OUTCOMES}, median, p90)


@dataclass(frozen=True)
class Throughput:
    """How fast a batch ran: runs per minute of wall time, per core it kept busy, and the CPU
    time a run took (its own cost: the wall time also counts the waits for a core)."""

    runs: int
    wall: float  # s, from the first job submitted to the last result
    cores: int | None  # processes on this machine's cores; None on a Dask cluster
    cpu_per_run: float  # mean CPU s of a run's thread

    @classmethod
    def of(cls, results: list[RunResult], wall: float, workers: int, scheduler: str | None):
        cores = None if scheduler else max(1, min(workers, os.cpu_count() or 1))
        cpu = sum(r.cpu_time for r in results) / len(results) if results else 0.0
        return cls(len(results), wall, cores, cpu)

    @property
    def per_minute(self) -> float:
        return 60.0 * self.runs / self.wall if self.wall > 0 else 0.0

    def line(self) -> str:
        where = (
            "on the cluster"
            if self.cores is None
            else f"{self.per_minute / self.cores:.0f} per core"
        )
        return (
            f"  throughput                  {self.per_minute:.0f} arenas/min ({where}), "
            f"{self.cpu_per_run:.3f} CPU s per arena"
        )

    def as_dict(self) -> dict:
        return {
            "arenas_per_minute": self.per_minute,
            "cores": self.cores,
            "arenas_per_minute_per_core": None
            if self.cores is None
            else self.per_minute / self.cores,
            "cpu_seconds_per_arena": self.cpu_per_run,
        }


def table_lines(summary: Summary, goal: str) -> list[str]:
    c, n = summary.counts, summary.total

    def pct(k: str) -> str:
        return f"{c[k]:4d}  {100 * c[k] / n:5.1f} %" if n else f"{c[k]:4d}"

    med = "-" if summary.median_time is None else f"{summary.median_time:.1f} s"
    p90 = "-" if summary.p90_time is None else f"{summary.p90_time:.1f} s"
    return [
        f"goal {goal}: {n} runs",
        f"  success (truth agrees)      {pct('success')}",
        f"  false success               {pct('false_success')}",
        f"  reported failure            {pct('failed')}",
        f"  timeout                     {pct('timeout')}",
        f"  error                       {pct('error')}",
        f"  time to goal (sim)          median {med}, p90 {p90}",
    ]


class ProgressBar:
    """One overwritten line on a terminal; a line every tenth of the runs otherwise."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.tty = sys.stderr.isatty()
        self.counts: Counter[str] = Counter()
        self.t0 = time.monotonic()

    def __call__(self, result: RunResult, done: int, total: int) -> None:
        self.counts[result.outcome] += 1
        elapsed = time.monotonic() - self.t0
        eta = elapsed / done * (total - done)
        width = 24
        bar = "#" * round(width * done / total)
        tally = "  ".join(f"{k} {self.counts[k]}" for k in OUTCOMES if self.counts[k])
        line = f"[{bar:<{width}}] {done}/{total}  {tally}  eta {eta:.0f} s"
        if self.tty:
            end = "\n" if done == total else ""
            print(f"\r{line[:120]:<120}", end=end, file=sys.stderr, flush=True)
        elif done == total or done % max(1, total // 10) == 0:
            print(line, file=sys.stderr, flush=True)
