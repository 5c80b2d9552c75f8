"""``nad vision show --live`` on the bus: a camera of the test publishes what the user would
hold up at each prompt (plain floor, then each colour: frames of the simulator's showing), the
command takes the frames arriving after each Enter and fits from them."""

from __future__ import annotations

import argparse
import threading

import pytest

from nad.services.camera.core import camera_image
from nad.services.runtime import Node
from nad.services.vision import cli
from nad.services.vision.config import load_vision_config
from nad.services.vision.geometry import default_camera_model
from nad.services.vision.marks import FLOOR, load_marks
from tests.console.calibration_scene import make_showing

pytestmark = pytest.mark.timeout(120)


def test_live_showing_asks_for_each_colour_and_fits_from_the_stream(bus, tmp_path, monkeypatch):
    scene, names = make_showing()
    showing = {FLOOR: scene.images[0], **{c: im for c, im in zip(names[1:], scene.images[1:],
                                                                 strict=True)}}
    colors = ["red", "lightgreen"]
    state = {"image": showing[FLOOR], "published": 0}
    lock, stop = threading.Condition(), threading.Event()
    prompts: list[str] = []

    def answer(prompt: str = "") -> str:
        """The user: holds up what the prompt names, waits until the camera has sent it twice."""
        prompts.append(prompt)
        shown = next((c for c in colors if prompt.startswith(f"{c}:")), FLOOR)
        with lock:
            state["image"], start = showing[shown], state["published"]
            assert lock.wait_for(lambda: state["published"] >= start + 2, 10)
        return ""

    monkeypatch.setattr("builtins.input", answer)
    h, w = scene.images[0].shape[:2]
    model = default_camera_model(w, h)

    def camera(node: Node) -> None:
        pub = node.publisher("camera/image")
        pub.wait_matched()
        n = 0
        while not stop.is_set() and n < 5000:
            n += 1
            with lock:
                image = state["image"]
            pub.publish(camera_image(image, n * 1_000_000, model), n * 1_000_000)
            with lock:
                state["published"] += 1
                lock.notify_all()
            stop.wait(0.03)  # the camera's frame period

    parser = argparse.ArgumentParser(prog="nad")
    cli.register(parser.add_subparsers())
    out = tmp_path / "camera.toml"
    args = parser.parse_args(["vision", "show", "--live", "--colors", ",".join(colors),
                              "--per-color", "2", "--out", str(out)])
    with Node("camera") as node:
        thread = threading.Thread(target=camera, args=(node,), daemon=True)
        thread.start()
        try:
            code = args.func(args)
        finally:
            stop.set()
            thread.join(5)
    assert code == 0
    assert prompts[0].startswith("show the plain floor")
    assert any(p.startswith("red: put the red brick on the floor") for p in prompts)
    assert any(p.startswith("lightgreen: put the camera over the lightgreen patch") for p in prompts)
    marks = load_marks(out.with_suffix(".marks.toml"))
    assert {m.color for m in marks} == {FLOOR, *colors}
    config = load_vision_config(out)
    assert {"red", "lightgreen"} <= {c.name for c in config.colors}
    assert len(list((tmp_path / "camera-frames").glob("*.png"))) == 6  # 2 floor, 2 a colour
