"""What the console knows about the bus itself: the router link, the services alive (liveliness
tokens), the bridge's serial link, and when each topic last spoke and how fast."""

from __future__ import annotations

from collections import deque
from typing import Any

from nad.bus_schemas import BridgeStatus

TOPICS = (
    "org/state",
    "org/behaviors",
    "org/goal/status",
    "camera/image",
    "vision/detections",
    "sim/truth",
    "sensors/odometry",
    "bridge/status",
)
EVENT_TOPICS = ("org/goal/status",)  # sent on change only: silence there is not staleness
RATE_WINDOW_S = 2.0


class BusHealth:
    """Plain state, no lock: the console core guards it with its own."""

    def __init__(self, endpoints: tuple[str, ...], now: float):
        self.endpoints = endpoints
        self.recv: dict[str, deque] = {t: deque(maxlen=200) for t in TOPICS}
        self.counts = dict.fromkeys(TOPICS, 0)
        self.bridge: BridgeStatus | None = None
        self.connected: bool | None = None
        self.since = now
        self.alive: dict[str, set[str]] = {}  # service -> zids alive
        self.alive_since: dict[str, float] = {}

    def seen(self, topic: str, now: float) -> None:
        self.recv[topic].append(now)
        self.counts[topic] += 1

    def last(self, topic: str) -> float | None:
        times = self.recv[topic]
        return times[-1] if times else None

    def on_alive(self, service: str, zid: str, alive: bool, now: float) -> None:
        zids = self.alive.setdefault(service, set())
        was = bool(zids)
        (zids.add if alive else zids.discard)(zid)
        if bool(zids) != was:
            self.alive_since[service] = now

    def on_bus(self, connected: bool, now: float) -> bool:
        """Record the router link; True when it changed."""
        if connected == self.connected:
            return False
        self.connected, self.since = connected, now
        if not connected:  # every token went with the router; they come back with it
            for zids in self.alive.values():
                zids.clear()
        return True

    def live(self, service: str) -> bool:
        return bool(self.alive.get(service))

    def banners(self, now: float) -> list[dict[str, str]]:
        out = []
        if self.connected is False:
            out.append(
                {
                    "level": "error",
                    "text": f"bus unreachable: no router at "
                    f"{', '.join(self.endpoints) or 'the configured endpoint'} "
                    f"for {now - self.since:.0f} s; reconnecting",
                }
            )
        elif self.connected:
            for s in sorted(s for s, z in self.alive.items() if not z):
                out.append(
                    {
                        "level": "warn",
                        "text": f"service {s} is gone "
                        f"(for {now - self.alive_since.get(s, now):.0f} s)",
                    }
                )
        b = self.bridge
        if b is not None and b.state != "ok":
            out.append({"level": "warn", "text": f"bridge {b.state} on {b.port}: {b.message}"})
        return out

    def topic_rates(self, now: float) -> list[dict[str, Any]]:
        out = []
        for t, times in self.recv.items():
            recent = [x for x in times if now - x <= RATE_WINDOW_S]
            span = recent[-1] - recent[0] if len(recent) > 2 else 0.0
            hz = (len(recent) - 1) / span if span > 0 else 0.0
            out.append(
                {
                    "topic": t,
                    "age": round(now - times[-1], 2) if times else None,
                    "hz": round(hz, 1),
                    "count": self.counts[t],
                    "event": t in EVENT_TOPICS,
                }
            )
        return out

    def snapshot(self, now: float) -> dict[str, Any]:
        b = self.bridge
        return {
            "now": now,
            "bus": {
                "connected": self.connected,
                "endpoints": list(self.endpoints),
                "since": self.since,
            },
            "services": [
                {"name": s, "alive": bool(z), "since": self.alive_since.get(s)}
                for s, z in sorted(self.alive.items())
            ],
            "topics": self.topic_rates(now),
            "bridge": None
            if b is None
            else {
                "state": b.state,
                "port": b.port,
                "message": b.message,
                "timeouts": b.timeouts,
                "errors": b.errors,
                "reconnects": b.reconnects,
            },
        }
