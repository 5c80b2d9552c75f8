"""``nad export ros2 RUN.mcap -o OUT.mcap``: a recording for ROS 2 tools."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nad.services.ros2.settings import Ros2Settings
from nad.services.runtime.option_fields import add_field_options

EXIT_USAGE = 2


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export",
        help="convert a recording for other tools (ros2: a rosbag2 MCAP file)",
        description="Convert a recording into another tool's format.",
    )
    formats = p.add_subparsers(dest="format", metavar="FORMAT", required=True)
    r = formats.add_parser(
        "ros2",
        help="a rosbag2 MCAP file (CDR) for ros2 bag, rviz2, PlotJuggler",
        description="Write a recording as a rosbag2-compatible MCAP file: profile ros2, ros2msg "
        "schemas, CDR messages. Camera -> sensor_msgs/Image + CameraInfo, IR -> one "
        "sensor_msgs/Range per sensor, odometry -> nav_msgs/Odometry, wheel commands -> "
        "geometry_msgs/Twist, /tf and /tf_static (world -> robot -> camera), /clock, "
        "/rosout (the log lines), the "
        "network's state, behaviors, goal status and detections as nad_msgs types "
        "(services/ros2/msg). Needs the ros2 extra: pip install 'nad[ros2]'.",
    )
    r.add_argument(
        "recording", metavar="RUN.mcap", help="recording (.mcap), split-set base, or directory"
    )
    r.add_argument(
        "-o", "--output", metavar="OUT.mcap", required=True, help="the rosbag2 MCAP file to write"
    )
    r.add_argument("--robot", help="the robot to export (default: the recording's only robot)")
    add_field_options(r, Ros2Settings, names=("namespace",))
    r.add_argument("--force", action="store_true", help="overwrite OUT.mcap if it exists")
    r.set_defaults(func=run_export_ros2)


def run_export_ros2(args: argparse.Namespace) -> int:
    try:
        from nad.services.ros2.export import export_ros2
    except ModuleNotFoundError as err:
        print(
            f"nad export ros2: {err.name} is missing; install the ros2 extra: pip install 'nad[ros2]'",
            file=sys.stderr,
        )
        return EXIT_USAGE
    from nad.services.recorder.errors import RecordingError

    out = Path(args.output)
    if out.suffix != ".mcap":
        print(f"nad export ros2: -o {out}: the output must end in .mcap", file=sys.stderr)
        return EXIT_USAGE
    if out.exists() and not args.force:
        print(f"nad export ros2: -o {out} exists; pass --force to overwrite it", file=sys.stderr)
        return EXIT_USAGE

    def progress(messages: int, log_time: int) -> None:
        print(
            f"  {messages} messages written (at {log_time / 1e9:.1f} s)",
            file=sys.stderr,
            flush=True,
        )

    try:
        report = export_ros2(
            args.recording, out, robot=args.robot, namespace=args.namespace, progress=progress
        )
    except (RecordingError, ValueError, OSError) as err:
        print(f"nad export ros2: {err}", file=sys.stderr)
        return EXIT_USAGE
    print(report.format())
    return 0
