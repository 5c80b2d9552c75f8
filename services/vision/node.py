"""The vision node: camera frames in, per-colour detections out (stamped with the frame's time).

The target and ground colours come from org/behaviors; in lockstep they are the previous
tick's (lag 1), because organization itself waits for this tick's detections.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from nad.bus_schemas import UNSTAMPED, Behaviors, CameraImage, CameraModel, Detections
from nad.services.dataflow import inputs
from nad.services.runtime import ServiceNode, TimeMode
from nad.services.runtime.service_node import is_read
from nad.services.vision.config import VisionConfig, load_vision_config
from nad.services.vision.core import VisionCore, image_from_message, use_opencv_threads
from nad.services.vision.debug import debug_image

INPUTS = inputs("vision")  # the dataflow's declaration (nad.services.dataflow)


@dataclass(frozen=True)
class VisionSettings:
    """The vision service's options: the configuration (None: built in) and where and how often
    to write debug pictures."""

    config: VisionConfig | None = None  # None: built in
    debug_dir: Path | None = None
    debug_every: int = 10

    def __post_init__(self) -> None:
        if self.debug_every < 1:
            raise ValueError("--debug-every must be >= 1")


def checked(args: argparse.Namespace) -> VisionSettings:
    return VisionSettings(
        load_vision_config(args.config) if args.config else None, args.debug_dir, args.debug_every
    )


class VisionNode:
    """Each camera frame to detections, for the colours the organization last asked for."""

    def __init__(self, node: ServiceNode, settings: VisionSettings):
        self.node = node
        self.core = VisionCore(settings.config)
        self.pub = node.publisher("vision/detections")
        self.fields_pub = node.publisher("vision/fields")
        self.target: str | None = None
        self.ground: str | None = None
        self.frames = 0
        self.config = settings.config
        self.composite = getattr(node, "composite", None)  # a member of a composed process
        self.after: Callable[[Callable[[], None]], None] = (
            self.composite.after_hand_offs if self.composite is not None else lambda fn: fn()
        )
        # the last frame processed and a core of its own to warm up on it (see warm_up)
        self.last: tuple[np.ndarray, CameraModel] | None = None
        self._warm: VisionCore | None = None
        self.debug_dir, self.debug_every = settings.debug_dir, settings.debug_every
        if self.debug_dir is not None:
            self.debug_dir.mkdir(parents=True, exist_ok=True)

    def on_behaviors(self, msg: Behaviors | None) -> None:
        if msg is not None:
            self.target, self.ground = msg.target_color, msg.ground_color

    def on_frame(self, msg: CameraImage | None) -> None:
        if msg is None:
            return
        try:
            image = image_from_message(msg)
        except ValueError as err:
            self.node.drop_malformed(
                self.node.key("camera/image"), str(err), "dropped camera frame"
            )
            return
        dets = self.core.process(image, msg.camera, self.target, self.ground, msg.header.stamp)
        self.frames += 1
        self.last = (image, msg.camera)
        if self.debug_dir is not None and self.frames % self.debug_every == 1 % self.debug_every:
            picture = debug_image(self.core, image, msg.camera, self.target, self.ground)
            cv2.imwrite(str(self.debug_dir / f"frame_{msg.header.stamp:019d}.png"), picture)
        self.pub.publish(
            Detections(
                header=UNSTAMPED,
                image_stamp=msg.header.stamp,
                detections=list(dets),
                target_color=self.target,
                ground_color=self.ground,
            ),
            msg.header.stamp,
        )
        # every frame: the console and recordings plot it (in-process only when someone reads it)
        selection, stamp = self.core.selection, msg.header.stamp
        if selection is not None and is_read(self.fields_pub):
            # composed, off lockstep: built once motion has its detections (0.05 ms off the path)
            def publish_fields() -> None:
                self.fields_pub.publish(selection.message(stamp), stamp)

            self.after(publish_fields)

    def warm_up(self) -> None:
        """The last frame again, on a core of its own (same configuration, so the same shared
        colour table; this node's core and its state untouched, the result thrown away): run
        just before the next frame, it finds vision's code and tables in the caches."""
        if self.last is None:
            return
        if self._warm is None:
            self._warm = VisionCore(self.config)
        self._warm.process(*self.last, self.target, self.ground, 0)


def build(node: ServiceNode, settings: VisionSettings) -> None:
    use_opencv_threads()
    vision = VisionNode(node, settings)
    if node.time_mode is TimeMode.LOCKSTEP:

        def fire(_tick, msgs):
            vision.on_behaviors(msgs["org/behaviors"])
            vision.on_frame(msgs["camera/image"])

        node.on_tick(INPUTS, fire)
    else:  # process every frame as soon as it arrives: lowest latency
        node.subscribe("org/behaviors", lambda m, _k: vision.on_behaviors(m))
        node.subscribe("camera/image", lambda m, _k: vision.on_frame(m))
        if vision.composite is not None:  # run when the composite keeps warm (--low-latency)
            vision.composite.on_warm_up(node.robot, vision.warm_up)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", type=Path, help="colour thresholds file (TOML); default: built in"
    )
    parser.add_argument(
        "--debug-dir",
        type=Path,
        metavar="DIR",
        help="write debug pictures (regions, centroids, angles, distances) here",
    )
    parser.add_argument(
        "--debug-every", type=int, default=10, metavar="N", help="one debug picture every N frames"
    )
