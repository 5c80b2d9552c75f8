"""The console's pure core: bus messages in, the JSON frames the page draws out.

The node feeds messages on its thread; the web server asks for frames on its own. A frame holds
only the channels that changed since the client's last frame, and always their newest value:
a client that falls behind skips states instead of lagging (``frame`` takes the client's cursor).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from nad.bus_schemas import (
    Behaviors,
    BridgeStatus,
    CameraImage,
    Detections,
    GoalStatus,
    NeuralFields,
    Odometry,
    OrgState,
    SceneMemoryState,
    SimTruth,
)
from nad.services.console.camera_view import jpeg_b64, overlay
from nad.services.console.channel_json import (
    fields_json,
    memory_json,
    pose_json,
    rounded,
    state_json,
)
from nad.services.console.health import BusHealth

CHANNELS = ("state", "behaviors", "goal", "camera", "world", "memory", "health", "fields")
MAX_INTERVALS = 600  # Gantt bars kept (oldest closed ones go first)
MAX_TRAIL = 4000  # trail points kept
TRAIL_STEP = 0.005  # m between trail points
TRUTH_FRESH_S = 2.0  # sim/truth this recent wins over odometry
ORG_FRESH_S = 2.0  # org/state this recent means an organization (or a replay) is publishing
GOAL_HISTORY = 30


@dataclass
class Cursor:
    """What one client has been sent."""

    versions: dict[str, int] = field(default_factory=dict)
    trail: tuple[int, int] = (-1, 0)  # (epoch, points sent)
    skipped_states: int = 0


class ConsoleCore:
    """The console's state without I/O: the newest message of every watched key, bus health and
    liveliness, and the versioned channels the web page polls."""

    def __init__(
        self,
        network: dict[str, Any],
        *,
        replay: bool = False,
        endpoints: tuple[str, ...] = (),
        clock=time.time,
    ):
        self.network = network
        self.replay = replay
        self.clock = clock
        self._lock = threading.Lock()
        self._versions = dict.fromkeys(CHANNELS, 0)
        self.health = BusHealth(endpoints, clock())
        self.state: OrgState | None = None
        self.state_recv = 0.0
        self.behaviors: Behaviors | None = None
        self.intervals: list[dict[str, Any]] = []
        self._open: dict[int, dict[str, Any]] = {}
        self.marks: list[dict[str, Any]] = []
        self.goals: deque[dict[str, Any]] = deque(maxlen=GOAL_HISTORY)
        self.image: CameraImage | None = None
        self.detections: Detections | None = None
        self.fields: NeuralFields | None = None
        self._jpeg: tuple[tuple[int, int], str | None] | None = None  # ((seq, stamp), JPEG)
        self.truth: SimTruth | None = None
        self.odometry: Odometry | None = None
        self.memory: SceneMemoryState | None = None
        self.trail: list[tuple[float, float]] = []
        self.trail_epoch = 0
        self._trail_source = ""
        self.dropped = 0

    # ---- inputs (node thread) -------------------------------------------------------------
    def _bump(self, channel: str) -> None:
        self._versions[channel] += 1

    def _seen(self, topic: str) -> float:
        now = self.clock()
        self.health.seen(topic, now)
        return now

    def on_state(self, msg: OrgState) -> None:
        with self._lock:
            self.state_recv = self._seen("org/state")
            if self.state is not None and msg.step < self.state.step:
                self._reset_run()
            self.state = msg
            self._bump("state")

    def on_behaviors(self, msg: Behaviors) -> None:
        with self._lock:
            self._seen("org/behaviors")
            if self.behaviors is not None and msg.step < self.behaviors.step:
                self._reset_run()
            self.behaviors = msg
            now = {a.index: a for a in msg.active}
            for idx in [i for i in self._open if i not in now]:
                self._open.pop(idx)["end"] = msg.step
            for idx, a in now.items():
                if idx not in self._open:
                    bar = {"index": idx, "label": a.label, "start": msg.step, "end": None}
                    self._open[idx] = bar
                    self.intervals.append(bar)
            if len(self.intervals) > MAX_INTERVALS:
                closed = [b for b in self.intervals if b["end"] is not None]
                drop = {id(b) for b in closed[: len(self.intervals) - MAX_INTERVALS]}
                self.intervals = [b for b in self.intervals if id(b) not in drop]
            self._bump("behaviors")

    def _reset_run(self) -> None:
        """Steps went backwards: a new organization or a replay from the start."""
        self.intervals, self._open, self.marks = [], {}, []
        self.trail, self.trail_epoch = [], self.trail_epoch + 1
        self._bump("world")

    def on_goal_status(self, msg: GoalStatus) -> None:
        with self._lock:
            self._seen("org/goal/status")
            entry = {
                "goal": msg.goal,
                "params": dict(msg.params),
                "state": msg.state,
                "step": msg.step,
                "time": self.clock(),
            }
            self.goals.append(entry)
            self.marks.append({"step": msg.step, "goal": msg.goal, "state": msg.state})
            del self.marks[:-50]
            self._bump("goal")
            self._bump("behaviors")

    def _keep(self, attr: str, msg: object, channel: str, topic: str | None = None) -> None:
        """``msg`` as the latest ``attr`` (``topic`` seen, when it is a health topic); the
        page's ``channel`` changed."""
        with self._lock:
            if topic is not None:
                self._seen(topic)
            setattr(self, attr, msg)
            self._bump(channel)

    def on_image(self, msg: CameraImage) -> None:
        self._keep("image", msg, "camera", "camera/image")

    def on_detections(self, msg: Detections) -> None:
        self._keep("detections", msg, "camera", "vision/detections")

    def on_fields(self, msg: NeuralFields) -> None:
        self._keep("fields", msg, "fields")

    def on_truth(self, msg: SimTruth) -> None:
        with self._lock:
            self._seen("sim/truth")
            if self.truth is not None and msg.tick < self.truth.tick:
                self.trail, self.trail_epoch = [], self.trail_epoch + 1
            self.truth = msg
            self._extend_trail("truth", msg.robot.x, msg.robot.y)
            self._bump("world")

    def on_odometry(self, msg: Odometry) -> None:
        with self._lock:
            now = self._seen("sensors/odometry")
            self.odometry = msg
            truth_at = self.health.last("sim/truth")
            if self.truth is None or truth_at is None or now - truth_at > TRUTH_FRESH_S:
                self._extend_trail("odometry", msg.x, msg.y)
                self._bump("world")

    def _extend_trail(self, source: str, x: float, y: float) -> None:
        if source != self._trail_source:
            self._trail_source, self.trail, self.trail_epoch = source, [], self.trail_epoch + 1
        if self.trail and abs(x - self.trail[-1][0]) + abs(y - self.trail[-1][1]) < TRAIL_STEP:
            return
        self.trail.append((rounded(x), rounded(y)))
        if len(self.trail) > MAX_TRAIL:  # thin out the old half rather than forget the start
            half = len(self.trail) // 2
            self.trail = self.trail[:half:2] + self.trail[half:]
            self.trail_epoch += 1

    def on_memory(self, msg: SceneMemoryState) -> None:
        # not a health topic: a run without motion has no memory to miss
        self._keep("memory", msg, "memory")

    def on_bridge(self, msg: BridgeStatus) -> None:
        with self._lock:
            self._seen("bridge/status")
            self.health.bridge = msg
            self._bump("health")

    def on_alive(self, service: str, zid: str, alive: bool) -> None:
        with self._lock:
            self.health.on_alive(service, zid, alive, self.clock())
            self._bump("health")

    def on_bus(self, connected: bool) -> None:
        with self._lock:
            if self.health.on_bus(connected, self.clock()):
                self._bump("health")

    def tick_health(self, dropped: int = 0) -> None:
        """Refresh the ages and rates the page shows (called a few times a second)."""
        with self._lock:
            self.dropped = dropped
            self._bump("health")

    # ---- derived state ----------------------------------------------------------------------
    def goal_control(self) -> tuple[bool, str]:
        """Whether the page may set goals, and why not."""
        if self.replay:
            return (
                False,
                "replay: goal controls are disabled (the console was started with --replay)",
            )
        if self.health.live("organization"):
            return True, ""
        gone_at = self.health.alive_since.get("organization", float("-inf"))
        fresh = self.state is not None and self.clock() - self.state_recv < ORG_FRESH_S
        if fresh and self.state_recv > gone_at + 0.5:  # states still coming after it left
            return False, (
                "replay: org/state arrives but no organization service is alive "
                "(a recording played with nad replay); goal controls are disabled"
            )
        return False, "no organization service is alive: goals cannot be set"

    def network_check(self) -> str | None:
        """Why the org/state does not fit the console's network file, or None."""
        if self.state is None:
            return None
        n = self.network["n"]
        if len(self.state.u) != n or len(self.state.m) != n:
            return (
                f"org/state has {len(self.state.u)} neurons, the console's network file "
                f"{self.network['path']} has {n}: start the console with the organization's --network"
            )
        if self.state.network and self.state.network != self.network["sha256"]:
            return (
                f"org/state comes from network {self.state.network[:12]}, the console shows "
                f"{self.network['sha256'][:12]} ({self.network['path']}): labels may not match"
            )
        return None

    def banners(self) -> list[dict[str, str]]:
        problem = self.network_check()
        return self.health.banners(self.clock()) + (
            [{"level": "warn", "text": problem}] if problem else []
        )

    # ---- frames (web thread) ------------------------------------------------------------------
    def frame(self, cursor: Cursor) -> dict[str, Any] | None:
        """The channels that changed since ``cursor`` (updated in place), or None."""
        with self._lock:
            changed = [c for c in CHANNELS if self._versions[c] != cursor.versions.get(c)]
            if not changed:
                return None
            if "state" in changed and "state" in cursor.versions:
                cursor.skipped_states += self._versions["state"] - cursor.versions["state"] - 1
            out: dict[str, Any] = {}
            for c in changed:
                data = getattr(self, f"_ch_{c}")(cursor)
                if data is not None:
                    out[c] = data
                cursor.versions[c] = self._versions[c]
            image = self.image if "camera" in out else None
        if image is not None:  # encode outside the lock: the node thread keeps going meanwhile
            out["camera"]["jpeg"] = self._encoded(image)
        return out or None

    def _encoded(self, image: CameraImage) -> str | None:
        key = (image.header.seq, image.header.stamp)
        if self._jpeg is None or self._jpeg[0] != key:
            self._jpeg = (key, jpeg_b64(image))
        return self._jpeg[1]

    def _ch_state(self, _cursor: Cursor) -> dict[str, Any] | None:
        return None if self.state is None else state_json(self.state, self.state_recv)

    def _ch_behaviors(self, _cursor: Cursor) -> dict[str, Any] | None:
        b = self.behaviors
        return {
            "step": None if b is None else b.step,
            "active": []
            if b is None
            else [
                {"index": a.index, "label": a.label, "activation": rounded(a.activation, 3)}
                for a in b.active
            ],
            "target_color": None if b is None else b.target_color,
            "ground_color": None if b is None else b.ground_color,
            # copies: the page's JSON is written outside the lock, while the node thread
            # goes on closing bars
            "intervals": [dict(x) for x in self.intervals],
            "marks": list(self.marks),
        }

    def _ch_goal(self, _cursor: Cursor) -> dict[str, Any]:
        return {"history": list(self.goals)}

    def _ch_camera(self, _cursor: Cursor) -> dict[str, Any] | None:
        img, det = self.image, self.detections
        if img is None and det is None:
            return None
        return {
            "seq": None if img is None else img.header.seq,
            "width": None if img is None else img.width,
            "height": None if img is None else img.height,
            "detections": [] if det is None else overlay(det, img),
            "target_color": None if det is None else det.target_color,
            "ground_color": None if det is None else det.ground_color,
        }

    def _ch_fields(self, _cursor: Cursor) -> dict[str, Any] | None:
        return None if self.fields is None else fields_json(self.fields)

    def _ch_world(self, cursor: Cursor) -> dict[str, Any] | None:
        epoch, sent = cursor.trail
        start = sent if epoch == self.trail_epoch else 0
        cursor.trail = (self.trail_epoch, len(self.trail))
        base: dict[str, Any] = {
            "trail_epoch": self.trail_epoch,
            "trail_start": start,
            "trail": self.trail[start:],
            "source": self._trail_source or None,
        }
        t, o = self.truth, self.odometry
        if self._trail_source == "truth" and t is not None:
            base.update(
                robot=pose_json(t.robot),
                bricks=[
                    {
                        "name": b.name,
                        "color": b.color,
                        **pose_json(b.pose),
                        "grasped": b.grasped,
                        "patch": b.patch,
                    }
                    for b in t.bricks
                ],
                arm=rounded(t.arm, 3),
                opening=rounded(t.opening, 3),
                tick=t.tick,
                movers=[{"name": m.name, "x": rounded(m.x), "y": rounded(m.y)} for m in t.movers],
            )
        elif o is not None:
            base.update(robot=pose_json(o), bricks=[])
        else:
            return None
        return base

    def _ch_memory(self, _cursor: Cursor) -> dict[str, Any] | None:
        return None if self.memory is None else memory_json(self.memory)

    def _ch_health(self, cursor: Cursor) -> dict[str, Any]:
        enabled, reason = self.goal_control()
        return {
            **self.health.snapshot(self.clock()),
            "goal_enabled": enabled,
            "goal_reason": reason,
            "banners": self.banners(),
            "network_problem": self.network_check(),
            "dropped": self.dropped,
            "skipped_states": cursor.skipped_states,
        }
