"""Where the wall time of a lockstep run goes: start-up, ticks, shut-down, and per tick each service.

    python bench/bench_lockstep.py            # task 1A, 3 runs
    python bench/bench_lockstep.py --runs 1
    python bench/bench_lockstep.py --compile-first  # write the bytecode cache first (see below)

Runs ``nad run`` (lockstep, separate processes, recording on) and watches ``nad/clock`` from a bare
Zenoh session of its own: start-up = launch to the first tick, ticks = first to last tick,
shut-down = last tick to exit. Per tick, from the ``tick time`` line each ticking node logs on
close (services/runtime/ticker.py): its compute (inside its tick handler; the simulator's render,
physics and publishing) and, for the simulator, the wait for the tick's commands, i.e. the whole
loop sim -> vision -> organization -> motion -> sim. The wait minus the compute of the services on
that loop is the bus: the hops and hand-offs. Target: the whole run in <= 2.0 s of wall time.

Start-up depends on Python's bytecode cache: where it cannot be written (PYTHONDONTWRITEBYTECODE,
a read-only tree), each of the run's processes compiles the project's modules it imports, a few
tenths of a second of CPU on two cores. The first line says how many modules are uncached.
"""

from __future__ import annotations

import argparse
import compileall
import importlib.util
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from nad.services.runtime import BusSettings, Node
from nad.services.runtime.ticker import tick_times
from nad.tools.launch.processes import free_port
from nad.tools.launch.run_cli import add_composed_argument

REPO = Path(__file__).resolve().parents[1]

TARGET_S = 2.0
PACKAGES = (
    "services",
    "bus_schemas",
    "sim",
    "tools",
)  # the project's sources every process imports from
LOOP = ("vision", "organization", "motion")  # the services between a tick's clock and its commands
TASK = ["--scenario", "task1a", "--goal", "deliver", "--object", "green", "--ground", "lightblue"]


def nad_run_argv(out: str, *args: str) -> list[str]:
    """``nad run ARGS --out OUT --no-plots`` (of this checkout)."""
    return [sys.executable, "-m", "nad.tools.nad", "run", *args, "--out", out, "--no-plots"]


def one_run(extra: tuple[str, ...] = ()) -> dict[str, float | dict]:
    port = free_port()
    clock: list[float] = []
    with tempfile.TemporaryDirectory() as out:
        used0 = _children_cpu()
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            nad_run_argv(out, *TASK, "--log-level", "info", "--port", str(port), *extra),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=REPO,
        )
        watcher = threading.Thread(target=_watch_clock, args=(port, clock, proc), daemon=True)
        watcher.start()
        output = proc.communicate()[0]
        t_end = time.perf_counter()
        cpu = _children_cpu() - used0  # nad run and every process it started (each waited for)
        watcher.join(timeout=2)
        if proc.returncode != 0:
            raise SystemExit(f"nad run failed ({proc.returncode}):\n{output[-3000:]}")
        split = {name: tick_times(_log_of(Path(out) / "logs", name)) for name in ("sim", *LOOP)}
    if not clock:
        raise SystemExit("no nad/clock seen")
    return {
        "wall": t_end - t0,
        "startup": clock[0] - t0,
        "ticks_s": clock[-1] - clock[0],
        "shutdown": t_end - clock[-1],
        "ticks": len(clock),
        "split": split,
        "cpu": cpu,
    }


def _children_cpu() -> float:
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    return used.ru_utime + used.ru_stime


def _log_of(logs: Path, name: str) -> str:
    """A service's log lines: its own file, or in a composed run (nad-robot) its lines in
    world.log (the simulator joined it) or robot.log."""
    own = logs / f"{name}.log"
    if own.exists():
        return own.read_text()
    composed = next(p for p in (logs / "world.log", logs / "robot.log") if p.exists())
    return "\n".join(line for line in composed.read_text().splitlines() if f" {name}: " in line)


def _watch_clock(port: int, arrivals: list[float], proc: subprocess.Popen) -> None:
    """Arrival time of every nad/clock sample, taken in Zenoh's callback (a client of the run's
    router, once it is up)."""
    node = Node(
        "bench",
        settings=BusSettings(connect=(f"tcp/127.0.0.1:{port}",)),
        alive=False,
        bus_log=False,
    )
    while node.session is None and proc.poll() is None:
        try:
            node.open()
        except Exception:  # the router is not up yet
            time.sleep(0.01)
    if node.session is None:
        return
    node.subscribe_callback("nad/clock", lambda _sample: arrivals.append(time.perf_counter()))
    proc.wait()
    node.close()


def report(runs: list[dict], composed: str | bool | None = None) -> None:
    best = min(runs, key=lambda r: r["wall"])
    walls = ", ".join(f"{r['wall']:.2f}" for r in runs)
    what = f" composed ({composed if isinstance(composed, str) else 'robot'})" if composed else ""
    print(
        f"task 1A lockstep{what}, {len(runs)} run(s): wall {walls} s; best {best['wall']:.2f} s "
        f"(target {TARGET_S:.1f} s: ratio {best['wall'] / TARGET_S:.2f})"
    )
    print(
        f"  best run: start-up {best['startup']:.2f} s (launch -> first tick), ticks {best['ticks_s']:.2f} s "
        f"({best['ticks']} ticks), shut-down {best['shutdown']:.2f} s (last tick -> exit)"
    )
    cpus = ", ".join(f"{r['cpu']:.2f}" for r in runs)
    cores = os.cpu_count() or 1
    print(
        f"  CPU time of the whole run (every process; the load moves it least): {cpus} s; on {cores} "
        f"cores at least {min(r['cpu'] for r in runs) / cores:.2f} s of wall (ratio to target "
        f"{min(r['cpu'] for r in runs) / cores / TARGET_S:.2f})"
    )
    split = best["split"]
    if not split["sim"]:
        print("  per tick: no 'tick time' lines in the logs (a version of nad without them)")
        return
    n = split["sim"]["ticks"]
    per = {name: split[name]["compute_ms"] / split[name]["ticks"] for name in split if split[name]}
    loop = split["sim"]["wait_ms"] / n
    bus = loop - sum(per.get(name, 0.0) for name in LOOP)
    tick = per["sim"] + loop
    print(
        f"  per tick {tick:.2f} ms: sim {per['sim']:.2f} (render, physics, publish) + loop {loop:.2f} "
        f"= vision {per.get('vision', 0):.2f} + organization {per.get('organization', 0):.2f} + "
        f"motion {per.get('motion', 0):.2f} compute + bus {bus:.2f} "
        + (
            "(in-memory hand-offs)"
            if composed == "world"
            else "(2 hops, in-memory hand-offs)"
            if composed
            else "(4 hops and hand-offs)"
        )
    )


def uncached_modules() -> tuple[int, int]:
    """(modules without an up-to-date bytecode cache, all modules) of the project's sources."""
    sources = [src for d in PACKAGES for src in (REPO / d).rglob("*.py")]
    stale = 0
    for src in sources:
        pyc = Path(importlib.util.cache_from_source(str(src)))
        stale += not pyc.exists() or pyc.stat().st_mtime < src.stat().st_mtime
    return stale, len(sources)


def bytecode_line() -> str:
    stale, total = uncached_modules()
    if not stale:
        return f"bytecode cache: all {total} of the project's modules cached"
    why = " (PYTHONDONTWRITEBYTECODE is set)" if os.environ.get("PYTHONDONTWRITEBYTECODE") else ""
    return (
        f"bytecode cache: {stale} of {total} of the project's modules uncached{why}: every process "
        f"compiles the ones it imports at start; --compile-first writes the cache, as a first run does "
        f"where Python may write it"
    )


COMPILE_FIRST_HELP = (
    "write the project's bytecode cache before the runs, as a first run does where Python may "
    "write it (PYTHONDONTWRITEBYTECODE makes every process compile its imports)"
)


def prepare_bytecode(compile_first: bool) -> None:
    """With ``--compile-first`` write the bytecode cache of the project's sources (compileall);
    then print how much of it is cached."""
    if compile_first:
        for d in PACKAGES:
            compileall.compile_dir(REPO / d, quiet=1)
    print(bytecode_line())


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--compile-first", action="store_true", help=COMPILE_FIRST_HELP)
    parser.add_argument(
        "--low-latency",
        action="store_true",
        help="nad run --low-latency: the CPUs held out of deep idle states",
    )
    add_composed_argument(
        parser,
        "nad run --composed SET: organization, vision and motion in one process (robot), "
        "and the simulator with them (world)",
    )
    args = parser.parse_args()
    prepare_bytecode(args.compile_first)
    extra = (("--low-latency",) if args.low_latency else ()) + (
        ("--composed", args.composed) if args.composed else ()
    )
    report([one_run(extra) for _ in range(args.runs)], composed=args.composed)


if __name__ == "__main__":
    main()
