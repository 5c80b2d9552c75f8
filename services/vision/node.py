"""The vision node: camera frames in, per-colour detections out (stamped with the frame's time).

The target and ground colours come from org/behaviors; in lockstep they are the previous
tick's (lag 1), because organization itself waits for this tick's detections.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bus_schemas import Behaviors, CameraImage
from services.runtime import Node, TimeMode
from services.vision.config import load_vision_config
from services.vision.core import VisionCore, image_from_message


def build(node: Node, args: argparse.Namespace) -> None:
    core = VisionCore(load_vision_config(args.config) if args.config else None)
    pub = node.publisher("vision/detections")
    colours = {"target": None, "ground": None}

    def on_behaviors(msg: Behaviors | None) -> None:
        if msg is not None:
            colours["target"], colours["ground"] = msg.target_color, msg.ground_color

    def on_frame(msg: CameraImage | None) -> None:
        if msg is None:
            return
        try:
            image = image_from_message(msg)
        except ValueError as err:
            node.malformed[node.key("camera/image")] += 1
            node.log.warning(f"dropped camera frame: {err}")
            return
        dets = core.process(image, msg.camera, colours["target"], colours["ground"])
        pub.send(stamp=msg.header.stamp, image_stamp=msg.header.stamp, detections=list(dets),
                 target_color=colours["target"], ground_color=colours["ground"])

    if node.time_mode is TimeMode.LOCKSTEP:
        def fire(_tick, msgs):
            on_behaviors(msgs["org/behaviors"])
            on_frame(msgs["camera/image"])

        node.on_tick({"camera/image": 0, "org/behaviors": 1}, fire)
    else:  # process every frame as soon as it arrives: lowest latency
        node.subscribe("org/behaviors", lambda m, _k: on_behaviors(m))
        node.subscribe("camera/image", lambda m, _k: on_frame(m))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="colour thresholds file (TOML); default: built in")
