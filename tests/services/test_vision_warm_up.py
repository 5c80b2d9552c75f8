"""Vision's warm-up (a composed process with --low-latency runs it before each frame) works on a
core of its own: the detections of every frame are the same with warm-ups as without."""

from __future__ import annotations

from nad.bus_schemas import UNSTAMPED, Behaviors
from nad.services.camera.core import camera_image
from nad.services.vision.node import VisionNode, VisionSettings
from nad.sim.world import Commands, World


class _Node:
    """Stands in for the vision's node: keeps the detections it publishes."""

    robot = "khepera"

    def __init__(self):
        self.sent: list = []

    def publisher(self, suffix, **_options):
        sent = self.sent if suffix == "vision/detections" else []

        class Pub:
            read = suffix == "vision/detections"  # the fields: nobody reads them here

            def publish(self, msg, stamp=None):
                sent.append(msg)

        return Pub()


def _frames(n: int) -> list:
    world, out = World.from_scenario("task1a"), []
    for i in range(n):  # turning on the spot: every frame differs from the one before
        image, model = world.camera()
        out.append(camera_image(image.copy(), (i + 1) * 45_000_000, model))
        world.step(Commands(-0.05, 0.05), 0.045)
    return out


def _detections(frames: list, warm: bool) -> list:
    node = _Node()
    vision = VisionNode(node, VisionSettings())  # type: ignore[arg-type]
    vision.on_behaviors(
        Behaviors(
            header=UNSTAMPED, step=0, active=[], target_color="green", ground_color="lightblue"
        )
    )
    for frame in frames:
        if warm:
            vision.warm_up()
        vision.on_frame(frame)
    assert (vision._warm is not None) == warm  # a warm-up before the first frame has no frame
    assert vision._warm is not vision.core  # the node's own core (and its caches) untouched
    return [m.detections for m in node.sent]


def test_warm_ups_change_no_detection():
    frames = _frames(12)
    plain = _detections(frames, warm=False)
    assert len(plain) == 12 and len({repr(d) for d in plain}) > 1  # the frames' answers differ
    assert _detections(frames, warm=True) == plain
