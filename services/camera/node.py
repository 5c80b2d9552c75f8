"""``nad-camera``: publish frames of a VideoCapture source with the configured camera model."""

from __future__ import annotations

import argparse
import math
import time

import cv2

from nad.bus_schemas import CameraModel
from nad.bus_schemas.robot import (
    CAMERA_FORWARD,
    CAMERA_HEIGHT,
    CAMERA_HEIGHT_PX,
    CAMERA_HFOV,
    CAMERA_MAX_HEIGHT_PX,
    CAMERA_MAX_WIDTH,
    CAMERA_TILT,
    CAMERA_WIDTH,
)
from nad.services.camera.core import Mounting, camera_image
from nad.services.runtime import Node


def _source(device: str):
    return int(device) if device.isdigit() else device


class FrameSource:
    """Frames from a camera, file or stream, published at the timer's rate."""

    def __init__(self, node: Node, args: argparse.Namespace):
        self.node, self.loop = node, args.loop
        self.cap = cv2.VideoCapture(_source(args.device))
        if not self.cap.isOpened():
            raise ValueError(
                f"--device {args.device!r}: cannot open it as a camera, video file or URL"
            )
        self.mounting = Mounting(
            height=args.height,
            tilt=math.radians(args.tilt),
            hfov=math.radians(args.hfov),
            forward=args.forward,
        )
        self.size = (args.width, args.height_px) if args.width and args.height_px else None
        w, h = self.size or (
            int(self.cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
            int(self.cap.get(cv2.CAP_PROP_FRAME_HEIGHT)),
        )
        if (
            w * h > CAMERA_MAX_WIDTH * CAMERA_MAX_HEIGHT_PX
        ):  # every receiver would drop it as oversize
            self.cap.release()
            raise ValueError(
                f"frames of {w}x{h} are bigger than the bus takes ({CAMERA_MAX_WIDTH}x"
                f"{CAMERA_MAX_HEIGHT_PX}); give a smaller --width and --height-px"
            )
        self.pub = node.publisher("camera/image")
        self.frames = 0
        self.model: CameraModel | None = None  # from the first frame's size

    def grab(self) -> None:
        ok, frame = self.cap.read()
        if not ok:
            if self.loop and self.frames:
                self.cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
                return
            self.node.log.info("end of video source", extra={"fields": {"frames": self.frames}})
            self.node.stop()
            return
        if self.size is not None:
            frame = cv2.resize(frame, self.size, interpolation=cv2.INTER_AREA)
        if self.model is None:
            self.model = self.mounting.model(frame.shape[1], frame.shape[0])
        self.pub.publish(camera_image(frame, time.time_ns(), self.model))
        self.frames += 1


def build(node: Node, args: argparse.Namespace):
    if not args.fps > 0:
        raise ValueError(f"--fps must be > 0, got {args.fps}")
    source = FrameSource(node, args)
    node.every(1.0 / args.fps, source.grab)
    return source.cap.release


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--device", required=True, help="camera index (0), video file or stream URL"
    )
    parser.add_argument(
        "--fps", type=float, default=22.0, help="frames per second to publish (default 22)"
    )
    parser.add_argument(
        "--width",
        type=int,
        default=CAMERA_WIDTH,
        help="resize to this width (default %(default)s; 0 = as is)",
    )
    parser.add_argument(
        "--height-px",
        type=int,
        default=CAMERA_HEIGHT_PX,
        help="resize to this height (default %(default)s)",
    )
    parser.add_argument(
        "--height",
        type=float,
        default=CAMERA_HEIGHT,
        help="camera height above the floor, m (default %(default)s)",
    )
    parser.add_argument(
        "--tilt",
        type=float,
        default=math.degrees(CAMERA_TILT),
        help="downward tilt, degrees (default %(default).2f)",
    )
    parser.add_argument(
        "--hfov",
        type=float,
        default=math.degrees(CAMERA_HFOV),
        help="horizontal field of view, degrees (default %(default)g)",
    )
    parser.add_argument(
        "--forward",
        type=float,
        default=CAMERA_FORWARD,
        help="ahead of the robot's centre, m (default %(default)s)",
    )
    parser.add_argument("--loop", action="store_true", help="restart a video file at its end")
