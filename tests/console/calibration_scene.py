"""A camera scene to calibrate in the console's tests: a generated arena under one draw of the
``harsh`` realism profile (as tests/vision/test_calibrate.py uses), its frames as the camera
would publish them, and the rectangles a user would mark on them."""

from __future__ import annotations

import contextlib
import random
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from nad.bus_schemas import CameraImage, Header
from nad.services.camera.core import camera_image
from nad.services.console.calibration import Calibration
from nad.services.console.core import ConsoleCore
from nad.services.console.network_view import load_description
from nad.services.console.scene import PALETTE
from nad.services.console.server import ConsoleServer
from nad.services.organization.node import DEFAULT_NETWORK
from nad.services.vision import cli as vision_cli
from nad.services.vision.config import VisionConfig
from nad.services.vision.geometry import default_camera_model
from nad.services.vision.marks import FLOOR, Mark
from nad.tools.evaluation.frames import arena_world, realistic, scene_frames, user_marks
from nad.tools.evaluation.showing import show_frames
from tests.helpers.commands import run_command

FRAMES = 6
URL = "http://127.0.0.1:8080"  # the base URL the TestClient tests ask


@dataclass
class Scene:
    images: list[np.ndarray]  # BGR, as the camera delivers them
    marks: dict[int, list[Mark]]  # frame position -> a user's rectangles (every colour, floor)

    def message(self, i: int) -> CameraImage:
        """Frame i as the bus delivers it (stamped and numbered by its publisher)."""
        h, w = self.images[i].shape[:2]
        stamp = 1_000_000 * (i + 1)
        msg = camera_image(self.images[i], stamp, default_camera_model(w, h))
        return msgspec.structs.replace(msg, header=Header(stamp=stamp, seq=i, source="camera"))


def make_scene() -> Scene:
    world = arena_world(3, 0, realism="harsh")
    frames = scene_frames(world, FRAMES, random.Random(1))
    deliver = realistic(world)
    return Scene([deliver(f) for f in frames], user_marks(frames, per_color=1, floor_frames=2))


def console_server(
    folder: Path | None, announced: list[str] | None = None
) -> tuple[ConsoleCore, ConsoleServer]:
    """A console's core and web server without a bus: the tests feed the core's camera."""
    _, network = load_description(DEFAULT_NETWORK)
    core = ConsoleCore(network)
    hello: dict[str, Any] = {
        "network": network,
        "arena": None,
        "palette": PALETTE,
        "robot": "khepera",
        "replay": False,
        "bus": [],
    }
    say = announced.append if announced is not None else None
    server = ConsoleServer(
        core,
        hello,
        lambda _req: {"accepted": False, "message": "no bus"},
        calibration=Calibration(VisionConfig.default(), folder),
        announce=say,
    )
    return core, server


@contextlib.contextmanager
def calibration_sheet(server: ConsoleServer) -> Iterator[tuple[Any, list[str]]]:
    """``server`` serving on a free loopback port and chromium's page on it with the camera
    panel's calibration sheet open; the page's script errors collect in the list."""
    from nad.services.console.server import bind
    from tests.console.live import browser
    from tests.helpers.procs import wait_listening

    sock = bind("127.0.0.1", 0)
    port = sock.getsockname()[1]
    server.start(sock)
    try:
        wait_listening(port)
        with browser() as b:
            page = b.new_page(viewport={"width": 1440, "height": 900})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(f"http://127.0.0.1:{port}/")
            page.click("#calib-open")
            page.wait_for_selector("#calib-colors .calib-color")
            yield page, errors
    finally:
        server.stop()


def make_showing() -> tuple[Scene, list[str]]:
    """The same arena and draw filmed while a user shows plain floor, then each brick and patch
    in turn (tools/evaluation/showing.py): the frames, and what each one shows."""
    world = arena_world(3, 0, realism="harsh")
    shown = show_frames(world, random.Random(1))
    return Scene([shown.floor, *(im for _, im in shown.shown)], {}), [
        FLOOR,
        *(c for c, _ in shown.shown),
    ]


def refit_in_terminal(folder: Path, out: Path) -> int:
    """``nad vision calibrate FOLDER/frames --marks FOLDER/marks.toml --out OUT``: the terminal's
    fit of what a console's calibration folder holds (its exit code)."""
    frames, marks = str(folder / "frames"), str(folder / "marks.toml")
    return run_command(
        vision_cli.register, ["vision", "calibrate", frames, "--marks", marks, "--out", str(out)]
    )
