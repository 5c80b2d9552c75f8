"""Evaluation benchmark: the goals over the committed set of 100 generated arenas.

    python bench/bench_eval.py                    # deliver and push on bench/arenas, 2 processes
    python bench/bench_eval.py --arenas random:100 --seed 2 --goals push

Prints per goal the ground-truth table of ``nad eval`` and each figure with its target and
ratio: success rate (target >= 0.95), false successes (target 0), runs that ended with reached
or a reported failure before the timeout (target all). Also the in-process runner's wall time
per run next to a lockstep ``nad run`` of task 1A measured in the same run (its floor: the
whole system as separate processes), as a ratio.

    python bench/bench_eval.py --throughput 40    # only: arenas per minute, --jobs 2 against Dask
    python bench/bench_eval.py --throughput 100 --pool-only   # only: nad eval's pool on bench/arenas
    python bench/bench_eval.py --cost 10          # only: CPU per arena in one process, by part
    python bench/bench_eval.py --digest 5         # only: a digest of every in-process message

Digest: the first N arenas with each of ``--goals``, in this process; per run its outcome, ticks
and a SHA-256 of every message delivered on the in-process bus (topic and encoded body, in order)
and of the result (outcome, times, trajectory, bricks), then one digest of them all. Two code
versions whose digests agree gave the same runs message for message (a speed-up must).

Throughput: the first N arenas with deliver in ``--jobs`` processes and on a local Dask cluster
of as many one-thread worker processes (loopback; each job carries its files), in ABBA order,
results compared; printed as arenas per minute and per core, against 300 per minute and Dask
within 1.2x, with the CPU time per arena of each (which a shared host's load moves less).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nad.tools.evaluation.batch import Job, expand_scenarios, run_jobs, summarize, table_lines
from nad.tools.evaluation.runner import run_one

REPO = Path(__file__).resolve().parents[1]


def _nad_run_wall() -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "nad.tools.nad",
                "run",
                "--scenario",
                "task1a",
                "--no-plots",
                "--out",
                tmp,
            ],
            cwd=REPO,
            check=True,
            capture_output=True,
        )
        return time.monotonic() - t0


# --MODE N: only that measure, on the first N arenas (the first one given, in this order)
ONLY = {
    "digest": "only a digest of every in-process message of the first N arenas with each goal",
    "cost": "only the CPU cost of the first N arenas in this process, split by part",
    "throughput": "only the throughput on the first N arenas",
}


def _only(args: argparse.Namespace) -> int | None:
    """The measure an ``--MODE N`` option of ONLY asks for (None: the whole benchmark)."""
    mode = next((m for m in ONLY if getattr(args, m)), None)
    if mode is None:
        return None
    scenarios = expand_scenarios([args.arenas], seed=args.seed)[: getattr(args, mode)]
    if mode == "digest":
        return digest(scenarios, args.goals.split(","))
    if mode == "cost":
        return cost(scenarios)
    return (pool_throughput if args.pool_only else throughput)(scenarios, args.jobs)


def main() -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--arenas", default=str(REPO / "bench" / "arenas"), help="folder, list or random:N"
    )
    p.add_argument("--seed", type=int, default=0, help="seed for random:N")
    p.add_argument("--goals", default="deliver,push")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    for mode, help_ in ONLY.items():
        p.add_argument(f"--{mode}", type=int, metavar="N", help=help_)
    p.add_argument(
        "--pool-only",
        action="store_true",
        help="with --throughput: only the --jobs pool (as nad eval runs), no Dask",
    )
    args = p.parse_args()
    only = _only(args)
    if only is not None:
        return only
    with tempfile.TemporaryDirectory() as tmp:
        scenarios = expand_scenarios([args.arenas], seed=args.seed, generated_dir=Path(tmp))
        for goal in args.goals.split(","):
            t0 = time.monotonic()
            results = run_jobs([Job(s, goal, {}, None, 180.0) for s in scenarios], args.jobs)
            wall = time.monotonic() - t0
            s = summarize(results)
            ended = sum(s.counts[k] for k in ("success", "false_success", "failed"))
            print("\n".join(table_lines(s, goal)))
            print(
                f"  {'success rate':28s}{s.success_rate:6.3f}  target >= 0.95  ratio {s.success_rate / 0.95:.2f}"
            )
            print(f"  {'false successes':28s}{s.counts['false_success']:6d}  target 0")
            print(
                f"  {'ended before the timeout':28s}{ended:6d}  target {s.total}  ratio {ended / s.total:.2f}"
            )
            print(f"  wall {wall:.1f} s for {s.total} runs in {args.jobs} process(es)\n")
    t0 = time.monotonic()
    inproc = run_one("task1a", "deliver")
    inproc_wall = time.monotonic() - t0
    floor = _nad_run_wall()
    print(
        f"task 1A in-process {inproc_wall:.2f} s ({inproc.outcome}); floor: nad run as processes "
        f"{floor:.2f} s; ratio {inproc_wall / floor:.2f}"
    )
    return 0


def throughput(scenarios: list[str], jobs: int) -> int:
    """The arenas with deliver both ways, in ABBA order (the first half in the pool, then on Dask,
    the second half on Dask, then in the pool), so that a host whose load drifts during the
    measurement moves both alike; wall time and CPU time (every process of each) per arena."""
    import distributed

    work = [Job(s, "deliver", {}, None, 180.0) for s in scenarios]
    halves = (work[: len(work) // 2], work[len(work) // 2 :])
    wall = {"pool": 0.0, "dask": 0.0}
    cpu = {"pool": 0.0, "dask": 0.0}
    results: dict[str, list] = {"pool": [], "dask": []}
    with distributed.LocalCluster(
        n_workers=jobs,
        threads_per_worker=1,
        processes=True,
        protocol="tcp://",
        host="127.0.0.1",
        scheduler_port=0,
        dashboard_address=None,
    ) as cluster:
        for mode, half in (("pool", 0), ("dask", 0), ("dask", 1), ("pool", 1)):
            c0, t0 = _cpu_now(), time.monotonic()
            done = (
                run_jobs(halves[half], jobs)
                if mode == "pool"
                else run_jobs(halves[half], scheduler=cluster.scheduler_address)
            )
            wall[mode] += time.monotonic() - t0
            cpu[mode] += _cpu_now() - c0
            results[mode] += [(half, i, r.outcome, r.sim_time) for i, r in enumerate(done)]
    same = sorted(results["pool"]) == sorted(results["dask"])
    cores = os.cpu_count() or 1
    for mode, what in (("pool", f"--jobs {jobs}"), ("dask", f"Dask, {jobs} one-thread workers")):
        rate = 60 * len(work) / wall[mode]
        print(
            f"{len(work)} arenas (deliver) {what}: {wall[mode]:.1f} s, {rate:.0f} arenas/min "
            f"({rate / cores:.0f} per core; target 300/min: ratio {rate / 300:.2f}); "
            f"CPU {cpu[mode] / len(work):.2f} s per arena (300/min on {cores} cores: "
            f"{60 * cores / 300:.2f} s at most)"
        )
    print(
        f"Dask / --jobs: wall {wall['dask'] / wall['pool']:.2f} (target <= 1.2), "
        f"CPU {cpu['dask'] / cpu['pool']:.2f}; results {'equal' if same else 'DIFFER'}"
    )
    return 0 if same else 1


def pool_throughput(scenarios: list[str], jobs: int) -> int:
    """The arenas with deliver in ``jobs`` processes, as ``nad eval --jobs`` runs them (the
    workers' start-up included): arenas per minute against 300, beside the floor this run's CPU
    time allows (every core busy all the time: cores x 60 / CPU s per arena) and their ratio,
    and the host's speed before and after (``host_reference``): the same code on a shared host
    has taken 0.33 and 0.56 CPU s per arena within twenty minutes."""
    work = [Job(s, "deliver", {}, None, 180.0) for s in scenarios]
    cores = min(jobs, os.cpu_count() or 1)
    before = host_reference(cores)
    c0, t0 = _cpu_now(), time.monotonic()
    done = run_jobs(work, jobs)
    wall, cpu = time.monotonic() - t0, _cpu_now() - c0
    after = host_reference(cores)
    rate, per_arena = 60 * len(work) / wall, cpu / len(work)
    floor = 60 * cores / per_arena
    outcomes = {o: sum(r.outcome == o for r in done) for o in sorted({r.outcome for r in done})}
    print(f"{len(work)} arenas (deliver), --jobs {jobs}: {outcomes}")
    print(
        f"  {rate:.0f} arenas/min in {wall:.1f} s (target >= 300: ratio {rate / 300:.2f}); "
        f"floor at this CPU ({per_arena:.3f} s per arena, {cores} cores busy): {floor:.0f}/min "
        f"(figure / floor {rate / floor:.2f}); 300/min needs <= {60 * cores / 300:.2f} CPU s per arena"
    )
    ref = (before + after) / 2
    print(
        f"  host speed: the reference loop took {before:.3f} s before, {after:.3f} s after "
        f"({cores} at once); an arena cost {per_arena / ref:.2f} of them (300/min needs <= "
        f"{60 * cores / 300 / ref:.2f} at this speed)"
    )
    return 0


def _reference_loop(_: int = 0) -> float:
    """This thread's CPU s for a fixed mix of what a tick does (Python calls, attribute and
    dict traffic, small numpy operations): the same work on every host and version, so its
    time says how fast the host runs now (a shared host's speed moves by 1.5x within an hour)."""
    import numpy as np

    x, out, table = np.linspace(-1.0, 1.0, 64), np.empty(64), {}
    t0 = time.thread_time()
    for i in range(200_000):
        np.tanh(x, out)
        table[i & 255] = float(out[i & 63]) + len(table)
    return time.thread_time() - t0


def host_reference(processes: int) -> float:
    """The reference loop's mean CPU s in ``processes`` processes at once (every core busy, as
    the pool keeps them), the best of three."""
    import concurrent.futures as cf

    with cf.ProcessPoolExecutor(processes) as pool:
        return min(sum(pool.map(_reference_loop, range(processes))) / processes for _ in range(3))


# (label, module, class, method) timed by --cost; render and IR scan are parts of the
# simulator's publish; "rest" is what none of them covers
COST_PARTS = (
    ("sim: render", "nad.sim.world", "World", "_frame_now"),
    ("sim: IR scan", "nad.sim.world", "World", "proximity"),
    ("sim: physics step", "nad.sim.world", "World", "step"),
    ("sim: publish (all sensors)", "nad.services.sim.node", "SimNode", "publish"),
    ("vision", "nad.services.vision.node", "VisionNode", "on_frame"),
    ("motion", "nad.services.motion.node", "MotionNode", "act"),
    ("organization", "nad.services.organization.core", "OrganizationCore", "step"),
    ("per-run set-up", "nad.tools.evaluation.inprocess", "InProcessSystem", "__init__"),
)


def cost(scenarios: list[str]) -> int:
    """CPU time (this thread's) per arena and per tick of deliver runs in this process, after
    one warm-up run, split by the parts of COST_PARTS, against the 0.40 s per arena that 300
    arenas per minute on 2 cores allow; results as ``--throughput`` runs them."""
    import importlib

    spent: dict[str, float] = {label: 0.0 for label, *_ in COST_PARTS}
    for label, module, cls_name, method in COST_PARTS:
        cls = getattr(importlib.import_module(module), cls_name)
        setattr(cls, method, _timed(getattr(cls, method), label, spent))
    run_one(scenarios[0], "deliver")  # warm-up: the worker's first run pays for lazy set-up
    spent.update(dict.fromkeys(spent, 0.0))
    t0, ticks, outcomes = time.thread_time(), 0, []
    for s in scenarios:
        r = run_one(s, "deliver")
        ticks += round(r.sim_time / 0.045)
        outcomes.append(r.outcome)
    total = time.thread_time() - t0
    n = len(scenarios)
    per_arena, cores = total / n, os.cpu_count() or 1
    print(f"{n} arenas (deliver), {ticks} ticks: {', '.join(sorted(set(outcomes)))}")
    print(
        f"CPU {per_arena:.3f} s per arena, {1e3 * total / ticks:.3f} ms per tick; target <= "
        f"{60 * cores / 300:.2f} s per arena (300/min on {cores} cores): ratio "
        f"{per_arena / (60 * cores / 300):.2f}; CPU-bound {60 / per_arena:.0f} arenas/min per "
        f"core, {60 * cores / per_arena:.0f} on {cores}"
    )
    inside = ("sim: render", "sim: IR scan")  # parts of the simulator's publish
    covered = sum(v for k, v in spent.items() if k not in inside)
    for label, v in [*spent.items(), ("rest (bus, runner, loop)", total - covered)]:
        print(f"  {label:28s} {1e3 * v / ticks:6.3f} ms/tick {v / n:6.3f} s/arena {v / total:5.1%}")
    return 0


def digest(scenarios: list[str], goals: list[str]) -> int:
    """Per run a SHA-256 of every message its in-process buses delivered and of its result; the
    last line one digest of every run's (compare it between two code versions)."""
    import hashlib

    from nad.bus_schemas.codec import encode
    from nad.services.runtime.local import LocalBus

    deliver = LocalBus.deliver
    h = hashlib.sha256()

    def hashed(bus: LocalBus, suffix: str, msg) -> None:
        h.update(f"{bus.robot}/{suffix}".encode())
        h.update(encode(msg))
        deliver(bus, suffix, msg)

    LocalBus.deliver = hashed  # type: ignore[method-assign]
    every = hashlib.sha256()
    try:
        for goal in goals:
            for s in scenarios:
                h = hashlib.sha256()
                r = run_one(s, goal)
                h.update(
                    repr(
                        (r.outcome, r.said, r.truth_ok, r.time_to_goal, r.sim_time)
                        + (r.trajectory, sorted(r.bricks.items()))
                    ).encode()
                )
                every.update(h.digest())
                ticks = round(r.sim_time / 0.045)
                print(f"{Path(s).name} {goal}: {r.outcome} {ticks} ticks {h.hexdigest()[:16]}")
    finally:
        LocalBus.deliver = deliver  # type: ignore[method-assign]
    print(f"all {len(goals) * len(scenarios)} runs: {every.hexdigest()}")
    return 0


def _timed(fn, label: str, spent: dict[str, float]):
    def timed(*args, **kwargs):
        t = time.thread_time()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[label] += time.thread_time() - t

    return timed


def _cpu_now() -> float:
    """CPU seconds of this process, its ended children, and its living descendants (Dask's, the
    pool's fork server) with theirs."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system + _descendants_cpu(os.getpid())


def _descendants_cpu(root: int) -> float:
    ticks = os.sysconf("SC_CLK_TCK")
    parent, spent = {}, {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            parent[int(entry.name)] = int(fields[1])
            # utime, stime and the ended children's (cutime, cstime): the pool's workers are
            # children of its fork server, which lives on, so only its counts hold theirs
            spent[int(entry.name)] = sum(int(f) for f in fields[11:15]) / ticks
    total, todo = 0.0, [root]
    while todo:
        pid = todo.pop()
        kids = [p for p, pp in parent.items() if pp == pid]
        total += sum(spent[k] for k in kids)
        todo += kids
    return total


if __name__ == "__main__":
    sys.exit(main())
