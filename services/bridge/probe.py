"""``--probe``: open the port, print the firmware versions and one reading of every sensor, in
SI and raw. No bus. Exit 0, or 1 with a message that says what to check."""

from __future__ import annotations

import math
import sys
from typing import TextIO, TypeVar

from nad.services.bridge.odometry import WHEEL_BASE
from nad.services.bridge.protocol import replies as r
from nad.services.bridge.protocol import units
from nad.services.bridge.protocol.errors import (
    ErrorReply,
    KheperaProtocolError,
    LinkClosed,
    LinkTimeout,
)
from nad.services.bridge.protocol.requests import (
    GripperVersion,
    ReadAmbient,
    ReadArm,
    ReadEncoders,
    ReadGripper,
    ReadObjectSensor,
    ReadProximity,
    ReadResistivity,
    ReadSpeed,
    ReadVersion,
    Request,
)
from nad.services.bridge.transport import KheperaLink

EXIT_OK, EXIT_FAILED = 0, 1
R = TypeVar("R", bound=r.Reply)


def _ask(link: KheperaLink, request: Request, answer: type[R]) -> R:
    """The reply to ``request``; its type is the one the request parses (a wrong one is a bug)."""
    reply = link.request(request)
    assert isinstance(reply, answer)
    return reply


def _line(out: TextIO, label: str, text: str) -> None:
    print(f"{label:<16}{text}", file=out)


def _print_basics(link: KheperaLink, out: TextIO) -> None:
    version = _ask(link, ReadVersion(), r.VersionReply)
    _line(
        out,
        "firmware",
        f"bios {version.bios}, protocol {version.protocol}   raw B -> "
        f"b,{version.bios},{version.protocol}",
    )
    prox = _ask(link, ReadProximity(), r.ProximityReading)
    angles = ", ".join(f"{a:g}" for a in units.IR_ANGLES_DEG)
    _line(out, "proximity", f"raw {list(prox.values)} (0-1023, larger = nearer) at [{angles}] deg")
    ambient = _ask(link, ReadAmbient(), r.AmbientReading)
    _line(out, "ambient", f"raw {list(ambient.values)} (smaller = brighter, ~500 dark)")
    enc = _ask(link, ReadEncoders(), r.EncoderReading)
    _line(
        out,
        "encoders",
        f"left {units.m_from_pulses(enc.left):.5f} m, right "
        f"{units.m_from_pulses(enc.right):.5f} m   raw h,{enc.left},{enc.right}",
    )
    speed = _ask(link, ReadSpeed(), r.SpeedReading)
    vl, vr = units.mps_from_speed_units(speed.left), units.mps_from_speed_units(speed.right)
    _line(
        out,
        "wheel speeds",
        f"left {vl:.3f} m/s, right {vr:.3f} m/s (v {(vl + vr) / 2:.3f} m/s, "
        f"omega {(vr - vl) / WHEEL_BASE:.3f} rad/s)   raw e,{speed.left},{speed.right}",
    )


def _print_gripper(link: KheperaLink, out: TextIO) -> None:
    try:
        version = link.request(GripperVersion())
    except ErrorReply as error:
        _line(out, "gripper", f"no gripper turret answering ({error})")
        return
    assert isinstance(version, r.GripperVersionReply)
    _line(
        out,
        "gripper",
        f"version {version.version}, revision {version.revision}   raw T,1,B -> "
        f"t,1,b,{version.version},{version.revision}",
    )
    arm = _ask(link, ReadArm(), r.ArmPosition)
    fingers = _ask(link, ReadGripper(), r.GripperPosition)
    sensor = _ask(link, ReadObjectSensor(), r.ObjectSensor)
    resist = _ask(link, ReadResistivity(), r.Resistivity)
    _line(
        out,
        "arm",
        f"{units.arm_fraction_from_position(arm.value):.2f} (0 raised .. 1 lowered)"
        f"   raw {arm.value}",
    )
    _line(
        out,
        "fingers",
        f"opening {units.opening_from_finger_reading(fingers.value):.2f} "
        f"(0 closed .. 1 open)   raw {fingers.value}",
    )
    present = units.object_present_from_sensor(sensor.value)
    _line(
        out,
        "object sensor",
        f"{'object between the fingers' if present else 'nothing'}   raw {sensor.value}",
    )
    holding = units.holding_from_resistivity(resist.value)
    _line(out, "resistivity", f"{'holding' if holding else 'not holding'}   raw {resist.value}")


def probe(
    port: str,
    baudrate: int = 38400,
    timeout_s: float = 0.5,
    out: TextIO | None = None,
    err: TextIO | None = None,
) -> int:
    out = sys.stdout if out is None else out  # looked up per call: redirected streams count
    err = sys.stderr if err is None else err
    if not (timeout_s > 0 and math.isfinite(timeout_s)):
        print(f"nad-bridge: --timeout must be > 0 s, got {timeout_s!r}", file=err)
        return EXIT_FAILED
    link = KheperaLink(port, baudrate=baudrate, timeout=timeout_s)
    try:
        link.open()
    except LinkClosed as error:
        print(
            f"nad-bridge: {error} (is the robot's serial adapter plugged in, and the path right?)",
            file=err,
        )
        return EXIT_FAILED
    try:
        _line(out, "port", f"{port} at {baudrate} baud, 8N2")
        _print_basics(link, out)
        _print_gripper(link, out)
    except LinkTimeout as error:
        print(
            f"nad-bridge: the robot does not answer on {port} ({error}); check that it is on, "
            f"in serial mode, and that --baud matches its jumpers",
            file=err,
        )
        return EXIT_FAILED
    except KheperaProtocolError as error:
        print(
            f"nad-bridge: unexpected answer on {port}: {error} (wrong --baud, or not a "
            f"Khepera II?)",
            file=err,
        )
        return EXIT_FAILED
    finally:
        link.close()
    return EXIT_OK
