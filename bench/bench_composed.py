"""Composed mode against separate processes, measured in one run: latency, wall time, memory.

    python bench/bench_composed.py                 # all three parts
    python bench/bench_composed.py --latency       # only camera -> wheels
    python bench/bench_composed.py --memory        # only resident memory per process

Latency: this process publishes camera frames (rendered by the simulator) in real time through a
router; organization, vision and motion run on the wall clock, either as three processes or
composed in one (nad-robot: vision's detections go to motion in memory), with the same goal. A
wheel command answering a frame carries its stamp: the time from its publication here to the
wheel command's arrival here is the camera -> wheels path (3 processes and 4 hops, or 1 process
and 2 hops). The floor of each path is bare Zenoh through the same router with the same payload
sizes and relays (bench/bus_floor.py: 2 relays, or 1), measured in the same run. Targets: the
composed p50 <= 0.6x the separate p50, and <= 1.2 ms with the CPUs held awake (--awake).

Wall time: ``nad run`` task 1A in lockstep, three ways: separate processes, ``--composed`` (robot)
and ``--composed world`` (the simulator in the robot's process too); bench_lockstep.py's split.
Memory: the resident set (RSS) and proportional share (PSS: shared pages divided among the
processes that map them, so the sum is what the run holds) of every process of a one-robot
``nad run``, the most each held while the run ticked; target: <= 400 MB for the whole system.
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_closed_loop import _measure
from bench_lockstep import COMPILE_FIRST_HELP, nad_run_argv, one_run, prepare_bytecode
from bench_lockstep import report as lockstep_report
from bus_floor import floor_latency

from nad.services.runtime.awake import CpuAwake
from nad.tools.launch.processes import Launcher, free_port, wait_listening

REPO = Path(__file__).resolve().parents[1]

GOAL = ("--goal", "deliver", "--goal-param", "object=green", "--goal-param", "ground=lightblue")
TARGET_RATIO, TARGET_AWAKE_MS, TARGET_MB = 0.6, 1.2, 400


def _path(composed: bool, endpoint: str, frames: int, rate_hz: float, logs: Path) -> tuple:
    """camera -> wheels latencies (ms) and payload sizes through the robot's services."""
    launcher = Launcher(logs, env={"NAD_CONNECT": endpoint, "NAD_MODE": "client"})
    port = int(endpoint.rsplit(":", 1)[1])
    launcher.start("router", "nad.services.router", "--listen", endpoint, "--log-level", "warning")
    try:
        assert wait_listening(port)
        if composed:
            launcher.start(
                "robot",
                "nad.services.composed",
                "--log-level",
                "warning",
                *(a.replace("--", "--organization-", 1) if a.startswith("--") else a for a in GOAL),
            )
        else:
            launcher.start(
                "organization", "nad.services.organization", "--log-level", "warning", *GOAL
            )
            launcher.start("vision", "nad.services.vision", "--log-level", "warning")
            launcher.start("motion", "nad.services.motion", "--log-level", "warning")
        lat, _half, sizes = _measure(endpoint, frames, rate_hz, "client")
    finally:
        launcher.stop_all()
    return lat, sizes


def latency(frames: int, rate_hz: float, awake: str) -> None:
    rows = {}
    with tempfile.TemporaryDirectory() as logs:
        for composed in (False, True):
            endpoint = f"tcp/127.0.0.1:{free_port()}"
            lat, sizes = _path(composed, endpoint, frames, rate_hz, Path(logs) / str(composed))
            # the floor: the same payloads through the same number of relays (processes between)
            floor = floor_latency(
                (sizes[0], sizes[2]) if composed else sizes, frames, rate_hz, "client"
            )
            rows[composed] = (lat, floor, frames - len(lat))
    print(
        f"camera frame -> wheel command, real time at {rate_hz:g} Hz, {frames} frames, client mode "
        f"(through the router){', CPUs held awake' if awake else ''}"
    )
    if awake:
        print(f"  {awake}")
    for composed, (lat, floor, lost) in rows.items():
        p50, f50 = np.percentile(lat, 50), np.percentile(floor, 50)
        what = "composed (1 process, 2 hops)  " if composed else "separate (3 processes, 4 hops)"
        print(
            f"  {what} p50 {p50:6.2f} ms  p99 {np.percentile(lat, 99):6.2f} ms  ({lost} unanswered); "
            f"floor p50 {f50:5.2f} ms, ratio {p50 / f50:.2f}"
        )
    ratio = np.percentile(rows[True][0], 50) / np.percentile(rows[False][0], 50)
    print(
        f"  composed / separate p50 {ratio:.2f} (target <= {TARGET_RATIO})"
        + (
            f"; composed p50 / {TARGET_AWAKE_MS} ms target: {np.percentile(rows[True][0], 50) / TARGET_AWAKE_MS:.2f}"
            if awake
            else ""
        )
    )


def _memory_of(pid: int) -> tuple[int, int]:
    """(RSS, PSS) in kB of a process (0, 0 once it is gone)."""
    try:
        rss = next(
            int(line.split()[1])
            for line in Path(f"/proc/{pid}/status").read_text().splitlines()
            if line.startswith("VmRSS:")
        )
        pss = next(
            (
                int(line.split()[1])
                for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines()
                if line.startswith("Pss:")
            ),
            0,
        )
    except (OSError, StopIteration):
        return 0, 0
    return rss, pss


def _children(root: int) -> dict[int, str]:
    """pid -> name of the processes under ``root`` (each service's module, ``nad run`` for root)."""
    parent, cmd = {}, {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            with contextlib.suppress(OSError):
                stat = (entry / "stat").read_text()
                parent[int(entry.name)] = int(stat[stat.rindex(")") + 2 :].split()[1])
                cmd[int(entry.name)] = (entry / "cmdline").read_bytes().split(b"\0")
    out = {root: "nad run"}
    for pid, argv in cmd.items():
        if parent.get(pid) == root:
            module = next((a.decode() for a in argv if a.startswith(b"nad.services.")), None)
            if module is not None:
                out[pid] = module.removeprefix("nad.services.")
    return out


MODES: tuple[str | None, ...] = (
    None,
    "robot",
    "world",
)  # separate, nad-robot, the simulator in it too


def memory(
    composed: str | None,
) -> tuple[dict[str, tuple[int, int]], dict[str, set[str]], tuple[int, int]]:
    """The most RSS and PSS (kB) each process of a one-robot lockstep task 1A run held, and the
    big libraries each loaded."""
    peak: dict[str, tuple[int, int]] = {}
    libs: dict[str, set[str]] = {}
    together = (0, 0)  # the most all processes held at one sample (RSS, PSS)
    with tempfile.TemporaryDirectory() as out:
        proc = subprocess.Popen(
            nad_run_argv(out, *(["--composed", composed] if composed else [])),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            cwd=REPO,
        )
        while proc.poll() is None:
            now = (0, 0)
            for pid, name in _children(proc.pid).items():
                rss, pss = _memory_of(pid)
                old = peak.get(name, (0, 0))
                peak[name] = (max(old[0], rss), max(old[1], pss))
                now = (now[0] + rss, now[1] + pss)
                libs.setdefault(name, set()).update(_libraries(pid))
            together = (max(together[0], now[0]), max(together[1], now[1]))
            time.sleep(0.1)
    return peak, libs, together


def memory_report() -> None:
    print(
        f"resident memory of a one-robot nad run (task 1A, lockstep), the most each process held; "
        f"target <= {TARGET_MB} MB in all"
    )
    for composed in MODES:
        peak, libs, together = memory(composed)
        total_rss, total_pss = (sum(v[i] for v in peak.values()) / 1024 for i in (0, 1))
        print(
            f"  {f'--composed {composed}' if composed else 'separate'}: {len(peak)} processes, sum of their "
            f"peaks RSS {total_rss:.0f} MB, PSS {total_pss:.0f} MB (ratio to target: RSS {total_rss / TARGET_MB:.2f}, "
            f"PSS {total_pss / TARGET_MB:.2f}); the most held at once RSS {together[0] / 1024:.0f} MB, "
            f"PSS {together[1] / 1024:.0f} MB (ratio {together[0] / 1024 / TARGET_MB:.2f})"
        )
        for name, (rss, pss) in sorted(peak.items(), key=lambda kv: -kv[1][1]):
            print(
                f"    {name:13s} RSS {rss / 1024:4.0f} MB  PSS {pss / 1024:4.0f} MB  "
                f"loads {', '.join(sorted(libs[name])) or '-'}"
            )


HEAVY = ("numpy", "cv2", "scipy", "pymunk", "matplotlib", "zenoh")  # what a process maps, by path


def _libraries(pid: int) -> set[str]:
    """The big libraries a running process has loaded (their shared objects in /proc/PID/maps)."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return set()
    return {lib for lib in HEAVY if f"/{lib}/" in maps or f"/{lib}." in maps or f"/{lib}_" in maps}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--latency", action="store_true", help="only camera -> wheels")
    parser.add_argument("--memory", action="store_true", help="only the memory per process")
    parser.add_argument("--tasks", action="store_true", help="only the lockstep wall times")
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument(
        "--rate", type=float, default=22.2, help="frames per second (default: one per 45 ms)"
    )
    parser.add_argument("--runs", type=int, default=2, help="lockstep runs per mode (default 2)")
    parser.add_argument("--compile-first", action="store_true", help=COMPILE_FIRST_HELP)
    parser.add_argument(
        "--awake",
        choices=("off", "on", "both"),
        default="both",
        help="latency with the CPUs' own idle states, held awake as --low-latency does, or both",
    )
    args = parser.parse_args()
    every = not (args.latency or args.memory or args.tasks)
    if every or args.latency:
        for held in (False, True) if args.awake == "both" else (args.awake == "on",):
            with CpuAwake() if held else contextlib.nullcontext() as cpus:
                if held and not cpus.held:
                    print(f"(not measured with the CPUs held awake: {cpus.describe()})")
                    continue
                latency(args.frames, args.rate, cpus.describe() if held else "")
    if every or args.tasks:
        prepare_bytecode(args.compile_first)
        runs: dict[str | None, list[dict]] = {mode: [] for mode in MODES}
        for _ in range(args.runs):  # the modes in turn: a host's drifting load moves each alike
            for mode in MODES:
                runs[mode].append(one_run(("--composed", mode) if mode else ()))
        for mode in MODES:
            lockstep_report(runs[mode], composed=mode)
    if every or args.memory:
        memory_report()


if __name__ == "__main__":
    main()
