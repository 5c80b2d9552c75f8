"""``nad vision ...``: run the vision core on image files and show its colour configuration."""

from __future__ import annotations

import argparse
import json
import math
import sys

import cv2

from nad.bus_schemas.robot import CAMERA_HEIGHT, CAMERA_HFOV, CAMERA_TILT, CAMERA_VFOV
from nad.services.vision.config import VisionConfigError, load_vision_config
from nad.services.vision.core import VisionCore
from nad.services.vision.debug import debug_image
from nad.services.vision.geometry import default_camera_model


def register(subparsers: argparse._SubParsersAction) -> None:
    vision = subparsers.add_parser(
        "vision",
        help="colour segmentation of camera frames (offline tools)",
        description="Offline tools of the vision core (no bus).",
    )
    sub = vision.add_subparsers(dest="vision_command", metavar="SUBCOMMAND")

    detect = sub.add_parser(
        "detect",
        help="detect coloured regions in image files",
        description="Print one JSON line of Detections per image file (any format OpenCV reads), "
        f"computed with the default camera ({math.degrees(CAMERA_HFOV):g} x "
        f"{math.degrees(CAMERA_VFOV):g} deg, {CAMERA_HEIGHT:g} m high, tilt {CAMERA_TILT:g} rad) "
        "for the image size.",
    )
    detect.add_argument("images", nargs="+", metavar="IMAGE", help="image files (BGR as read)")
    detect.add_argument("--target", metavar="COLOR", help="colour marked role=target")
    detect.add_argument("--ground", metavar="COLOR", help="colour marked role=ground")
    detect.add_argument(
        "--config", metavar="TOML", help="colour thresholds overriding the defaults"
    )
    detect.add_argument(
        "--debug-out", metavar="PNG", help="write an annotated picture (only with a single IMAGE)"
    )
    detect.add_argument("--visible-only", action="store_true", help="omit colours not seen")
    detect.set_defaults(func=_detect)

    colors = sub.add_parser(
        "colors",
        help="print the colour thresholds in use",
        description="Print the segmentation settings and the HSV thresholds of every colour "
        "(OpenCV units: hue 0-179, saturation and value 0-255).",
    )
    colors.add_argument(
        "--config", metavar="TOML", help="colour thresholds overriding the defaults"
    )
    colors.set_defaults(func=_colors)
    from nad.services.vision import calibrate_cli

    calibrate_cli.register(sub)
    vision.set_defaults(func=lambda args: (vision.print_help(), 2)[1])


def _detect(args: argparse.Namespace) -> int:
    try:
        core = VisionCore(load_vision_config(args.config))
    except VisionConfigError as err:
        print(f"nad vision: {err}", file=sys.stderr)
        return 2
    if args.debug_out and len(args.images) != 1:
        print("nad vision: --debug-out needs exactly one IMAGE", file=sys.stderr)
        return 2
    status = 0
    for path in args.images:
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            print(f"nad vision: {path}: not a readable image", file=sys.stderr)
            status = 1
            continue
        camera = default_camera_model(image.shape[1], image.shape[0])
        detections = core.process(image, camera, args.target, args.ground)
        rows = [
            {
                "color": d.color,
                "kind": d.kind,
                "visible": d.visible,
                "role": d.role,
                "angle_deg": round(math.degrees(d.angle), 2),
                "distance_m": round(d.distance, 4),
                "area": round(d.area, 5),
                "bottom_row": d.bottom_row,
                "at_bottom": d.at_bottom,
            }
            for d in detections
            if d.visible or not args.visible_only
        ]
        print(json.dumps({"image": path, "detections": rows}))
        if args.debug_out:
            cv2.imwrite(args.debug_out, debug_image(core, image, camera, args.target, args.ground))
    return status


def _colors(args: argparse.Namespace) -> int:
    try:
        config = load_vision_config(args.config)
    except VisionConfigError as err:
        print(f"nad vision: {err}", file=sys.stderr)
        return 2
    print(f"min_area_px = {config.min_area_px}   open_kernel = {config.open_kernel}")
    print(f"{'colour':12s} {'kind':7s} {'hue':>10s} {'saturation':>11s} {'value':>10s}")
    for c in config.colors:
        wrap = "*" if c.wraps else " "
        print(
            f"{c.name:12s} {c.kind:7s} {c.hue[0]:4d}-{c.hue[1]:<4d}{wrap} "
            f"{c.saturation[0]:4d}-{c.saturation[1]:<4d}  {c.value[0]:4d}-{c.value[1]:<4d}"
        )
    print("* hue range wraps around 0")
    return 0
