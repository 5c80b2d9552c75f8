"""How many robots one machine runs: ``nad run`` with 1, 2, 3, ... robots, each its own task 1A
in its own walled cell of one arena, all processes real (router, recorder, simulator, and an
organization, vision and motion per robot, or with ``--composed`` one nad-robot per robot).

Prints, measured in one go:
  * lockstep: simulated / wall time per robot count; the figure is the most robots still at
    >= 1x real time (floor 1 robot, target 4), with the wall time per tick and per robot;
  * real time at 22 Hz (``--rate 1``): the most robots for which the simulator kept its 45 ms
    ticks (>= 97 % of real time), every robot's wheel command came within its tick (p99 of
    clock -> cmd/wheels < 45 ms, seen by the bench on the bus) and no service dropped input;
  * where the time goes: CPU seconds per simulated second of every kind of process (from
    /proc, between the first and the last tick the bench saw), and its slope per added robot.

    python bench/bench_multi.py [--max-robots 8] [--seconds 20]
    python bench/bench_multi.py --composed world --counts 1,4,8,12 --seconds 10
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nad.bus_schemas import Clock, WheelCommand, decode
from nad.services.runtime import BusSettings, Node
from nad.tools.launch.processes import free_port, wait_listening
from nad.tools.launch.run_cli import add_composed_argument

CELL = 1.1  # m: a cell per robot, walls between
CELL_DEPTH = 1.0
COLUMNS = 8  # cells per row
KINDS = ("sim", "organization", "vision", "motion", "composed", "recorder", "router", "run")
TICK_S = 0.045
TARGET = 12  # robots at >= 1x real time in lockstep on 2 cores: what the issue asks
CLK = os.sysconf("SC_CLK_TCK")
PAGE = os.sysconf("SC_PAGE_SIZE")


def scenario(n: int) -> str:
    """N task-1A cells in rows of at most COLUMNS (the arena is at most 10 m a side), walls
    between; odd cells green -> lightblue, even ones blue -> lightyellow."""
    cols = min(n, COLUMNS)
    rows = -(-n // cols)
    parts = [
        f'name = "bench{n}"\nseed = 7\n[arena]\nwidth = {CELL * cols:.2f}\n'
        f"depth = {CELL_DEPTH * rows:.2f}\n[camera]\ntilt = 0.45\n"
    ]
    for i in range(n):
        ox, oy = CELL * (i % cols), CELL_DEPTH * (i // cols)
        brick, patch = ("green", "lightblue") if i % 2 == 0 else ("blue", "lightyellow")
        parts.append(
            f'[[robots]]\nname = "r{i + 1}"\nx = {ox + 0.2:.3f}\ny = {oy + 0.25:.3f}\narm = 1.0\n'
            f'task = {{ goal = "deliver", params = {{ object = "{brick}", ground = "{patch}" }} }}\n'
            f'[[bricks]]\nname = "b{i + 1}"\ncolor = "{brick}"\nx = {ox + 0.58:.3f}\n'
            f"y = {oy + 0.32:.3f}\n"
            f'[[patches]]\nname = "p{i + 1}"\ncolor = "{patch}"\n'
            f"rect = [{ox + 0.65:.3f}, {oy + 0.65:.3f}, {ox + 0.90:.3f}, {oy + 0.90:.3f}]\n"
        )
        if i % cols:
            parts.append(
                f'[[obstacles]]\nname = "wall{i}"\nshape = "box"\nx = {ox:.3f}\n'
                f"y = {oy + 0.5:.3f}\nlength = 0.98\nwidth = 0.02\ntheta = 1.5708\n"
            )
    for j in range(1, rows):  # a wall between two rows of cells: two boxes per cell (<= 1 m each)
        for k in range(2 * cols):
            parts.append(
                f'[[obstacles]]\nname = "row{j}-{k}"\nshape = "box"\n'
                f"x = {CELL * (k + 0.5) / 2:.3f}\ny = {CELL_DEPTH * j:.3f}\n"
                f"length = {CELL / 2 + 0.01:.3f}\nwidth = 0.02\ntheta = 0.0\n"
            )
    return "".join(parts)


def _descendants(root: int) -> dict[int, tuple[str, float, float]]:
    """pid -> (kind, CPU seconds so far, resident MB) of ``root`` and every process under it."""
    parent, info = {}, {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            cmd = (
                Path(f"/proc/{entry}/cmdline")
                .read_bytes()
                .replace(b"\0", b" ")
                .decode(errors="replace")
            )
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        parent[int(entry)] = int(fields[1])
        rss_mb = int(fields[21]) * PAGE / 2**20
        info[int(entry)] = (cmd, (int(fields[11]) + int(fields[12])) / CLK, rss_mb)
    out = {}
    for pid, (cmd, cpu, rss) in info.items():
        p = pid
        while p not in (0, 1, root) and p in parent:
            p = parent[p]
        if p == root:
            kind = (
                "run"
                if pid == root
                else next((k for k in KINDS if f"nad.services.{k}" in cmd), "run")
            )
            out[pid] = (kind, cpu, rss)
    return out


class _Watch:
    """The bench's own view of a run on its bus: when each clock tick and each robot's wheel
    command for it arrived (wall time), and the processes' CPU at the first and the last tick."""

    def __init__(self, robots: list[str]):
        self.clock: dict[int, float] = {}  # stamp -> arrival
        self.ticks: list[tuple[int, float]] = []  # (tick, arrival)
        self.wheels: dict[str, dict[int, float]] = {r: {} for r in robots}

    # Zenoh's callbacks, on its own thread: the arrival time is the sample's, not a poll's
    def on_clock(self, sample) -> None:
        now = time.monotonic()
        msg = decode(Clock, sample.payload.to_bytes())
        self.clock[msg.header.stamp] = now
        self.ticks.append((msg.tick, now))

    def on_wheels(self, robot: str):
        def handle(sample) -> None:
            now = time.monotonic()
            self.wheels[robot].setdefault(
                decode(WheelCommand, sample.payload.to_bytes()).header.stamp, now
            )

        return handle

    def latencies_ms(self) -> list[float]:
        """Clock of a tick -> that tick's wheel command, every robot, every tick both arrived."""
        return sorted(
            1e3 * (t - self.clock[stamp])
            for per in self.wheels.values()
            for stamp, t in per.items()
            if stamp in self.clock
        )


def run(
    n: int,
    seconds: float,
    realtime: bool,
    work: Path,
    composed: str | None = None,
    world_processes: int = 1,
) -> dict:
    """One ``nad run`` of n robots, measured from 10 % to 90 % of its ticks (start-up and
    shutdown left out): speed, per-tick wall time, clock -> wheels latency, CPU per kind."""
    path = work / f"bench{n}.toml"
    path.write_text(scenario(n))
    port = free_port()
    argv = [
        sys.executable,
        "-m",
        "nad.tools.nad",
        "run",
        "--scenario",
        str(path),
        "--timeout",
        str(seconds),
        "--no-plots",
        "--out",
        str(work / f"run{n}{'rt' if realtime else ''}"),
        "--wall-timeout",
        "600",
        "--port",
        str(port),
        *(["--rate", "1"] if realtime else []),
        *(["--composed", composed] if composed else []),
        *(
            ["--world-processes", str(min(world_processes, n))]
            if world_processes > 1 and n > 1
            else []
        ),
    ]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    robots = [f"r{i + 1}" for i in range(n)]
    watch = _Watch(robots)
    first: dict[int, tuple[str, float, float]] | None = None
    last: dict[int, tuple[str, float, float]] = {}
    first_tick = last_tick = None
    last_tick_seen = -1
    total = round(seconds / TICK_S)
    node = None
    try:
        if not wait_listening(port, 30):
            raise RuntimeError(f"nad run with {n} robots: no router on port {port}")
        node = Node(
            "bench",
            alive=False,
            bus_log=False,
            settings=BusSettings(connect=(f"tcp/127.0.0.1:{port}",)),
        ).open()
        node.subscribe_callback(node.key("clock"), watch.on_clock)
        for r in robots:
            node.subscribe_callback(node.key("cmd/wheels", r), watch.on_wheels(r))
        while proc.poll() is None:
            time.sleep(0.05)
            if not watch.ticks:
                continue
            tick = watch.ticks[-1]
            # measure from 10 % to 90 % of the run: past the start, before anything ends
            if not 0.1 * total <= tick[0] <= 0.9 * total:
                continue
            snapshot = _descendants(proc.pid)
            if first is None:
                first, first_tick = snapshot, tick
            elif tick[0] > last_tick_seen:
                last, last_tick = snapshot, tick
            last_tick_seen = tick[0]
    finally:
        if node is not None:
            node.close()
        if proc.poll() is None:
            proc.kill()
    out = proc.stdout.read()
    if first is None or last_tick is None or last_tick[0] <= first_tick[0]:
        raise RuntimeError(f"nad run with {n} robots: too few ticks seen\n{out[-2000:]}")
    late = sum(int(m) for m in re.findall(r"^  \S+\s+\d+ / \d+ / \d+; (\d+)", out, flags=re.M))
    dropped = sum(
        int(a) + int(b) + int(c)
        for a, b, c in re.findall(r"^  \S+\s+(\d+) / (\d+) / (\d+);", out, flags=re.M)
    )
    ticks = last_tick[0] - first_tick[0]
    wall, sim = last_tick[1] - first_tick[1], ticks * TICK_S
    cpu, rss = dict.fromkeys(KINDS, 0.0), dict.fromkeys(KINDS, 0.0)
    for pid, (kind, used, resident) in last.items():
        cpu[kind] += used - first.get(pid, (kind, 0.0, 0.0))[1]
        rss[kind] += resident
    lat = watch.latencies_ms()
    p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else float("inf")
    return {
        "n": n,
        "wall": wall,
        "ticks": ticks,
        "sim": sim,
        "speed": sim / wall,
        "late": late,
        "dropped": dropped,
        "cpu": cpu,
        "rss": rss,
        "p99": p99,
        "p50": lat[len(lat) // 2] if lat else float("inf"),
    }


def _slope(xs: list[float], ys: list[float]) -> float:
    if len(xs) < 2:
        return float("nan")
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sum(
        (x - mx) ** 2 for x in xs
    )


def _arguments() -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--max-robots", type=int, default=8)
    ap.add_argument(
        "--counts",
        help="robot counts to run in lockstep, e.g. 1,4,8,12 (default 1, 2, ... --max-robots, "
        "until one falls below 1x real time)",
    )
    ap.add_argument(
        "--seconds", type=float, default=20.0, help="simulated seconds per run (default 20)"
    )
    add_composed_argument(
        ap,
        "nad run --composed SET: robot (default), each robot's organization, vision and "
        "motion in one process; world, the simulator and every robot's services in one process "
        "(lockstep only)",
    )
    ap.add_argument(
        "--world-processes",
        type=int,
        default=1,
        metavar="N",
        help="with --composed world: nad run --world-processes N, the robots spread over N "
        "processes (the simulator's and N-1 nad-robot; a run of fewer robots uses one each)",
    )
    ap.add_argument("--lockstep-only", action="store_true", help="skip the real-time runs")
    return ap.parse_args()


def _lockstep(args: argparse.Namespace, work: Path) -> list[dict]:
    counts = (
        [int(c) for c in args.counts.split(",")]
        if args.counts
        else list(range(1, args.max_robots + 1))
    )
    lock = []
    print(
        "\nlockstep        robots  wall/s  ticks  x real time  wall/tick ms  late  dropped  RSS MB"
    )
    for n in counts:
        r = run(n, args.seconds, False, work, args.composed, args.world_processes)
        lock.append(r)
        print(
            f"{'':15} {n:6d} {r['wall']:7.1f} {r['ticks']:6d} {r['speed']:12.2f} "
            f"{1e3 * r['wall'] / r['ticks']:13.1f} {r['late']:5d} {r['dropped']:8d} "
            f"{sum(r['rss'].values()):7.0f}",
            flush=True,
        )
        if r["speed"] < 1.0 and not args.counts:
            break
    return lock


def _real_time(args: argparse.Namespace, work: Path) -> list[dict]:
    rt: list[dict] = []
    if args.lockstep_only or args.composed == "world":
        print("\nreal time 22 Hz: not run" + (" (world runs in lockstep)" if args.composed else ""))
        return rt
    print(
        "\nreal time 22 Hz robots  wall/s  ticks  x real time  clock->wheels p50/p99 ms  dropped  kept up"
    )
    for n in range(1, args.max_robots + 1):
        r = run(n, args.seconds, True, work, args.composed)
        r["ok"] = r["speed"] >= 0.97 and r["p99"] < 1e3 * TICK_S and r["dropped"] == 0
        rt.append(r)
        print(
            f"{'':15} {n:6d} {r['wall']:7.1f} {r['ticks']:6d} {r['speed']:12.2f} "
            f"{r['p50']:12.1f} / {r['p99']:6.1f} {r['dropped']:12d}  {'yes' if r['ok'] else 'NO'}",
            flush=True,
        )
        if not r["ok"]:
            break
    return rt


def _where(lock: list[dict]) -> None:
    print("\nwhere the time goes (lockstep): CPU s per simulated s, by process kind")
    print("robots " + " ".join(f"{k:>12}" for k in KINDS) + "        total")
    for r in lock:
        per = {k: r["cpu"][k] / r["sim"] for k in KINDS}
        print(
            f"{r['n']:6d} "
            + " ".join(f"{per[k]:12.3f}" for k in KINDS)
            + f" {sum(per.values()):12.3f}"
        )
    # before the machine saturates (every run, if fewer than two were at >= 1x)
    linear = [r for r in lock if r["speed"] >= 1.0 and not r["late"]]
    which = "the runs at >= 1x with nothing late" if len(linear) >= 2 else "every run"
    linear = linear if len(linear) >= 2 else lock
    ns = [r["n"] for r in linear]
    slopes = {k: _slope(ns, [r["cpu"][k] / r["sim"] for r in linear]) for k in KINDS}
    print(
        "per robot "
        + " ".join(f"{slopes[k]:12.3f}" for k in KINDS)[3:]
        + f" {sum(slopes.values()):12.3f}   (slope over {which})"
    )
    busiest = max(slopes, key=lambda k: slopes[k])
    print(
        f"at that slope 2 idle cores hold {2 / sum(slopes.values()):.1f} robots at 1x in all; "
        f"the busiest kind ({busiest}, one process per robot or one for all) "
        f"{1 / slopes[busiest]:.1f} robots per core it runs on"
    )
    print("\nresident memory (RSS MB, at the last measured tick), by process kind")
    for r in lock:
        print(f"{r['n']:6d} " + " ".join(f"{r['rss'][k]:12.0f}" for k in KINDS))
    ns_all = [r["n"] for r in lock]
    mem = {k: _slope(ns_all, [r["rss"][k] for r in lock]) for k in KINDS}
    print(
        "per robot "
        + " ".join(f"{mem[k]:12.1f}" for k in KINDS)[3:]
        + f" {sum(mem.values()):12.1f}   MB per added robot (slope over every run)"
    )
    wall_slope = _slope(ns, [1e3 * r["wall"] / r["ticks"] for r in linear])
    print(
        f"wall time per tick grows by {wall_slope:.1f} ms per robot there (a tick has {1e3 * TICK_S:.0f} ms "
        "of real time); a lockstep run with late ticks waited out its lockstep timeout: not deterministic"
    )


def main() -> int:
    args = _arguments()
    what = {
        None: "",
        "robot": "; composed (one nad-robot per robot)",
        "world": "; composed world (the simulator and every robot in one nad-robot)",
    }[args.composed]
    print(
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start; each run "
        f"{args.seconds:.0f} s simulated, 45 ms ticks (22 Hz){what}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        lock = _lockstep(args, work)
        rt = _real_time(args, work)
    _where(lock)
    fig_lock = max((r["n"] for r in lock if r["speed"] >= 1.0), default=0)
    fig_rt = max((r["n"] for r in rt if r["ok"]), default=0)
    print(
        "\nfigure                                        measured  floor  target  ratio to target"
    )
    print(
        f"robots in lockstep at >= 1x real time         {fig_lock:8d}      1  {TARGET:6d}  {fig_lock / TARGET:.2f}"
    )
    if rt:
        print(
            f"robots in real time at 22 Hz, within the tick {fig_rt:8d}      1  {TARGET:6d}  {fig_rt / TARGET:.2f}"
        )
    print(f"load average {os.getloadavg()[0]:.1f} at the end (2 cores shared with other work)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
