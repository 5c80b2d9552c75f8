"""The console at lockstep speed: org/state (and the other topics it shows) at 100 Hz into a real
browser for a while; does the page keep the newest state, without growing lag or memory?

Run: python bench/bench_console.py [--seconds 30] [--rate 100]
Needs /usr/bin/chromium (Debian's). Starts its own router, console and browser on loopback and
stops them. Prints the age of the newest state on the page (publish -> screen) over time, frames
drawn per second, the browser's JS heap and the console's memory, and ratios to the targets.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from msgspec.structs import replace

from nad.bus_schemas import (
    UNSTAMPED,
    ActiveBehavior,
    Behaviors,
    CameraModel,
    Detections,
    OrgState,
    Pose2D,
    SimTruth,
    Time,
)
from nad.services.camera.core import camera_image
from nad.services.organization.network import load_network
from nad.services.organization.node import DEFAULT_NETWORK
from nad.services.runtime import BusSettings, Node
from nad.tools.launch.processes import free_port, wait_listening

REPO = Path(__file__).resolve().parents[1]

TARGET_AGE_S = 0.1  # newest state on screen at most 100 ms old (p95)
TARGET_HEAP_GROWTH = 5e6  # bytes over the run, after garbage collection
TARGET_RSS_GROWTH = 30e6  # bytes of the console process over the run


def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


class Publisher:
    """Synthetic organization, camera and simulator at ``rate`` Hz; stamps are wall time."""

    def __init__(self, node: Node, n: int):
        self.n, self.step = n, 0
        self.pubs = {
            s: node.publisher(s)
            for s in (
                "org/state",
                "org/behaviors",
                "camera/image",
                "sim/truth",
                "vision/detections",
            )
        }
        self.cam = CameraModel.from_fov(160, 120, hfov=1.05, vfov=0.79, cam_height=0.06, tilt=0.45)
        self.rng = np.random.default_rng(0)
        image = self.rng.integers(0, 255, (120, 160, 3), np.uint8)
        self.frame = camera_image(image, 0, self.cam)

    def once(self) -> None:
        k, now = self.step, time.time_ns()
        phase = np.sin(np.arange(self.n) * 0.3 + k * 0.05)
        self.pubs["org/state"].publish(
            OrgState(header=UNSTAMPED, step=k, u=(phase - 0.3).tolist(), m=phase.tolist()), now
        )
        self.pubs["org/behaviors"].publish(
            Behaviors(
                header=UNSTAMPED, step=k, active=[ActiveBehavior(57 + (k // 50) % 28, "motor", 0.3)]
            ),
            now,
        )
        self.pubs["camera/image"].publish(replace(self.frame, timestamp=Time.from_ns(now)), now)
        self.pubs["vision/detections"].publish(
            Detections(header=UNSTAMPED, image_stamp=now, detections=[]), now
        )
        x, y = 0.5 + 0.3 * math.cos(k * 0.01), 0.5 + 0.3 * math.sin(k * 0.01)
        self.pubs["sim/truth"].publish(
            SimTruth(
                header=UNSTAMPED,
                tick=k,
                robot=Pose2D(x, y, k * 0.01),
                bricks=[],
                arm=0.0,
                opening=1.0,
            ),
            now,
        )
        self.step += 1


SAMPLE_JS = """() => { if (window.gc) gc();  // heap after collection: growth, not garbage
  return {recv: nadConsole.shown.recv, stamp: nadConsole.shown.stamp, step: nadConsole.shown.step,
          frames: nadConsole.frames, heap: performance.memory ? performance.memory.usedJSHeapSize : 0,
          now: Date.now() / 1000}; }"""


def _service(module: str, *args: str, **popen) -> subprocess.Popen:
    """``python -m MODULE ARGS --log-level warning``, from the repository."""
    argv = [sys.executable, "-m", module, *args, "--log-level", "warning"]
    return subprocess.Popen(argv, cwd=REPO, **popen)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--rate", type=float, default=100.0, help="messages per second per topic")
    args = parser.parse_args()
    if not Path("/usr/bin/chromium").exists():
        print("needs /usr/bin/chromium (apt-get install chromium)")
        return 2
    from playwright.sync_api import sync_playwright

    port, web = free_port(), free_port()
    env = {**os.environ, "NAD_CONNECT": f"tcp/127.0.0.1:{port}", "NAD_MODE": "client"}
    procs = [_service("nad.services.router", "--listen", f"tcp/127.0.0.1:{port}")]
    try:
        wait_listening(port)
        procs.append(
            _service("nad.services.console", "--port", str(web), env=env, stdout=subprocess.DEVNULL)
        )
        wait_listening(web)
        n = load_network(DEFAULT_NETWORK).n
        with (
            Node(
                "bench", settings=BusSettings(connect=(f"tcp/127.0.0.1:{port}",)), alive=False
            ) as node,
            sync_playwright() as p,
        ):
            browser = p.chromium.launch(
                executable_path="/usr/bin/chromium",
                args=[
                    "--no-sandbox",
                    "--disable-gpu",
                    "--enable-precise-memory-info",
                    "--js-flags=--expose-gc",
                ],
            )
            page = browser.new_page(viewport={"width": 1440, "height": 900})
            page.goto(f"http://127.0.0.1:{web}/")
            page.wait_for_selector("#network .neuron")
            pub = Publisher(node, n)
            ages, ingest, samples = [], [], []
            period, t0 = 1.0 / args.rate, time.monotonic()
            next_pub = next_sample = t0
            rss0, cpu0 = None, cpu_s(procs[1].pid)
            while time.monotonic() - t0 < args.seconds:
                now = time.monotonic()
                if now >= next_pub:
                    pub.once()
                    next_pub += period
                if now >= next_sample and now - t0 > 1.0:
                    s = page.evaluate(SAMPLE_JS)
                    if s["stamp"]:
                        ages.append(s["now"] - s["stamp"] / 1e9)
                        ingest.append(s["recv"] - s["stamp"] / 1e9)
                        samples.append((now - t0, s, rss(procs[1].pid)))
                        rss0 = rss0 or samples[-1][2]
                    next_sample = now + 0.5
                time.sleep(max(0.0, min(next_pub, next_sample) - time.monotonic()))
            sent, cpu = pub.step, cpu_s(procs[1].pid) - cpu0
            browser.close()
    finally:
        for pr in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                pr.send_signal(signal.SIGTERM)
            try:
                pr.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pr.kill()
    if len(samples) < 4:
        print("too few samples; is the console running?")
        return 1
    span = samples[-1][0] - samples[0][0]
    fps = (samples[-1][1]["frames"] - samples[0][1]["frames"]) / span
    p95 = sorted(ages)[int(0.95 * (len(ages) - 1))]
    q = len(ages) // 4
    first, last = statistics.median(ages[:q]), statistics.median(ages[-q:])
    heap0, heap1 = samples[0][1]["heap"], samples[-1][1]["heap"]
    rss1 = samples[-1][2]
    print(
        f"published {sent} states in {args.seconds:.0f} s ({sent / args.seconds:.0f} Hz, "
        f"+ behaviors, camera, detections, truth at the same rate)"
    )
    print(
        f"page frames drawn {fps:.0f}/s, states skipped by design {sent / args.seconds - fps:.0f}/s"
    )
    print(
        f"age of the newest state on screen: median {statistics.median(ages) * 1e3:.0f} ms, "
        f"p95 {p95 * 1e3:.0f} ms, max {max(ages) * 1e3:.0f} ms; first quarter {first * 1e3:.0f} ms, "
        f"last quarter {last * 1e3:.0f} ms   ratio p95/target {p95 / TARGET_AGE_S:.2f}"
    )
    print(
        f"  of which bus + console intake (publish -> console): median "
        f"{statistics.median(ingest) * 1e3:.0f} ms, first quarter {statistics.median(ingest[:q]) * 1e3:.0f} ms, "
        f"last quarter {statistics.median(ingest[-q:]) * 1e3:.0f} ms"
    )
    print(
        f"browser JS heap {heap0 / 1e6:.1f} -> {heap1 / 1e6:.1f} MB   growth ratio to target "
        f"{max(0, heap1 - heap0) / TARGET_HEAP_GROWTH:.2f}"
    )
    print(f"console CPU {cpu / args.seconds * 100:.0f} % of a core")
    print(
        f"console RSS {rss0 / 1e6:.1f} -> {rss1 / 1e6:.1f} MB   growth ratio to target "
        f"{max(0, rss1 - rss0) / TARGET_RSS_GROWTH:.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
