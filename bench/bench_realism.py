"""Evaluation by realism profile: the same arenas and goals under ideal, webcam and harsh.

    python bench/bench_realism.py                          # 10 random:N arenas per goal, 2 processes
    python bench/bench_realism.py --count 20 --seed 5 --out runs/bench-realism
    python bench/bench_realism.py --arenas bench/arenas --profiles ideal,webcam --goals deliver

Every run is a ``nad eval`` run (tools/evaluation: in-process, lockstep, judged by the ground
truth) with ``--realism PROFILE``; a profile's ranges are drawn from each arena's seed, so a
profile sees the same draw on an arena every time. Prints per goal and profile the successes,
false successes (the organization said reached, the truth says no), reported failures,
timeouts and errors side by side, then each success rate and false-success count against the
targets of issue 21 (ideal >= 0.98, webcam >= 0.95, harsh >= 0.85, no false success) with the
ratio, and the runs that did not succeed. ``--out`` also writes results.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from nad.tools.evaluation.batch import Job, expand_scenarios, run_jobs, summarize

REPO = Path(__file__).resolve().parents[1]

TARGETS = {"ideal": 0.98, "webcam": 0.95, "harsh": 0.85}  # success rate, issue 21's acceptance
COLUMNS = ("success", "false_success", "failed", "timeout", "error")
HEADS = ("success", "false success", "reported failure", "timeout", "error")


def _label(profile: str) -> str:
    """A shipped name as it is, a profile file by its stem."""
    return Path(profile).stem if profile.endswith(".toml") else profile


def _progress(label: str):
    def show(result, done: int, total: int) -> None:
        print(
            f"  [{label} {done}/{total}] {Path(result.scenario).stem} {result.outcome}",
            file=sys.stderr,
            flush=True,
        )

    return show


def main() -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--profiles", default="ideal,webcam,harsh", help="comma-separated profiles (names or paths)"
    )
    p.add_argument("--goals", default="deliver,push")
    p.add_argument("--count", type=int, default=10, help="random:N arenas per goal (default 10)")
    p.add_argument("--seed", type=int, default=5, help="seed of the random arenas (default 5)")
    p.add_argument("--arenas", help="a folder, list or shipped names instead of random:COUNT")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument(
        "--timeout", type=float, default=180.0, metavar="S", help="simulated seconds per run"
    )
    p.add_argument("--out", type=Path, help="write results.json here")
    args = p.parse_args()
    from nad.sim.realism.spec import RealismError, load_realism

    profiles = [x for x in args.profiles.split(",") if x]
    try:
        for name in profiles:
            load_realism(name)
    except RealismError as err:
        print(f"bench_realism: --profiles: {err}", file=sys.stderr)
        return 2
    goals = [g for g in args.goals.split(",") if g]
    rows, runs = [], []
    t_all = time.monotonic()
    with tempfile.TemporaryDirectory() as tmp:
        source = args.arenas or f"random:{args.count}"
        scenarios = expand_scenarios([source], seed=args.seed, generated_dir=Path(tmp))
        for goal in goals:
            for profile in profiles:
                t0 = time.monotonic()
                jobs = [Job(s, goal, {}, None, args.timeout, profile) for s in scenarios]
                results = run_jobs(jobs, args.jobs, None, _progress(f"{goal} {_label(profile)}"))
                s = summarize(results)
                rows.append((goal, _label(profile), s, time.monotonic() - t0))
                runs += [{"goal": goal, "profile": _label(profile), **r.as_row()} for r in results]
    arenas = args.arenas or f"random:{args.count} --seed {args.seed}"
    print(
        f"\nrealism profiles on {arenas} ({len(scenarios)} arenas), timeout {args.timeout:g} s, "
        f"{args.jobs} process(es), {time.monotonic() - t_all:.0f} s wall\n"
    )
    print(f"| goal | profile | {' | '.join(HEADS)} | median time to goal |")
    print("|" + "---|" * (len(HEADS) + 3))
    for goal, profile, s, _ in rows:
        cells = " | ".join(str(s.counts[c]) for c in COLUMNS)
        median = f"{s.median_time:.1f} s" if s.median_time is not None else "-"
        print(f"| {goal} | {profile} | {cells} | {median} |")
    print()
    for goal, profile, s, wall in rows:
        target = TARGETS.get(profile)
        line = f"  {goal:8s} {profile:8s} success rate {s.success_rate:5.3f}"
        if target is not None:
            line += f"  target >= {target:.2f}  ratio {s.success_rate / target:.2f}"
        line += f"; false successes {s.counts['false_success']} (target 0); {wall:.0f} s wall"
        print(line)
    bad = [r for r in runs if r["outcome"] != "success"]
    if bad:
        print("\nruns that did not succeed")
        for r in bad:
            print(
                f"  {r['goal']:8s} {r['profile']:8s} {Path(r['scenario']).stem:14s} {r['outcome']:14s} "
                f"{str(r['reason']).splitlines()[0][:100] if r['reason'] else ''}"
            )
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        doc = {
            "arenas": arenas,
            "timeout": args.timeout,
            "table": [
                {"goal": g, "profile": pr, "counts": s.counts, "success_rate": s.success_rate}
                for g, pr, s, _ in rows
            ],
            "runs": runs,
        }
        (args.out / "results.json").write_text(json.dumps(doc, indent=1, default=str))
        print(f"\nwrote {args.out / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
