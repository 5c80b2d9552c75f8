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

A third row, the world composed: the simulator and organization, vision and motion in one process
(``nad-robot --composition world --sim-time``, run inside this process, real time at the same
frame rate), so camera -> wheels has no bus hop at all (every message still goes on the bus, to
the router). It is timed in that process, by the same clock: from the moment the simulator
publishes a frame it made to the return of the publish of motion's wheel command answering it
(handed in memory to the simulator). Its floor: three members of one composed process that only
hand the same messages on in memory (frame -> detections -> wheel command), each still put on the
bus, at the same rate. With the CPUs held awake it runs with ``--low-latency`` (vision warmed up
before each frame: services/runtime/composite.py; ``--no-warm-up`` leaves that out), and its path
is split by stage (vision, organization, motion's step, the rest), each stage's p50.

The world row runs first, and the frames its simulator made as the robot drove are the frames
the other two rows send, in the same order: every row's vision works on the same changing
frames. (``--same-frame``: the other rows send task 1A's first frame every time, as this bench
did before; vision's cache of an unchanged frame then skips most of its work.)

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
from collections.abc import Callable
from pathlib import Path

import numpy as np
from bench_closed_loop import _measure, add_frame_arguments
from bench_lockstep import COMPILE_FIRST_HELP, nad_run_argv, one_run, prepare_bytecode
from bench_lockstep import report as lockstep_report
from bus_floor import floor_latency

from nad.bus_schemas import UNSTAMPED, Detections, WheelCommand
from nad.services.camera.core import camera_image
from nad.services.motion.node import MotionNode
from nad.services.runtime import BusSettings
from nad.services.runtime.awake import CpuAwake
from nad.services.runtime.composite import Composite, MemberPublisher
from nad.services.vision.core import VisionCore
from nad.sim.world import World
from nad.tools.launch.processes import Launcher, free_port, wait_listening

REPO = Path(__file__).resolve().parents[1]

GOAL = ("--goal", "deliver", "--goal-param", "object=green", "--goal-param", "ground=lightblue")
TARGET_RATIO, TARGET_AWAKE_MS, TARGET_MB = 0.6, 1.2, 400


def _path(
    composed: bool,
    endpoint: str,
    frames: int,
    rate_hz: float,
    logs: Path,
    images: list | None,
    low_latency: bool = False,
) -> tuple:
    """camera -> wheels latencies (ms) and payload sizes through the robot's services (the
    frames: ``images`` in turn, or task 1A's first frame every time; with ``low_latency`` each
    process runs with --low-latency, as a user would run it: the CPUs held awake, no warm-ups,
    since no process of these rows knows when the next frame comes)."""
    launcher = Launcher(logs, env={"NAD_CONNECT": endpoint, "NAD_MODE": "client"})
    port = int(endpoint.rsplit(":", 1)[1])
    launcher.start("router", "nad.services.router", "--listen", endpoint, "--log-level", "warning")
    own = ("--log-level", "warning", *(("--low-latency",) if low_latency else ()))
    try:
        assert wait_listening(port)
        if composed:
            launcher.start(
                "robot",
                "nad.services.composed",
                *own,
                *(a.replace("--", "--organization-", 1) if a.startswith("--") else a for a in GOAL),
            )
        else:
            launcher.start("organization", "nad.services.organization", *own, *GOAL)
            launcher.start("vision", "nad.services.vision", *own)
            launcher.start("motion", "nad.services.motion", *own)
        lat, _half, sizes = _measure(endpoint, frames, rate_hz, "client", images)
    finally:
        launcher.stop_all()
    return lat, sizes


class _HandOffs:
    """In this process: when each camera frame was published (by its stamp) and when the
    publish of the wheel command answering it returned. A member publisher's ``publish`` is
    watched; a wheel command counts only when ``answering`` (motion's answer to detections, not
    its keep-alive between frames, which may carry the same stamp)."""

    def __init__(self) -> None:
        self.frames: dict[int, float] = {}
        self.wheels: dict[int, float] = {}
        self.answering = False
        self.images: list = []  # the camera messages published, in order

    @contextlib.contextmanager
    def watching(self, answers: Callable[[], contextlib.AbstractContextManager]):
        original = MemberPublisher.publish
        times = self

        def publish(pub, msg, stamp=None):
            if pub.key.endswith("/camera/image"):
                times.frames.setdefault(stamp, time.perf_counter())
                times.images.append(msg)
            out = original(pub, msg, stamp)
            if times.answering and pub.key.endswith("/cmd/wheels"):
                times.wheels.setdefault(out.header.stamp, time.perf_counter())
            return out

        MemberPublisher.publish = publish  # type: ignore[method-assign]
        try:
            with answers():
                yield self
        finally:
            MemberPublisher.publish = original  # type: ignore[method-assign]

    @contextlib.contextmanager
    def answer(self):
        self.answering = True
        try:
            yield
        finally:
            self.answering = False

    def latencies(self, skip: int = 20) -> np.ndarray:
        """ms from each frame (after the first ``skip``) to its answer."""
        pairs = sorted(self.frames.items())[skip:]
        return np.array([self.wheels[s] - t for s, t in pairs if s in self.wheels]) * 1e3


def _motion_answers(times: _HandOffs):
    """While motion answers a frame's detections (MotionNode.fire with the frame's stamp)."""

    @contextlib.contextmanager
    def watched():
        fire = MotionNode.fire

        def answering(node, stamp=None):
            if stamp is None:  # the keep-alive between frames
                return fire(node, stamp)
            with times.answer():
                return fire(node, stamp)

        MotionNode.fire = answering  # type: ignore[method-assign]
        try:
            yield
        finally:
            MotionNode.fire = fire  # type: ignore[method-assign]

    return watched


WORLD_TICK = 0.045  # the simulator's control tick (s): one frame a tick


class _Stages:
    """Where the world row's path goes: each watched function's time inside each frame's
    window (from the frame's publish to its wheel command's), the rest the hand-offs, the
    dispatch and the bus puts made on the way."""

    def __init__(self) -> None:
        self.spans: list[tuple[str, float, float]] = []

    def watch(self, owner: type, attr: str, name: str) -> Callable[[], None]:
        """Time ``owner.attr`` as ``name``; returns the undo."""
        original = getattr(owner, attr)
        spans = self.spans

        def timed(*args, **kw):
            start = time.perf_counter()
            try:
                return original(*args, **kw)
            finally:
                spans.append((name, start, time.perf_counter()))

        setattr(owner, attr, timed)
        return lambda: setattr(owner, attr, original)

    @contextlib.contextmanager
    def watching(self):
        from nad.services.motion.core import MotionCore
        from nad.services.organization.core import OrganizationCore
        from nad.services.vision.node import VisionNode

        undo = [
            self.watch(VisionNode, "on_frame", "vision"),
            self.watch(OrganizationCore, "step", "organization"),
            self.watch(MotionCore, "step", "motion step"),
        ]
        try:
            yield self
        finally:
            for u in undo:
                u()

    def split(self, times: _HandOffs, skip: int = 20) -> dict[str, float]:
        """Per stage, the p50 of its ms inside a frame's window (over the answered frames)."""
        windows = [
            (t, times.wheels[s])
            for s, t in sorted(times.frames.items())[skip:]
            if s in times.wheels
        ]
        names = ("vision", "organization", "motion step")
        per = np.zeros((len(windows), len(names) + 1))
        for i, (start, end) in enumerate(windows):
            for name, a, b in self.spans:
                if a < end and b > start:
                    per[i, names.index(name)] += min(b, end) - max(a, start)
            per[i, -1] = end - start - per[i, :-1].sum()
        p50 = np.percentile(per, 50, axis=0) * 1e3 if windows else np.zeros(len(names) + 1)
        return dict(
            zip((*names, "the rest (dispatch, hand-offs, puts)"), p50.tolist(), strict=True)
        )


def world_path(
    endpoint: str, frames: int, rate_hz: float, low_latency: bool = False
) -> tuple[np.ndarray, _HandOffs, dict]:
    """camera -> wheels (ms) of the world composed in this process, in real time (with
    ``low_latency``: ``--low-latency``, the members' warm-ups before each frame); the frames
    and their times, and the path's split by stage (p50 ms)."""
    from nad.services.composed.__main__ import main as composed_main

    times, stages = _HandOffs(), _Stages()
    argv = [
        *("--composition", "world", "--sim-time", "--log-level", "warning"),
        *("--connect", endpoint, "--mode", "client"),
        *("--sim-scenario", "task1a", "--sim-tick", str(WORLD_TICK)),
        *("--sim-rate", f"{rate_hz * WORLD_TICK:g}"),  # a frame every 1 / rate_hz s of wall time
        *("--sim-duration", f"{(frames + 20) * WORLD_TICK:g}"),
        *(a.replace("--", "--organization-", 1) if a.startswith("--") else a for a in GOAL),
        *(("--low-latency",) if low_latency else ()),
    ]
    with times.watching(_motion_answers(times)), stages.watching():
        if composed_main(argv) != 0:
            raise SystemExit("the world process did not run")
    return times.latencies(), times, stages.split(times)


def world_floor(endpoint: str, frames: int, rate_hz: float) -> np.ndarray:
    """The in-memory hand-offs alone: one composed process whose members only pass the world
    row's messages on (frame -> detections -> wheel command), each also put on the bus."""
    world = World.from_scenario("task1a")
    image, model = world.camera()
    frame = camera_image(image, 0, model)
    dets = Detections(
        header=UNSTAMPED,
        image_stamp=0,
        detections=VisionCore().process(image, model, "green", "lightblue"),
        target_color="green",
        ground_color="lightblue",
    )
    wheel = WheelCommand(header=UNSTAMPED, left=0.1, right=0.1)
    local = {"camera/image", "vision/detections", "cmd/wheels"}
    settings = BusSettings.for_mode("client", connect=(endpoint,))
    composite = Composite("floor", local, robot="khepera", settings=settings).open()
    times = _HandOffs()
    try:
        sim, vision, motion = (composite.member(n).open() for n in ("sim", "vision", "motion"))
        cam = sim.publisher("camera/image")
        det, wheels = vision.publisher("vision/detections"), motion.publisher("cmd/wheels")
        vision.subscribe("camera/image", lambda m, _k: det.publish(dets, m.header.stamp))

        def answer(m, _k) -> None:
            with times.answer():
                wheels.publish(wheel, m.header.stamp)

        motion.subscribe("vision/detections", answer)
        sim.subscribe("cmd/wheels", lambda m, _k: None)
        with times.watching(contextlib.nullcontext):
            period, next_due = 1.0 / rate_hz, time.perf_counter()
            for i in range(frames + 20):
                next_due += period
                while (wait := next_due - time.perf_counter()) > 0:
                    composite.poll(min(wait, 0.005))
                cam.publish(frame, (i + 1) * 45_000_000)
            composite.poll(0.2)
    finally:
        composite.close()
    return times.latencies()


def _world_row(frames: int, rate_hz: float, logs: Path, low_latency: bool) -> tuple:
    """The world row (latencies, floor, unanswered), the frames it made, its split by stage."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    launcher = Launcher(logs)
    launcher.start("router", "nad.services.router", "--listen", endpoint, "--log-level", "warning")
    try:
        assert wait_listening(int(endpoint.rsplit(":", 1)[1]))
        lat, times, split = world_path(endpoint, frames, rate_hz, low_latency)
        floor = world_floor(endpoint, frames, rate_hz)
    finally:
        launcher.stop_all()
    return (lat, floor, frames - len(lat)), times.images, split


ROWS = {
    "separate": "separate (3 processes, 4 hops)",
    "robot": "composed (1 process, 2 hops)  ",
    "world": "world composed (0 hops)       ",
}


def latency(
    frames: int, rate_hz: float, awake: str, same_frame: bool = False, warm: bool = True
) -> None:
    """The three rows (with ``awake``, the CPUs held awake, and the world row with
    ``--low-latency``: warm-ups too unless not ``warm``)."""
    rows = {}
    with tempfile.TemporaryDirectory() as logs:
        # the world row first: the frames its simulator made as the robot drove are the other
        # rows' frames, so every row's vision does the same work on the same changing frames
        rows["world"], images, split = _world_row(
            frames, rate_hz, Path(logs) / "world", bool(awake) and warm
        )
        for row in ("separate", "robot"):
            composed = row == "robot"
            endpoint = f"tcp/127.0.0.1:{free_port()}"
            lat, sizes = _path(
                composed,
                endpoint,
                frames,
                rate_hz,
                Path(logs) / row,
                None if same_frame else images,
                bool(awake) and warm,
            )
            # the floor: the same payloads through the same number of relays (processes between)
            floor = floor_latency(
                (sizes[0], sizes[2]) if composed else sizes, frames, rate_hz, "client"
            )
            rows[row] = (lat, floor, frames - len(lat))
    if awake:
        awake += "; every process with --low-latency: " + (
            "the world row warms vision up before each frame"
            if warm
            else "no warm-ups (--no-warm-up)"
        )
    _print_latency(rows, split, rate_hz, frames, awake, same_frame)


def _print_latency(
    rows: dict, split: dict, rate_hz: float, frames: int, awake: str, same_frame: bool
) -> None:
    print(
        f"camera frame -> wheel command, real time at {rate_hz:g} Hz, {frames} frames"
        f"{', CPUs held awake' if awake else ''}"
    )
    if awake:
        print(f"  {awake}")
    print(
        "  world composed: the simulator and organization, vision, motion in this process "
        "(nad-robot --composition world --sim-time),\n    from the simulator's publish of the "
        "frame to motion's wheel command handed back to it; its floor: the same hand-offs, no "
        "work\n  separate: organization, vision, motion as 3 processes, the frame from this "
        "process, client mode through the router\n  composed: the 3 in one process (nad-robot), "
        "the same path\n  frames: "
        + (
            "separate and composed task 1A's first frame every time (vision's cache skips its "
            "segmentation), the world's its own"
            if same_frame
            else "the world row's, as its simulator made them, sent in turn by the other rows"
        )
    )
    for row in ("separate", "robot", "world"):
        lat, floor, lost = rows[row]
        p50, f50 = np.percentile(lat, 50), np.percentile(floor, 50)
        print(
            f"  {ROWS[row]} p50 {p50:6.2f} ms  p99 {np.percentile(lat, 99):6.2f} ms  ({lost} "
            f"unanswered); floor p50 {f50:5.2f} ms, ratio {p50 / f50:.2f}"
        )
    separate = np.percentile(rows["separate"][0], 50)
    for row in ("robot", "world"):
        p50 = np.percentile(rows[row][0], 50)
        print(
            f"  {ROWS[row].strip()} / separate p50 {p50 / separate:.2f} (target <= "
            f"{TARGET_RATIO})"
            + (f"; p50 / {TARGET_AWAKE_MS} ms target: {p50 / TARGET_AWAKE_MS:.2f}" if awake else "")
        )
    print(
        "  world composed, where the path goes (p50 ms of each part): "
        + ", ".join(f"{name} {ms:.2f}" for name, ms in split.items())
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
    add_frame_arguments(parser, frames=300)
    parser.add_argument(
        "--same-frame",
        action="store_true",
        help="latency: the separate and composed rows send task 1A's first frame every time "
        "(as before 2026-12-21: vision's cache skips its work) instead of the world row's frames",
    )
    parser.add_argument(
        "--no-warm-up",
        action="store_true",
        help="latency with the CPUs held awake: the world row without its members' warm-ups "
        "(nad-robot --low-latency runs them before each frame; services/runtime/composite.py)",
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
                latency(
                    args.frames,
                    args.rate,
                    cpus.describe() if held else "",
                    args.same_frame,
                    warm=not args.no_warm_up,
                )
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
