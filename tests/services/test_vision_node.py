"""The vision node: a camera frame in, detections out with the frame's stamp, debug pictures on request."""

from __future__ import annotations

import time

import cv2
from msgspec.structs import replace

from nad.services.camera.core import camera_image
from nad.services.runtime import Node
from nad.sim.world import World
from tests.helpers.waits import poll_until


def test_frame_to_detections_with_debug_picture(bus, procs, tmp_path):
    debug = tmp_path / "debug"
    procs.service("vision", "--debug-dir", str(debug), "--debug-every", "1")
    image, model = World.from_scenario("task1a").camera()
    got = []
    with Node("camera") as node:
        node.subscribe("vision/detections", lambda m, _k: got.append(m))
        assert not node.wait_for(["vision"], 20)
        cam = node.publisher("camera/image")
        assert cam.wait_matched(), "vision's camera subscription never reached the router"
        # Camera frames are a latest-value topic: send one at a time so none supersedes another.
        cam.publish(
            replace(camera_image(image, 122, model), data=b"short"), 122
        )  # a broken frame is dropped, not fatal
        deadline = time.monotonic() + 10
        poll_until(lambda: "dropped camera frame" in procs.errors("vision"), 10, 0.05)
        cam.publish(camera_image(image, 123, model), 123)
        while not got and time.monotonic() < deadline:
            node.poll(0.05)
        node.poll(0.5)
    assert [d.image_stamp for d in got] == [123]
    green = [d for d in got[0].detections if d.color == "green"]
    assert green and green[0].visible  # task 1A starts facing the green brick
    pictures = sorted(debug.glob("*.png"))
    assert len(pictures) == 1 and cv2.imread(str(pictures[0])) is not None
    assert "dropped camera frame" in procs.errors("vision")
