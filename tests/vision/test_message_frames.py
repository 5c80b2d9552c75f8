"""Frames decoded from CameraImage messages are views of the messages' own bytes (a memoryview
of them unwrapped), which vision keeps as the frame's key without a copy: the detections are
those of frames that are copies, the same bytes again or not."""

from __future__ import annotations

import msgspec
import numpy as np

from nad.services.camera.core import camera_image, frame_bytes, frozen
from nad.services.vision.core import VisionCore, image_from_message
from nad.sim.world import Commands, World


def test_a_message_frame_is_a_view_of_its_bytes() -> None:
    frame = frozen(np.random.default_rng(770).integers(0, 256, (12, 16, 3), dtype=np.uint8))
    msg = camera_image(frame, 0, World.from_scenario("task1a").camera()[1])
    assert isinstance(msg.data, memoryview)
    image = image_from_message(msg)
    assert frame_bytes(image) is msg.data.obj and np.array_equal(image, frame)
    # a memoryview of only some of the bytes is read as it is, not unwrapped
    part = memoryview(bytes(range(256)) * 3)[: 4 * 16 * 3]
    small = msgspec.structs.replace(msg, width=16, height=4, step=48, data=part)
    want = np.frombuffer(bytes(part), np.uint8).reshape(4, 16, 3)
    assert np.array_equal(image_from_message(small), want)


def test_message_frames_give_the_detections_of_copied_frames() -> None:
    world = World.from_scenario("task1a")
    msgs = []
    for left, right in [(0.0, 0.0)] * 3 + [(-0.05, 0.05)] * 3 + [(0.0, 0.0)] * 3:
        world.step(Commands(left=left, right=right), 0.045)
        image, model = world.camera()
        seen = frozen(image)
        # a still robot's frames: the same bytes object again, as the simulator hands it out
        if msgs and np.array_equal(image_from_message(msgs[-1]), image):
            seen = image_from_message(msgs[-1])
        msgs.append(camera_image(seen, len(msgs), model))
    shared = sum(
        frame_bytes(image_from_message(a)) is frame_bytes(image_from_message(b))
        for a, b in zip(msgs, msgs[1:], strict=False)
    )
    assert shared >= 3
    by_message, by_copy = VisionCore(), VisionCore()
    for k, msg in enumerate(msgs):
        image = image_from_message(msg)
        stamp = k * 45_000_000
        got = by_message.process(image, msg.camera, "green", "lightblue", stamp)
        want = by_copy.process(image.copy(), msg.camera, "green", "lightblue", stamp)
        assert got == want, f"frame {k}"
