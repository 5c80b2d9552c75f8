"""``nad-ros2``: mirror the bus as ROS 2 messages (CDR) under ROS 2 topic names, and optionally
take ``cmd_vel`` in as wheel commands.

Keys are the topic names without their leading slash, the form zenoh-bridge-ros2dds routes to
and from a ROS 2 graph (``/khepera/odom`` <-> ``khepera/odom``); payloads are CDR with
the 4-byte encapsulation header, what a ROS 2 publisher sends. With ``--accept-cmd-vel`` a Twist
on ``<namespace>/cmd_vel`` becomes a WheelCommand on the usual ``cmd/wheels`` key, published by
this node like any other writer, so the bus's access control applies to it as to any other.
"""

from __future__ import annotations

import argparse
from collections import Counter

import zenoh

from nad.services.ros2 import topics as T
from nad.services.ros2.core import FED, Converter
from nad.services.ros2.messages import wheel_command
from nad.services.ros2.settings import Ros2Settings
from nad.services.ros2.types import cdr, from_cdr
from nad.services.runtime import Node
from nad.services.runtime.log import kv
from nad.services.runtime.option_fields import add_field_options, settings_from_args
from nad.services.runtime.publisher import TypedPublisher

CDR = zenoh.Encoding.APPLICATION_CDR


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_field_options(parser, Ros2Settings, names=("accept_cmd_vel",))
    parser.add_argument(
        "--sim-time",
        action="store_true",
        help="stamp the wheel commands and log lines on nad/clock (beside a simulation), "
        "not the wall clock",
    )
    add_field_options(parser, Ros2Settings, names=("namespace", "pose_from"))


def checked(args: argparse.Namespace) -> Ros2Settings:
    return settings_from_args(Ros2Settings, args, robot=args.robot)


class Ros2Adapter:
    """The bus -> CDR mirror, and cmd_vel -> cmd/wheels."""

    def __init__(self, node: Node, settings: Ros2Settings):
        self.node = node
        self.names = settings.names
        self.converter = Converter(
            node.robot,
            settings.pose_from,
            on_malformed=node.drop_malformed,
            namespace=self.names.namespace,
        )
        self.mirrored: Counter[str] = Counter()
        self.commands = 0
        self._pubs: dict[str, zenoh.Publisher] = {}
        for suffix in sorted(FED):
            node.subscribe_raw(node.key(suffix), self.on_bus)
        self.wheels: TypedPublisher | None = None
        if settings.accept_cmd_vel:
            self.wheels = node.publisher("cmd/wheels")
            self.cmd_vel_key = T.zenoh_key(self.names.topic(T.CMD_VEL))
            node.subscribe_raw(self.cmd_vel_key, self.on_cmd_vel)

    def _publisher(self, topic: str) -> zenoh.Publisher:
        pub = self._pubs.get(topic)
        if pub is None:
            # camera frames may drop under congestion (a latest-value topic, as on the bus); the
            # rest block, as control topics do on the bus
            latest = topic in (self.names.topic(T.IMAGE), self.names.topic(T.CAMERA_INFO))
            cc = zenoh.CongestionControl.DROP if latest else zenoh.CongestionControl.BLOCK
            pub = self._pubs[topic] = self.node.require_session().declare_publisher(
                T.zenoh_key(topic), encoding=CDR, congestion_control=cc
            )
        return pub

    def on_bus(self, key: str, payload: bytes, _encoding: str) -> None:
        for m in self.converter.feed(key, payload):  # a malformed payload: one log line, counted
            self._publisher(m.topic).put(cdr(m.msg))
            self.mirrored[m.topic] += 1

    def on_cmd_vel(self, key: str, payload: bytes, _encoding: str) -> None:
        try:
            twist = from_cdr(bytes(payload), "geometry_msgs/msg/Twist")
            cmd = wheel_command(twist)
        except Exception as err:  # rosbags raises struct, index and value errors on bad CDR
            self.node.drop_malformed(key, f"not a geometry_msgs/Twist: {err}")
            return
        if self.wheels is None:  # unreachable: cmd_vel is subscribed only with the publisher made
            return
        self.wheels.publish(cmd)
        self.commands += 1

    def close(self) -> None:
        self.node.log.info(
            "ros2 mirror",
            extra=kv(
                messages=sum(self.mirrored.values()),
                topics=len(self.mirrored),
                cmd_vel=self.commands,
            ),
        )
        for pub in self._pubs.values():
            pub.undeclare()


def build(node: Node, settings: Ros2Settings):
    return Ros2Adapter(node, settings).close
