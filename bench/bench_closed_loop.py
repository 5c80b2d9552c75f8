"""Closed-loop figures: wall time per task (lockstep), and camera -> detection -> wheel latency.

    python bench/bench_closed_loop.py            # both
    python bench/bench_closed_loop.py --latency  # only the latency part (client and peer mode)

Latency: this process publishes camera frames (rendered by the simulator) in real time; vision and
motion run as their own processes, on the wall clock, through a router. A wheel command answering a
frame carries the frame's stamp, so each frame's path frame -> vision -> motion -> wheels is timed
from its publication here to the arrival of its wheel command here (3 processes, 4 hops).
Each is measured twice by default: with the CPUs' own idle states, and with the CPUs held out of
them as ``--low-latency`` does (``--awake``), the floor each time under the same condition.
Targets: p50 <= 1 ms, p99 <= 3 ms, p50 <= 1.5x the floor. The floor: the same path (payload sizes, processes, hops
through one router, rate) with bare Zenoh and no nad code (bench/bus_floor.py), measured in the
same run; the ratio to it is what nad adds.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bus_floor import floor_latency
from msgspec.structs import replace

from nad.bus_schemas import (
    UNSTAMPED,
    ActiveBehavior,
    Behaviors,
    CameraImage,
    Detections,
    Time,
    decode,
    encode,
)
from nad.services.camera.core import camera_image
from nad.services.motion.core import MotionCore
from nad.services.runtime import BusSettings, Node
from nad.services.runtime.awake import CpuAwake
from nad.services.vision.core import VisionCore, image_from_message, use_opencv_threads
from nad.sim.world import World
from nad.tools.launch.processes import Launcher, free_port, wait_listening

REPO = Path(__file__).resolve().parents[1]

# the paper's tasks by scenario; each scenario names its goal ([task]), which nad run sets
TASKS = {"1A": "task1a", "1B": "task1b", "2A": "task2a", "2B": "task2b"}


def wall_times() -> None:
    print("wall time per task (lockstep, separate processes)")
    for name, scenario in TASKS.items():
        with tempfile.TemporaryDirectory() as out:
            t0 = time.monotonic()
            argv = ["--scenario", scenario, "--out", out, "--no-plots"]
            r = subprocess.run(
                [sys.executable, "-m", "nad.tools.nad", "run", *argv],
                capture_output=True,
                text=True,
                cwd=REPO,
            )
            wall = time.monotonic() - t0
        m = re.search(r"(\d+) ticks = ([\d.]+) s simulated", r.stdout)
        ticks, sim_s = (int(m.group(1)), float(m.group(2))) if m else (0, 0.0)
        ok = "reached" if r.returncode == 0 else "FAILED"
        print(
            f"  task {name}: {wall:5.1f} s wall (incl. start/stop), {ticks} ticks = {sim_s:.1f} s simulated, "
            f"{sim_s / wall:.1f}x real time, goal {ok}"
        )


def latency(frames: int, rate_hz: float, mode: str = "client", awake: str = "") -> None:
    """mode: ``client`` (nad's default: every message through the router) or ``peer`` (sessions
    connect to each other directly, the router kept for discovery); the floor runs the same way.
    awake: "" (the CPUs' own idle states) or the line saying they are held awake (--low-latency)."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    with tempfile.TemporaryDirectory() as logs:
        launcher = Launcher(Path(logs), env={"NAD_CONNECT": endpoint, "NAD_MODE": mode})
        launcher.start(
            "router", "nad.services.router", "--listen", endpoint, "--log-level", "warning"
        )
        try:
            assert wait_listening(port)
            launcher.start("vision", "nad.services.vision", "--log-level", "warning")
            launcher.start("motion", "nad.services.motion", "--log-level", "warning")
            lat, half, sizes = _measure(endpoint, frames, rate_hz, mode)
        finally:
            launcher.stop_all()
    floor = floor_latency(sizes, frames, rate_hz, mode)
    lost = frames - len(lat)
    p50, p99 = np.percentile(lat, 50), np.percentile(lat, 99)
    f50, f99 = np.percentile(floor, 50), np.percentile(floor, 99)
    print(
        f"camera frame -> detection -> wheel command ({mode} mode{', CPUs held awake' if awake else ''}), "
        f"real time at {rate_hz:g} Hz, {len(lat)} frames ({lost} unanswered); "
        f"payloads {sizes[0]} / {sizes[1]} / {sizes[2]} bytes"
    )
    if awake:
        print(f"  {awake}")
    print(
        f"  nad             p50 {p50:6.2f} ms  p99 {p99:6.2f} ms  max {lat.max():.2f} ms "
        f"(targets 1 / 3 ms: ratio {p50 / 1:.2f} / {p99 / 3:.2f})"
    )
    print(
        f"  bare-zenoh floor p50 {f50:6.2f} ms  p99 {f99:6.2f} ms  (same sizes, processes, hops, rate)"
    )
    print(f"  ratio to floor  p50 {p50 / f50:6.2f}     p99 {p99 / f99:6.2f}  (target p50 <= 1.5)")
    print(f"  of which frame -> detections (vision, 2 hops): p50 {np.percentile(half, 50):.2f} ms")
    warm, paced = compute_times(rate_hz)
    print(
        f"  the services' compute per frame (decode, core, encode), back to back / one frame per "
        f"{1e3 / rate_hz:.0f} ms as on this path:"
    )
    print(
        f"    vision {warm[0]:.2f} / {paced[0]:.2f} ms, motion {warm[1]:.2f} / {paced[1]:.2f} ms, "
        f"an empty call {warm[2] * 1e3:.1f} / {paced[2] * 1e3:.1f} us  (after a sleep, caches and "
        f"predictors are cold: the floor's relays pay that for a few lines, the services for their work)"
    )


def compute_times(rate_hz: float, frames: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """p50 ms of (vision, motion, an empty call) on the task 1A frame, back to back and with a
    sleep of one frame period before each, as the services run at the camera's rate."""
    use_opencv_threads()
    world = World.from_scenario("task1a")
    image, model = world.camera()
    payload = encode(camera_image(image, 0, model))
    vision, motion = VisionCore(), MotionCore()
    beh = Behaviors(
        header=UNSTAMPED,
        step=0,
        active=[ActiveBehavior(64, "approachTarget", 0.1)],
        target_color="green",
        ground_color="lightblue",
    )
    dets = Detections(
        header=UNSTAMPED,
        image_stamp=0,
        detections=vision.process(image, model, "green", "lightblue"),
        target_color="green",
        ground_color="lightblue",
    )

    def vision_once() -> None:
        msg = decode(CameraImage, payload, "camera/image")
        found = vision.process(image_from_message(msg), msg.camera, "green", "lightblue")
        encode(
            Detections(
                header=UNSTAMPED,
                image_stamp=0,
                detections=found,
                target_color="green",
                ground_color="lightblue",
            )
        )

    def motion_once() -> None:
        motion.step(dt=1.0 / rate_hz, behaviors=beh, detections=dets)

    def p50s(pause: float) -> np.ndarray:
        times = []
        for _ in range(frames):
            row = []
            for fn in (vision_once, motion_once, lambda: None):
                if pause:
                    time.sleep(pause)
                t0 = time.perf_counter()
                fn()
                row.append(time.perf_counter() - t0)
            times.append(row)
        return np.percentile(np.array(times[10:]) * 1e3, 50, axis=0)

    return p50s(0.0), p50s(1.0 / rate_hz)


def _measure(
    endpoint: str, frames: int, rate_hz: float, mode: str, images: list | None = None
) -> tuple:
    """Latencies (ms) of ``frames`` frames and the payload sizes. The frames: task 1A's first
    camera frame every time (vision's cache of an unchanged frame then skips its segmentation),
    or ``images`` (camera messages) in turn, each stamped anew."""
    world = World.from_scenario("task1a")
    image, model = world.camera()
    sent: dict[int, float] = {}
    got: dict[int, float] = {}
    seen: dict[int, float] = {}  # detections arriving here: the first half of the path
    last: dict[str, object] = {}  # the newest message of each kind, for its encoded size

    def on(kind: str, times: dict[int, float]):
        def handler(msg, _key: str) -> None:
            times.setdefault(msg.header.stamp, time.perf_counter())
            last[kind] = msg

        return handler

    with Node(
        "bench", settings=BusSettings.for_mode(mode, connect=(endpoint,)), alive=False
    ) as node:
        node.subscribe("cmd/wheels", on("wheels", got))
        node.subscribe("vision/detections", on("detections", seen))
        if node.wait_for(["vision", "motion"], 30):
            raise SystemExit("vision/motion did not start")
        time.sleep(0.5)
        cam, beh = node.publisher("camera/image"), node.publisher("org/behaviors")
        beh.publish(
            Behaviors(
                header=UNSTAMPED,
                step=0,
                active=[
                    ActiveBehavior(64, "approachTarget", 0.1),
                    ActiveBehavior(63, "pursueTarget", 0.1),
                ],
                target_color="green",
                ground_color="lightblue",
            )
        )
        sequence = images or [camera_image(image, 0, model)]
        period = 1.0 / rate_hz
        next_due = time.perf_counter()
        for i in range(frames + 20):
            next_due += period
            while (wait := next_due - time.perf_counter()) > 0:
                node.poll(min(wait, 0.005))
            frame = sequence[i % len(sequence)]
            stamp = time.time_ns()
            sent[stamp] = time.perf_counter()
            last["camera"] = cam.publish(replace(frame, timestamp=Time.from_ns(stamp)), stamp)
        end = time.perf_counter() + 1.0
        while time.perf_counter() < end:
            node.poll(0.01)
    lat = (
        np.array([got[s] - t for s, t in sorted(sent.items())[20:] if s in got]) * 1e3
    )  # skip warm-up
    half = np.array([seen[s] - t for s, t in sorted(sent.items())[20:] if s in seen]) * 1e3
    sizes = tuple(len(encode(last[k])) for k in ("camera", "detections", "wheels"))
    return lat, half, sizes


def add_frame_arguments(parser: argparse.ArgumentParser, frames: int) -> None:
    """The latency part's frames: how many, at what rate (this bench's and bench_composed's)."""
    parser.add_argument(
        "--frames", type=int, default=frames, help=f"frames sent (default {frames})"
    )
    parser.add_argument(
        "--rate", type=float, default=22.2, help="frames per second (default: one per 45 ms)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--latency", action="store_true", help="only the latency part")
    parser.add_argument("--tasks", action="store_true", help="only the wall times")
    add_frame_arguments(parser, frames=400)
    parser.add_argument(
        "--mode",
        choices=("client", "peer", "both"),
        default="both",
        help="latency through the router (client, the default of nad), peer to peer, or both",
    )
    parser.add_argument(
        "--awake",
        choices=("off", "on", "both"),
        default="both",
        help="latency with the CPUs' own idle states (off), held awake as --low-latency "
        "does (on; needs write access to /dev/cpu_dma_latency), or both",
    )
    args = parser.parse_args()
    if not args.latency:
        wall_times()
    if args.tasks:
        return
    for held in (False, True) if args.awake == "both" else (args.awake == "on",):
        with CpuAwake() if held else contextlib.nullcontext() as cpus:
            if held and not cpus.held:
                print(f"(not measured with the CPUs held awake: {cpus.describe()})")
                continue
            for mode in ("client", "peer") if args.mode == "both" else (args.mode,):
                latency(args.frames, args.rate, mode, cpus.describe() if held else "")


if __name__ == "__main__":
    main()
