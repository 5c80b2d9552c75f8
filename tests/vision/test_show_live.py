"""``nad vision show --live`` on the bus: a camera of the test publishes what the user would
hold up at each prompt (plain floor, then each colour: frames of the simulator's showing), the
command takes the frames arriving after each Enter and fits from them."""

from __future__ import annotations

import threading

import pytest

from nad.services.camera.core import camera_image
from nad.services.runtime import Node
from nad.services.vision import cli
from nad.services.vision.config import load_vision_config
from nad.services.vision.geometry import default_camera_model
from nad.services.vision.marks import FLOOR, load_marks
from tests.console.calibration_scene import make_showing
from tests.helpers.commands import command_parser

pytestmark = pytest.mark.timeout(120)


class _HeldUp:
    """The user and the camera: at each prompt the user holds up what it names and answers once
    the camera has sent it twice; the camera publishes what is held up at its frame period."""

    def __init__(self, showing: dict, colors: list[str], model) -> None:
        self.showing, self.colors, self.model = showing, colors, model
        self.image, self.published = showing[FLOOR], 0
        self.lock, self.stop = threading.Condition(), threading.Event()
        self.prompts: list[str] = []

    def answer(self, prompt: str = "") -> str:
        self.prompts.append(prompt)
        shown = next((c for c in self.colors if prompt.startswith(f"{c}:")), FLOOR)
        with self.lock:
            self.image, start = self.showing[shown], self.published
            assert self.lock.wait_for(lambda: self.published >= start + 2, 10)
        return ""

    def camera(self, node: Node) -> None:
        pub = node.publisher("camera/image")
        pub.wait_matched()
        n = 0
        while not self.stop.is_set() and n < 5000:
            n += 1
            with self.lock:
                image = self.image
            pub.publish(camera_image(image, n * 1_000_000, self.model), n * 1_000_000)
            with self.lock:
                self.published += 1
                self.lock.notify_all()
            self.stop.wait(0.03)  # the camera's frame period


def test_live_showing_asks_for_each_colour_and_fits_from_the_stream(bus, tmp_path, monkeypatch):
    scene, names = make_showing()
    showing = {
        FLOOR: scene.images[0],
        **{c: im for c, im in zip(names[1:], scene.images[1:], strict=True)},
    }
    colors = ["red", "lightgreen"]
    h, w = scene.images[0].shape[:2]
    held = _HeldUp(showing, colors, default_camera_model(w, h))
    monkeypatch.setattr("builtins.input", held.answer)

    parser = command_parser(cli.register)
    out = tmp_path / "camera.toml"
    args = parser.parse_args(
        ["vision", "show", "--live", "--colors", ",".join(colors), "--per-color", "2"]
        + ["--out", str(out)]
    )
    with Node("camera") as node:
        thread = threading.Thread(target=held.camera, args=(node,), daemon=True)
        thread.start()
        try:
            code = args.func(args)
        finally:
            held.stop.set()
            thread.join(5)
    prompts = held.prompts
    assert code == 0
    assert prompts[0].startswith("show the plain floor")
    assert any(p.startswith("red: put the red brick on the floor") for p in prompts)
    assert any(
        p.startswith("lightgreen: put the camera over the lightgreen patch") for p in prompts
    )
    marks = load_marks(out.with_suffix(".marks.toml"))
    assert {m.color for m in marks} == {FLOOR, *colors}
    config = load_vision_config(out)
    assert {"red", "lightgreen"} <= {c.name for c in config.colors}
    assert len(list((tmp_path / "camera-frames").glob("*.png"))) == 6  # 2 floor, 2 a colour
