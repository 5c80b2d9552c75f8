"""The motion node: active behaviors + perception in, wheel / arm / gripper commands out.

Lockstep: once per tick, when that tick's behaviors, detections and sensors are in. Otherwise
event-driven on each detections message (lowest camera-to-wheels latency), with a timer that
keeps commands flowing when no camera runs (the bridge stops the robot without them).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

from nad.bus_schemas import UNSTAMPED, ArmCommand, GripperCommand, WheelCommand
from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.dataflow import inputs
from nad.services.motion.config import MotionConfig, load_motion_config
from nad.services.motion.core import MotionCore
from nad.services.runtime import ServiceNode, TimeMode
from nad.services.runtime.service_node import is_read

INPUTS = inputs("motion")  # the dataflow's declaration (nad.services.dataflow)


@dataclass(frozen=True)
class MotionSettings:
    """The motion service's checked options: its configuration and the wall-clock tick period."""

    config: MotionConfig | None = None  # None: built in
    period_s: float = CONTROL_TICK

    def __post_init__(self) -> None:
        if not self.period_s > 0:
            raise ValueError(f"--period must be > 0 s, got {self.period_s}")


def checked(args: argparse.Namespace) -> MotionSettings:
    return MotionSettings(load_motion_config(args.config) if args.config else None, args.period)


class MotionNode:
    """Runs the motion core on its inputs and publishes the commands it gives."""

    def __init__(self, node: ServiceNode, settings: MotionSettings):
        self.node = node
        self.core = MotionCore(settings.config)
        self.pubs = {
            s: node.publisher(s)
            for s in ("cmd/wheels", "cmd/arm", "cmd/gripper", "motion/state", "motion/memory")
        }
        self.period_s = settings.period_s
        self.latest: dict[str, object] = {}  # wall clock: the newest message per input
        self.last_fired: float | None = None  # monotonic s

    def act(self, stamp: int, dt: float, msgs: dict) -> None:
        self.core.show_memory = is_read(self.pubs["motion/memory"])
        out = self.core.step(
            dt=dt,
            behaviors=msgs.get("org/behaviors"),
            detections=msgs.get("vision/detections"),
            proximity=msgs.get("sensors/proximity"),
            odometry=msgs.get("sensors/odometry"),
            gripper=msgs.get("sensors/gripper"),
        )
        # Wheels first: they are what the camera-to-motor latency is about.
        self.pubs["cmd/wheels"].publish(
            WheelCommand(header=UNSTAMPED, left=out.wheels[0], right=out.wheels[1]), stamp
        )
        self.pubs["cmd/arm"].publish(ArmCommand(header=UNSTAMPED, position=out.arm), stamp)
        self.pubs["cmd/gripper"].publish(
            GripperCommand(header=UNSTAMPED, action=out.gripper), stamp
        )
        self.pubs["motion/state"].publish(out.state, stamp)
        if out.memory is not None:
            self.pubs["motion/memory"].publish(out.memory, stamp)

    # ---- wall clock: event-driven on detections, a timer in between -------------------------------
    def on_input(self, suffix: str):
        def handle(msg, _key):
            self.latest[suffix] = msg
            if suffix == "vision/detections":
                self.fire(msg.header.stamp)

        return handle

    def fire(self, stamp: int | None = None) -> None:
        """Commands answering a frame carry that frame's stamp, so its latency can be traced."""
        now = time.monotonic()
        dt = (
            self.period_s if self.last_fired is None else min(max(now - self.last_fired, 1e-3), 0.2)
        )
        self.last_fired = now
        self.act(self.node.now_ns() if stamp is None else stamp, dt, self.latest)
        self.latest.pop("vision/detections", None)  # the core takes each frame's detections once

    def keepalive(self) -> None:
        if self.last_fired is None or time.monotonic() - self.last_fired > self.period_s:
            self.fire()


def build(node: ServiceNode, settings: MotionSettings) -> None:
    motion = MotionNode(node, settings)
    if node.time_mode is TimeMode.LOCKSTEP:
        node.on_tick(INPUTS, lambda tick, msgs: motion.act(tick.stamp, tick.dt, msgs))
        return
    for suffix in INPUTS:
        node.subscribe(suffix, motion.on_input(suffix))
    node.every(settings.period_s, motion.keepalive)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", type=Path, help="motion parameters file (TOML); default: built in"
    )
