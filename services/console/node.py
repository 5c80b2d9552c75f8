"""The console node: subscribes to what the page shows and serves the page.

Zenoh callbacks (subscriptions via the runtime's Node, the liveliness subscriber here) only
enqueue; the node thread feeds the core; the web thread reads frames from the core.
"""

from __future__ import annotations

import argparse
import contextlib
import queue
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nad.bus_schemas import GoalRequest, MalformedMessage
from nad.services.console.calibration import Calibration
from nad.services.console.core import ConsoleCore
from nad.services.console.network_view import load_description
from nad.services.console.scene import PALETTE, describe_scenario
from nad.services.console.server import ConsoleServer, bind
from nad.services.runtime import Node
from nad.services.runtime.liveliness import ALIVE_PREFIX
from nad.services.runtime.web_access import WebAccess, is_loopback
from nad.services.vision.config import load_vision_config

GOAL_TIMEOUT_S = 3.0


@dataclass(frozen=True)
class ConsoleSettings:
    """The console's checked options: the network and arena descriptions for the page, where the web
    server listens and who may reach it."""

    network_file: Path
    network: dict[str, Any]  # the network's description for the page
    arena: dict[str, Any] | None  # the scenario's, if one was named
    http_host: str = "127.0.0.1"
    port: int = 8080
    replay: bool = False
    access: WebAccess = WebAccess()
    calibration: Calibration | None = None  # None: a session in a temporary folder


def checked(args: argparse.Namespace) -> ConsoleSettings:
    """The network and the scenario read and described before the bus is opened; the web
    access rules (WebAccessError, a ValueError: exit 2 naming the option)."""
    access = WebAccess.for_server(args.http_host, args.allow_host, args.allow_origin, args.token)
    _, network = load_description(args.network)
    arena = describe_scenario(args.scenario) if args.scenario else None
    calibration = Calibration(
        load_vision_config(args.vision_config), args.calibration_dir, args.vision_config
    )  # VisionConfigError, MarksError: ValueErrors
    return ConsoleSettings(
        args.network, network, arena, args.http_host, args.port, args.replay, access, calibration
    )


def _message_only(handler: Callable[[Any], None]) -> Callable[[Any, str], None]:
    """A subscription callback that hands ``handler`` the message and not its key."""
    return lambda msg, _key: handler(msg)


def _serving_url(node: Node, sock, settings: ConsoleSettings) -> str:
    """The page's address; a warning when it is served beyond loopback."""
    host, port = sock.getsockname()[:2]
    if not is_loopback(settings.http_host):
        node.log.warning(
            f"serving on {settings.http_host}, not only loopback: whoever has the token "
            "and reaches this machine on that port can watch the robot and set its goals; "
            f"accepted host names: {', '.join(sorted(settings.access.hosts))}"
        )
    return f"http://{'[' + host + ']' if ':' in host else host}:{port}/"


def _say_calibration(server: ConsoleServer) -> None:
    """Where a resumed calibration folder is and what it holds (nothing before a first grab)."""
    calib = server.calibration.state()
    if calib["folder"]:
        print(
            f"nad console: calibration in {calib['folder']} ({len(calib['frames'])} frames, "
            f"{len(calib['marks'])} marks)",
            flush=True,
        )


def build(node: Node, settings: ConsoleSettings):
    network, arena = settings.network, settings.arena
    sock = bind(settings.http_host, settings.port)
    core = ConsoleCore(network, replay=settings.replay, endpoints=tuple(node.settings.connect))
    for suffix, handler in (
        ("org/state", core.on_state),
        ("org/behaviors", core.on_behaviors),
        ("org/goal/status", core.on_goal_status),
        ("camera/image", core.on_image),
        ("vision/detections", core.on_detections),
        ("vision/fields", core.on_fields),
        ("sim/truth", core.on_truth),
        ("sensors/odometry", core.on_odometry),
        ("bridge/status", core.on_bridge),
        ("motion/memory", core.on_memory),
    ):
        node.subscribe(suffix, _message_only(handler))

    liveliness = _follow_the_bus(node, core)

    hello = {
        "network": network,
        "arena": arena,
        "palette": PALETTE,
        "robot": node.robot,
        "replay": settings.replay,
        "bus": list(node.settings.connect),
    }
    server = ConsoleServer(core, hello, _goal_sender(node), settings.access, settings.calibration)
    server.start(sock)
    url = _serving_url(node, sock, settings)
    print(f"nad console: {url}{settings.access.url_suffix()}", flush=True)
    node.log.info(
        "console serving", extra={"fields": {"url": url, "network": str(settings.network_file)}}
    )
    _say_calibration(server)

    def cleanup() -> None:
        server.stop()
        with contextlib.suppress(Exception):
            liveliness.undeclare()

    return cleanup


def _follow_the_bus(node: Node, core: ConsoleCore):
    """The robot's services' liveliness, the bus link and the dropped count, fed to the core
    every 0.1 s; the liveliness subscriber (undeclared at cleanup)."""
    alive_events: queue.SimpleQueue = queue.SimpleQueue()
    prefix = f"{ALIVE_PREFIX}/{node.robot}/"
    liveliness = (
        node.require_session()
        .liveliness()
        .declare_subscriber(
            f"{prefix}*/*", lambda s: alive_events.put((str(s.key_expr), str(s.kind))), history=True
        )
    )

    def housekeeping() -> None:
        while True:
            try:
                key, kind = alive_events.get_nowait()
            except queue.Empty:
                break
            parts = key[len(prefix) :].split("/")
            if len(parts) == 2:
                core.on_alive(parts[0], parts[1], alive=not kind.endswith("DELETE"))
        info = node.require_session().info
        core.on_bus(bool(list(info.routers_zid()) or list(info.peers_zid())))
        core.tick_health(dropped=node.drops.total() - node.drops.handler_errors)

    node.every(0.1, housekeeping)
    return liveliness


def _goal_sender(node: Node) -> Callable[[GoalRequest], dict[str, Any]]:
    """The web page's goal request, sent to the organization; its reply (or why none) for the page."""

    def send_goal(req: GoalRequest) -> dict[str, Any]:
        try:
            reply = node.request("org/goal", req, timeout_s=GOAL_TIMEOUT_S)
        except (TimeoutError, RuntimeError, MalformedMessage) as err:
            return {"accepted": False, "message": str(err)}
        node.log.info(("accepted: " if reply.accepted else "rejected: ") + reply.message)
        return {
            "accepted": reply.accepted,
            "message": reply.message,
            "goal": reply.goal,
            "params": dict(reply.params),
        }

    return send_goal
