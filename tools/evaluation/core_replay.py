"""Re-run the pure cores on the inputs recorded in a run and compare with what they published.

Each ``replay_*`` function yields ``(stamp, key, recorded, replayed)`` pairs of plain dicts, in
tick order; :func:`first_difference` turns the first mismatch into a readable report.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgspec

from nad.bus_schemas import Behaviors, GoalRequest, decode, topic_for_key
from nad.services.motion.core import MotionCore
from nad.services.organization.core import OrganizationCore
from nad.services.recorder.reader import open_recording
from nad.services.vision.core import VisionCore, image_from_message

# topic suffix -> stamp -> message (Any: each suffix has its own type, the registry's)
Streams = dict[str, dict[int, Any]]


def load_streams(path: str | Path) -> Streams:
    streams: Streams = defaultdict(dict)
    for rec in open_recording(path):
        t = topic_for_key(rec.key)
        if t is None or t.query:
            continue
        msg: Any = decode(t.type, rec.payload, rec.key)
        streams[t.suffix][msg.header.stamp] = msg
    return streams


def ticks(streams: Streams) -> list[int]:
    return sorted(streams["clock"])


def _body(msg, *fields: str) -> dict:
    # every field, also those a type omits from its JSON when at their default
    d = {f: msgspec.to_builtins(getattr(msg, f)) for f in msg.__struct_fields__}
    return {f: d[f] for f in fields} if fields else {k: v for k, v in d.items() if k != "header"}


def replay_organization(
    streams: Streams, network: str | Path | None = None
) -> Iterator[tuple[int, str, dict, dict]]:
    core = OrganizationCore.from_file(network) if network else OrganizationCore.from_file()
    requests = _goal_requests(streams)
    previous = None
    last_step = 0
    for stamp in ticks(streams):
        for req in requests.pop(last_step, []):  # applied after step N, as the node did
            reply = core.request(req)
            assert reply.accepted, reply.message
        result = core.step(
            gripper=streams["sensors/gripper"].get(stamp),
            detections=streams["vision/detections"].get(stamp),
            motion=streams["motion/state"].get(previous) if previous is not None else None,
            proximity=streams["sensors/proximity"].get(stamp),
        )
        previous = stamp
        last_step = result.step
        state = streams["org/state"].get(stamp)
        if state is not None:
            yield (
                stamp,
                "org/state",
                _body(state, "step", "u", "m"),
                {"step": result.step, "u": result.u.tolist(), "m": result.m.tolist()},
            )
        beh = streams["org/behaviors"].get(stamp)
        if beh is not None:
            yield (
                stamp,
                "org/behaviors",
                _body(beh, "step", "active", "target_color", "ground_color"),
                {
                    "step": result.step,
                    "active": [
                        {"index": i, "label": label, "activation": float(a)}
                        for i, label, a in result.active
                    ],
                    "target_color": result.target_color,
                    "ground_color": result.ground_color,
                },
            )


def _goal_requests(streams: Streams) -> dict[int, list[GoalRequest]]:
    """The goal requests a run received, by the step they took effect in (from GoalStatus)."""
    by_step: dict[int, list] = defaultdict(list)
    for g in sorted(streams["org/goal/status"].values(), key=lambda g: (g.step, g.header.seq)):
        by_step[g.step].append(g)
    requests: dict[int, list[GoalRequest]] = {}
    for step, events in by_step.items():
        started = [g for g in events if g.state == "active"]
        if started:
            g = started[-1]
            requests[step] = [GoalRequest(action="set", goal=g.goal, params=dict(g.params))]
        elif any(g.state == "cancelled" for g in events):
            requests[step] = [GoalRequest(action="cancel")]
    return requests


def replay_vision(streams: Streams) -> Iterator[tuple[int, str, dict, dict]]:
    core = VisionCore()
    previous = None
    for stamp in ticks(streams):
        frame = streams["camera/image"].get(stamp)
        beh: Behaviors | None = (
            streams["org/behaviors"].get(previous) if previous is not None else None
        )
        previous = stamp
        recorded = streams["vision/detections"].get(stamp)
        if frame is None or recorded is None:
            continue
        target = beh.target_color if beh else None
        ground = beh.ground_color if beh else None
        dets = core.process(
            image_from_message(frame), frame.camera, target, ground, frame.header.stamp
        )
        yield (
            stamp,
            "vision/detections",
            _body(recorded, "detections"),
            {"detections": msgspec.to_builtins(list(dets))},
        )


def replay_motion(streams: Streams) -> Iterator[tuple[int, str, dict, dict]]:
    core = MotionCore()
    for stamp in ticks(streams):
        clock = streams["clock"][stamp]
        out = core.step(
            dt=clock.dt,
            behaviors=streams["org/behaviors"].get(stamp),
            detections=streams["vision/detections"].get(stamp),
            proximity=streams["sensors/proximity"].get(stamp),
            odometry=streams["sensors/odometry"].get(stamp),
            gripper=streams["sensors/gripper"].get(stamp),
        )
        for suffix, replayed in (
            ("cmd/wheels", {"left": out.wheels[0], "right": out.wheels[1]}),
            ("cmd/arm", {"position": out.arm}),
            ("cmd/gripper", {"action": out.gripper}),
            ("motion/state", _body(out.state)),
        ):
            recorded = streams[suffix].get(stamp)
            if recorded is not None:
                yield stamp, suffix, _body(recorded, *replayed), replayed


def _diff(a, b, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _diff(a.get(k, "<absent>"), b.get(k, "<absent>"), f"{path}.{k}" if path else k)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        out = []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            out += _diff(x, y, f"{path}[{i}]")
        return out
    return [] if a == b else [f"  {path}: recorded {a!r}, replayed {b!r}"]


def first_difference(pairs) -> str | None:
    """A report of the first message whose replay differs from the recording, or None."""
    n = 0
    for stamp, key, recorded, replayed in pairs:
        n += 1
        if recorded != replayed:
            lines = _diff(recorded, replayed)
            shown = "\n".join(lines[:12]) + (
                f"\n  ... {len(lines) - 12} more" if len(lines) > 12 else ""
            )
            return f"first difference on {key} at t = {stamp / 1e9:.3f} s (message {n}):\n{shown}"
    if n == 0:
        return "nothing to compare: the recording holds none of the outputs"
    return None
