"""Evaluation benchmark: the goals over the committed set of 100 generated arenas.

    python bench/bench_eval.py                    # deliver and push on bench/arenas, 2 processes
    python bench/bench_eval.py --arenas random:100 --seed 2 --goals push

Prints per goal the ground-truth table of ``nad eval`` and each figure with its target and
ratio: success rate (target >= 0.95), false successes (target 0), runs that ended with reached
or a reported failure before the timeout (target all). Also the in-process runner's wall time
per run next to a lockstep ``nad run`` of task 1A measured in the same run (its floor: the
whole system as separate processes), as a ratio.

    python bench/bench_eval.py --throughput 40    # only: arenas per minute, --jobs 2 against Dask

Throughput: the first N arenas with deliver in ``--jobs`` processes, then on a local Dask
cluster of as many one-thread worker processes (loopback; each job carries its files), results
compared; printed as arenas per minute and per core, against 300 per minute and Dask within 1.2x.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from nad.tools.evaluation.batch import Job, expand_scenarios, run_jobs, summarize, table_lines  # noqa: E402
from nad.tools.evaluation.runner import run_one  # noqa: E402


def _nad_run_wall() -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        subprocess.run([sys.executable, "-m", "nad.tools.nad", "run", "--scenario", "task1a", "--no-plots",
                        "--out", tmp], cwd=REPO, check=True, capture_output=True)
        return time.monotonic() - t0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arenas", default=str(REPO / "bench" / "arenas"), help="folder, list or random:N")
    p.add_argument("--seed", type=int, default=0, help="seed for random:N")
    p.add_argument("--goals", default="deliver,push")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument("--throughput", type=int, metavar="N", help="only the throughput on the first N arenas")
    args = p.parse_args()
    if args.throughput:
        return throughput(expand_scenarios([args.arenas], seed=args.seed)[:args.throughput], args.jobs)
    with tempfile.TemporaryDirectory() as tmp:
        scenarios = expand_scenarios([args.arenas], seed=args.seed, generated_dir=Path(tmp))
        for goal in args.goals.split(","):
            t0 = time.monotonic()
            results = run_jobs([Job(s, goal, {}, None, 180.0) for s in scenarios], args.jobs)
            wall = time.monotonic() - t0
            s = summarize(results)
            ended = sum(s.counts[k] for k in ("success", "false_success", "failed"))
            print("\n".join(table_lines(s, goal)))
            print(f"  {'success rate':28s}{s.success_rate:6.3f}  target >= 0.95  ratio {s.success_rate / 0.95:.2f}")
            print(f"  {'false successes':28s}{s.counts['false_success']:6d}  target 0")
            print(f"  {'ended before the timeout':28s}{ended:6d}  target {s.total}  ratio {ended / s.total:.2f}")
            print(f"  wall {wall:.1f} s for {s.total} runs in {args.jobs} process(es)\n")
    t0 = time.monotonic()
    inproc = run_one("task1a", "deliver")
    inproc_wall = time.monotonic() - t0
    floor = _nad_run_wall()
    print(f"task 1A in-process {inproc_wall:.2f} s ({inproc.outcome}); floor: nad run as processes "
          f"{floor:.2f} s; ratio {inproc_wall / floor:.2f}")
    return 0


def throughput(scenarios: list[str], jobs: int) -> int:
    import distributed

    work = [Job(s, "deliver", {}, None, 180.0) for s in scenarios]
    t0 = time.monotonic()
    local = run_jobs(work, jobs)
    pool_s = time.monotonic() - t0
    with distributed.LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, protocol="tcp://",
                                  host="127.0.0.1", scheduler_port=0, dashboard_address=None) as cluster:
        t0 = time.monotonic()
        remote = run_jobs(work, scheduler=cluster.scheduler_address)
        dask_s = time.monotonic() - t0
    same = [(a.outcome, a.sim_time) for a in local] == [(b.outcome, b.sim_time) for b in remote]
    cores = os.cpu_count() or 1
    for what, wall in ((f"--jobs {jobs}", pool_s), (f"Dask, {jobs} one-thread workers", dask_s)):
        rate = 60 * len(work) / wall
        print(f"{len(work)} arenas (deliver) {what}: {wall:.1f} s, {rate:.0f} arenas/min "
              f"({rate / cores:.0f} per core; target 300/min: ratio {rate / 300:.2f})")
    print(f"Dask / --jobs wall {dask_s / pool_s:.2f} (target <= 1.2); results {'equal' if same else 'DIFFER'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
