"""One part of an evaluation run, alone and repeatable, for instruction counts that a loaded
host does not move (``valgrind --tool=callgrind``) or for thread CPU compared in turn.

    python bench/eval_parts.py record bench/arenas/gen-1-0002.toml /tmp/rec.pkl
    python bench/eval_parts.py replay motion /tmp/rec.pkl      # motion's node on its inputs
    python bench/eval_parts.py replay vision /tmp/rec.pkl      # vision's (or organization's)
    python bench/eval_parts.py replay sim /tmp/rec.pkl         # simulator: publish + physics
    python bench/eval_parts.py whole 4                         # a warm-up arena, then 4
    python bench/eval_parts.py setup 8                         # only the set-up of 8 runs

``record`` runs one deliver run in-process and keeps, per tick, the inputs of motion, vision
and organization and the simulator's commands. ``replay`` feeds them again (a service: into
its node on an in-process bus; sim: the commands into the world, each tick published and
stepped as the in-process system does) and prints the best thread CPU per tick of ``--repeat`` passes. ``whole N`` runs
a warm-up arena and then the first N arenas of ``bench/arenas`` with deliver; ``setup N``
only builds their in-process systems (what a run does before its first tick), after a warm-up.

Instructions per tick (or per arena) are the difference of two runs under callgrind, with
``--ticks 0`` and without (``whole 0`` and ``whole N``), so that imports and set-up cancel:

    valgrind --tool=callgrind --callgrind-out-file=/dev/null \\
        .venv/bin/python bench/eval_parts.py replay motion /tmp/rec.pkl --ticks 0
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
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


def _service_pass(name: str, rec: dict, ticks: int):
    """Replay ``name``'s recorded tick inputs into its node on an in-process bus (the
    organization with the run's goal and parameters, as the run started it)."""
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

    def run() -> None:
        for tick, msgs in rec[name][:ticks]:
            fire(tick, msgs)

    return run


def _sim_pass(rec: dict, ticks: int, dt: float = 0.045):
    from nad.services.runtime.local import SIM, LocalBus, LocalNode
    from nad.services.sim.node import SimNode
    from nad.services.sim.settings import SimSettings
    from nad.sim.world import World

    world, bus = World.from_scenario(rec["scenario"], None), LocalBus()
    settings = SimSettings.from_argv(["--scenario", rec["scenario"], "--tick", str(dt)])
    sim = SimNode(LocalNode(bus, SIM), world, settings)  # type: ignore[arg-type]

    def run() -> None:
        previous = None
        for commands in rec["cmds"][:ticks]:
            stamp = sim.stamp()
            sim.publish()
            world.step(commands, dt)
            sim.tick += 1
            if previous is not None:
                bus.forget_before(previous)
            previous = stamp

    return run


def replay(part: str, path: Path, ticks: int | None, repeat: int) -> int:
    rec = pickle.loads(path.read_bytes())
    n = len(rec["cmds"]) if ticks is None else min(ticks, len(rec["cmds"]))
    best = None
    for _ in range(repeat):
        run = _sim_pass(rec, n) if part == "sim" else _service_pass(part, rec, n)
        t0 = time.thread_time()
        run()
        spent = time.thread_time() - t0
        best = spent if best is None else min(best, spent)
    assert best is not None
    if n == 0:
        print(f"{part}: no ticks (set-up only)")
    else:
        print(f"{part}: {n} ticks, best of {repeat}: {1e6 * best / n:.1f} us per tick")
    return 0


def whole(count: int) -> int:
    from nad.tools.evaluation.batch import expand_scenarios
    from nad.tools.evaluation.runner import run_one

    arenas = expand_scenarios([str(REPO / "bench" / "arenas")])
    run_one(arenas[10], "deliver")  # warm-up: a worker's first run pays for lazy set-up
    t0 = time.thread_time()
    for scenario in arenas[:count]:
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
    w = sub.add_parser("whole", help="a warm-up arena, then the first N of bench/arenas")
    w.add_argument("count", type=int)
    su = sub.add_parser("setup", help="a warm-up arena, then only the set-up of N runs")
    su.add_argument("count", type=int)
    args = p.parse_args()
    if args.what == "record":
        return record(args.scenario, args.out)
    if args.what == "replay":
        if args.repeat < 1 or (args.ticks is not None and args.ticks < 0):
            p.error("--repeat must be >= 1 and --ticks >= 0")
        return replay(args.part, args.recording, args.ticks, args.repeat)
    if args.count < 0:
        p.error("count must be >= 0")
    return (whole if args.what == "whole" else setup)(args.count)


if __name__ == "__main__":
    sys.exit(main())
