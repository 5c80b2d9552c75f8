"""One part of an evaluation run, alone and repeatable, for instruction counts that a loaded
host does not move (``valgrind --tool=callgrind``) or for thread CPU compared in turn.

    python bench/eval_parts.py record bench/arenas/gen-1-0002.toml /tmp/rec.pkl
    python bench/eval_parts.py replay motion /tmp/rec.pkl      # motion's node on its inputs
    python bench/eval_parts.py replay vision /tmp/rec.pkl      # vision's (or organization's)
    python bench/eval_parts.py replay sim /tmp/rec.pkl         # simulator: publish + physics
    python bench/eval_parts.py whole 4                         # a warm-up arena, then 4
    python bench/eval_parts.py setup 8                         # only the set-up of 8 runs
    python bench/eval_parts.py turns /tmp/rec.pkl              # every part, then the whole run
    python bench/eval_parts.py replay sim /tmp/rec.pkl --evict 8   # caches evicted between ticks

``record`` runs one deliver run in-process and keeps, per tick, the inputs of motion, vision
and organization and the simulator's commands. ``replay`` feeds them again (a service: into
its node on an in-process bus; sim: the commands into the world, each tick published and
stepped as the in-process system does) and prints the best thread CPU per tick of ``--repeat`` passes. ``whole N`` runs
a warm-up arena and then the first N arenas of ``bench/arenas`` with deliver; ``setup N``
only builds their in-process systems (what a run does before its first tick), after a warm-up;
``whole N --arena PATH`` runs that arena N times instead. ``turns`` replays every part and then
runs the recorded arena whole, in turn (best of ``--repeat``), and prints the whole run's thread
CPU per tick against the parts' sum. ``--evict MB`` (``replay``, ``turns``) writes MB of memory
between two ticks, outside the part's timed calls: what the other parts of a run do to the
caches (and TLB) a part finds at its next tick.

Instructions per tick (or per arena) are the difference of two runs under callgrind, with
``--ticks 0`` and without (``whole 0`` and ``whole N``), so that imports and set-up cancel:

    valgrind --tool=callgrind --callgrind-out-file=/dev/null \\
        .venv/bin/python bench/eval_parts.py replay motion /tmp/rec.pkl --ticks 0
"""

from __future__ import annotations

import argparse
import functools
import pickle
import sys
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


# the services whose tick inputs ``record`` keeps and ``replay`` feeds again
SERVICES = ("motion", "vision", "organization")


def record(scenario: str, out: Path) -> int:
    from nad.tools.evaluation import inprocess
    from nad.tools.evaluation.runner import run_one

    rec: dict = {"scenario": scenario, "cmds": [], **{name: [] for name in SERVICES}}
    step = inprocess.InProcessSystem.step

    def recorded(system: inprocess.InProcessSystem) -> None:
        for name in SERVICES:
            node = system.nodes[name]
            fn = node.tick_fn
            if fn is not None and not getattr(fn, "recording", False):

                def wrapped(tick, msgs, fn=fn, name=name):
                    rec[name].append((tick, {k: _picklable(m) for k, m in msgs.items()}))
                    return fn(tick, msgs)

                wrapped.recording = True  # type: ignore[attr-defined]
                node.tick_fn = wrapped
        step(system)
        rec["cmds"].append(dict(system.sim.commands_of))

    inprocess.InProcessSystem.step = recorded  # type: ignore[method-assign]
    try:
        result = run_one(scenario, "deliver")
    finally:
        inprocess.InProcessSystem.step = step  # type: ignore[method-assign]
    out.write_bytes(pickle.dumps(rec))
    print(f"{scenario}: {result.outcome}, {len(rec['cmds'])} ticks -> {out}")
    return 0


def _picklable(msg):
    """``msg`` with a frame's pixels as bytes (the simulator hands a memoryview of its frame)."""
    import msgspec

    if isinstance(getattr(msg, "data", None), memoryview):
        return msgspec.structs.replace(msg, data=bytes(msg.data))
    return msg


def _service_pass(name: str, rec: dict, ticks: int) -> list[Callable[[], None]]:
    """Per tick, a call that fires ``name``'s node with its recorded tick inputs, on an
    in-process bus (the organization with the run's goal and parameters, as the run started it)."""
    import importlib

    from nad.services.runtime.local import LocalBus, LocalNode
    from nad.tools.evaluation.inprocess import _organization_argv, service_settings
    from nad.tools.evaluation.runner import params_the_goal_takes, scenario_params

    module = importlib.import_module(f"nad.services.{name}.node")
    argv: list[str] = []
    if name == "organization":
        params = params_the_goal_takes(scenario_params(rec["scenario"]), "deliver")
        argv = _organization_argv(None, None, "deliver", params)
    node = LocalNode(LocalBus(), name)
    module.build(node, service_settings(name, module, argv))
    fire = node.tick_fn
    assert fire is not None

    return [functools.partial(fire, tick, msgs) for tick, msgs in rec[name][:ticks]]


def _sim_pass(rec: dict, ticks: int, dt: float = 0.045) -> list[Callable[[], None]]:
    """Per tick, a call that publishes the simulator's tick and steps the world with the
    recorded commands, as the in-process system does."""
    from nad.services.runtime.local import SIM, LocalBus, LocalNode
    from nad.services.sim.node import SimNode
    from nad.services.sim.settings import SimSettings
    from nad.sim.world import World

    world, bus = World.from_scenario(rec["scenario"], None), LocalBus()
    settings = SimSettings.from_argv(["--scenario", rec["scenario"], "--tick", str(dt)])
    sim = SimNode(LocalNode(bus, SIM), world, settings)  # type: ignore[arg-type]

    previous: list[int] = []  # the last tick's stamp (none before the first)

    def tick(commands) -> None:
        stamp = sim.stamp()
        sim.publish()
        world.step(commands, dt)
        sim.tick += 1
        if previous:
            bus.forget_before(previous.pop())
        previous.append(stamp)

    return [functools.partial(tick, commands) for commands in rec["cmds"][:ticks]]


def _timed_pass(calls: list[Callable[[], None]], evict_mb: float) -> float:
    """This thread's CPU time in ``calls``; ``evict_mb`` > 0: that much memory written before
    each call, outside the time taken."""
    if evict_mb <= 0:
        t0 = time.thread_time()
        for call in calls:
            call()
        return time.thread_time() - t0
    import numpy as np

    other = np.zeros(max(1, int(evict_mb * 2**20) // 8))
    spent = 0.0
    for call in calls:
        other += 1.0  # every cache line of it written: the part's own lines evicted
        t0 = time.thread_time()
        call()
        spent += time.thread_time() - t0
    return spent


def _part_pass(part: str, rec: dict, n: int) -> list[Callable[[], None]]:
    return _sim_pass(rec, n) if part == "sim" else _service_pass(part, rec, n)


def replay(part: str, path: Path, ticks: int | None, repeat: int, evict_mb: float) -> int:
    rec = pickle.loads(path.read_bytes())
    n = len(rec["cmds"]) if ticks is None else min(ticks, len(rec["cmds"]))
    best = min(_timed_pass(_part_pass(part, rec, n), evict_mb) for _ in range(repeat))
    if n == 0:
        print(f"{part}: no ticks (set-up only)")
    else:
        evicted = f", {evict_mb:g} MB written between ticks" if evict_mb > 0 else ""
        print(f"{part}: {n} ticks, best of {repeat}{evicted}: {1e6 * best / n:.1f} us per tick")
    return 0


def turns(path: Path, repeat: int, evict_mb: float) -> int:
    """Each part replayed, then the recorded arena run whole, in turn: thread CPU per tick
    (best of ``repeat``) of each, and the whole run's against the parts' sum."""
    from nad.tools.evaluation.runner import run_one

    rec = pickle.loads(path.read_bytes())
    n = len(rec["cmds"])
    parts = ("sim", *SERVICES)
    best = dict.fromkeys((*parts, "whole"), float("inf"))
    run_one(rec["scenario"], "deliver")  # warm-up, as ``whole``
    for _ in range(repeat):
        for part in parts:
            best[part] = min(best[part], _timed_pass(_part_pass(part, rec, n), evict_mb))
        t0 = time.thread_time()
        run_one(rec["scenario"], "deliver")
        best["whole"] = min(best["whole"], time.thread_time() - t0)
    summed = sum(best[p] for p in parts)
    print(", ".join(f"{k} {1e6 * v / n:.0f}" for k, v in best.items()) + " us per tick")
    print(
        f"the parts' sum {1e6 * summed / n:.0f} us per tick; whole / sum {best['whole'] / summed:.2f}"
        + (f" ({evict_mb:g} MB written between the parts' ticks)" if evict_mb > 0 else "")
    )
    return 0


def whole(count: int, arena: str | None = None) -> int:
    from nad.tools.evaluation.batch import expand_scenarios
    from nad.tools.evaluation.runner import run_one

    arenas = expand_scenarios([str(REPO / "bench" / "arenas")])
    run_one(arenas[10], "deliver")  # warm-up: a worker's first run pays for lazy set-up
    t0 = time.thread_time()
    for scenario in arenas[:count] if arena is None else [arena] * count:
        run_one(scenario, "deliver")
    if count:
        print(f"{count} arenas: {(time.thread_time() - t0) / count:.3f} CPU s per arena")
    return 0


def setup(count: int) -> int:
    from nad.tools.evaluation.batch import expand_scenarios
    from nad.tools.evaluation.inprocess import InProcessSystem
    from nad.tools.evaluation.runner import params_the_goal_takes, run_one, scenario_params

    arenas = expand_scenarios([str(REPO / "bench" / "arenas")])
    run_one(arenas[10], "deliver")  # warm-up, as ``whole``
    t0 = time.thread_time()
    for scenario in arenas[:count]:
        params = params_the_goal_takes(scenario_params(scenario), "deliver")
        InProcessSystem(scenario, "deliver", params)
    if count:
        print(f"{count} set-ups: {1e3 * (time.thread_time() - t0) / count:.1f} CPU ms each")
    return 0


def main() -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = p.add_subparsers(dest="what", required=True)
    r = sub.add_parser("record", help="one deliver run's motion inputs and commands")
    r.add_argument("scenario")
    r.add_argument("out", type=Path)
    rp = sub.add_parser("replay", help="feed a recording to motion or the simulator")
    rp.add_argument("part", choices=(*SERVICES, "sim"))
    rp.add_argument("recording", type=Path)
    rp.add_argument("--ticks", type=int, help="only the first N ticks (default: all)")
    rp.add_argument("--repeat", type=int, default=1, help="passes; the best is printed")
    t = sub.add_parser("turns", help="every part replayed, then the recorded arena whole")
    t.add_argument("recording", type=Path)
    t.add_argument("--repeat", type=int, default=3, help="rounds; the best of each is printed")
    for q in (rp, t):
        q.add_argument(
            "--evict",
            type=float,
            default=0.0,
            metavar="MB",
            help="write MB of memory between a part's ticks, outside its timed calls (default 0)",
        )
    w = sub.add_parser("whole", help="a warm-up arena, then the first N of bench/arenas")
    w.add_argument("count", type=int)
    w.add_argument("--arena", help="run this scenario N times instead")
    su = sub.add_parser("setup", help="a warm-up arena, then only the set-up of N runs")
    su.add_argument("count", type=int)
    args = p.parse_args()
    if args.what == "record":
        return record(args.scenario, args.out)
    if args.what in ("replay", "turns"):
        if args.repeat < 1 or args.evict < 0 or (getattr(args, "ticks", None) or 0) < 0:
            p.error("--repeat must be >= 1, --ticks and --evict >= 0")
        if args.what == "turns":
            return turns(args.recording, args.repeat, args.evict)
        return replay(args.part, args.recording, args.ticks, args.repeat, args.evict)
    if args.count < 0:
        p.error("count must be >= 0")
    if args.what == "whole":
        return whole(args.count, args.arena)
    return setup(args.count)


if __name__ == "__main__":
    sys.exit(main())
