"""``nad export ros2``: a recording as a rosbag2 MCAP file (profile ``ros2``, ``ros2msg`` schemas,
CDR messages), which ``ros2 bag play``, rviz2 (through a replayed bag), PlotJuggler, Foxglove and
rosbags read.

Each message keeps its source's log time; header stamps are the bus stamps (sim time under a sim
clock). The file is written beside OUT and renamed into place once complete.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2.metadata import dump_qos_v8

from nad.bus_schemas import robot_of_key, topic
from nad.services.recorder.errors import RecordingError
from nad.services.recorder.reader import open_recording, recording_files
from nad.services.ros2 import topics as T
from nad.services.ros2.core import Converter, PoseSource
from nad.services.ros2.types import STORE, cdr, msgdef

LIBRARY = "nad export ros2"
PROGRESS_S = 2.0  # seconds between progress reports


def _qos(depth: int, durability: QosDurability) -> str:
    """offered_qos_profiles as rosbag2 stores it in an MCAP channel's metadata."""
    zero = QosTime(0, 0)
    return dump_qos_v8(
        [
            Qos(
                QosHistory.KEEP_LAST,
                depth,
                QosReliability.RELIABLE,
                durability,
                zero,
                zero,
                QosLiveliness.AUTOMATIC,
                zero,
                False,
            )
        ]
    )


# /tf_static is latched (transient local), as tf2's static broadcaster offers it; the rest volatile
QOS_STATIC = _qos(1, QosDurability.TRANSIENT_LOCAL)
QOS_DEFAULT = _qos(10, QosDurability.VOLATILE)


@dataclass
class ExportReport:
    """What `nad export ros2` wrote: the bag, the messages per topic and the malformed payloads
    skipped."""

    out: Path
    robot: str
    pose_source: PoseSource
    messages: int = 0
    topics: Counter[str] = field(default_factory=Counter)
    malformed: int = 0

    def format(self) -> str:
        distro = STORE.value.split("_")[-1]
        lines = [
            f"wrote {self.out}: {self.messages} messages on {len(self.topics)} topics "
            f"(robot {self.robot}, tf from {self.pose_source}, types of ROS 2 {distro})"
        ]
        lines += [f"  {t}  {n}" for t, n in sorted(self.topics.items())]
        if self.malformed:
            lines.append(f"  {self.malformed} malformed source messages dropped")
        return "\n".join(lines)


def recorded_keys(src: str | Path) -> set[str]:
    """The channel topics (bus keys) of a recording, from its files' summaries."""
    keys: set[str] = set()
    for path in recording_files(src):
        with open(path, "rb") as f:
            try:
                summary = make_reader(f).get_summary()
            except Exception as err:  # mcap raises several kinds for a cut or foreign file
                raise RecordingError(f"{path}: not a finished MCAP file ({err})") from None
        if summary is not None:
            keys |= {c.topic for c in summary.channels.values()}
    return keys


def pick_robot(keys: set[str], robot: str | None) -> str:
    robots = sorted({r for k in keys if (r := robot_of_key(k)) is not None})
    if robot is not None:
        if robot not in robots:
            raise ValueError(
                f"--robot {robot!r}: the recording has no messages of it "
                f"(robots in it: {', '.join(robots) or 'none'})"
            )
        return robot
    if len(robots) != 1:
        raise ValueError(
            f"the recording has {len(robots)} robots ({', '.join(robots) or 'none'}): "
            f"name one with --robot"
        )
    return robots[0]


def export_ros2(
    src: str | Path,
    out: str | Path,
    *,
    robot: str | None = None,
    namespace: str = "",
    progress: Callable[[int, int], None] | None = None,
) -> ExportReport:
    """Write ``src`` (a recording) as a rosbag2 MCAP file ``out``; ``progress(messages, log_time)``
    is called now and then. Raises RecordingError (unreadable source) or ValueError (no robot)."""
    out = Path(out)
    keys = recorded_keys(src)
    robot = pick_robot(keys, robot)
    has_truth = topic("sim/truth").key(robot) in keys
    pose_source: PoseSource = "truth" if has_truth else "odometry"
    converter = Converter(robot, pose_source, namespace=namespace)
    report = ExportReport(out, robot, pose_source)
    partial = out.with_name(out.name + ".partial")
    try:
        with open(partial, "wb") as f:
            _write(f, src, converter, report, progress)
        os.replace(partial, out)
    finally:
        partial.unlink(missing_ok=True)
    report.malformed = sum(converter.malformed.values())
    return report


def _write(f, src, converter: Converter, report: ExportReport, progress) -> None:
    writer = Writer(f, compression=CompressionType.ZSTD)
    writer.start(profile="ros2", library=LIBRARY)
    schemas: dict[str, int] = {}
    channels: dict[str, int] = {}
    next_report = time.monotonic() + PROGRESS_S
    for rec in open_recording(src, order="log_time"):
        for m in converter.feed(rec.key, rec.payload):
            channel = channels.get(m.topic)
            if channel is None:
                typename = m.typename
                if typename not in schemas:
                    schemas[typename] = writer.register_schema(
                        typename, "ros2msg", msgdef(typename).encode()
                    )
                qos = QOS_STATIC if m.topic == T.TF_STATIC else QOS_DEFAULT
                channel = channels[m.topic] = writer.register_channel(
                    m.topic, "cdr", schemas[typename], {"offered_qos_profiles": qos}
                )
            writer.add_message(
                channel,
                log_time=rec.log_time,
                data=cdr(m.msg),
                publish_time=rec.log_time,
                sequence=report.topics[m.topic],
            )
            report.topics[m.topic] += 1
            report.messages += 1
        if progress is not None and time.monotonic() >= next_report:
            next_report = time.monotonic() + PROGRESS_S
            progress(report.messages, rec.log_time)
    writer.finish()
