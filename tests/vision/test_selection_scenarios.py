"""Selection fields in closed-loop runs (in-process, as ``nad eval`` runs them): two and three
bricks of the target colour, and a target hidden from vision for 3 s during the approach."""

from __future__ import annotations

import cv2
import msgspec
import numpy as np
import pytest

from nad.bus_schemas import CameraImage
from nad.services.vision.core import VisionCore, image_from_message
from nad.tools.evaluation.inprocess import InProcessSystem
from nad.tools.evaluation.judge import Evidence, judge, patches_of

# the whole system run to its goal in one process (nad eval's): end-to-end test, not a unit one
pytestmark = pytest.mark.e2e

PARAMS = {"object": "green", "ground": "lightblue"}
MAX_TICKS = 2600  # 117 s of simulated time


def _masked(frame: CameraImage, masker: VisionCore, color: str) -> CameraImage:
    """The frame with every pixel of ``color`` (and a 2 px rim) painted over from around it."""
    image = image_from_message(frame)
    masker.segment(image, keep_masks=True)
    mask = cv2.dilate(masker.last_masks[color], np.ones((5, 5), np.uint8))
    if not mask.any():
        return frame
    painted = cv2.inpaint(image, mask, 3, cv2.INPAINT_TELEA)
    return msgspec.structs.replace(
        frame, data=painted.tobytes(), encoding="bgr8", step=frame.width * 3
    )


class Run:
    """A deliver run of ``scenario``; vision's frames lose the target colour for ``hide_s``
    from ``delay_s`` after pursueTarget first fires (hide_s 0: never)."""

    def __init__(self, scenario: str, hide_s: float = 0.0, delay_s: float = 0.5) -> None:
        self.system = s = InProcessSystem(scenario, "deliver", PARAMS)
        self.statuses: list[str] = []
        self.held: list[int] = []  # ticks with a held green detection
        self.held_touching = 0
        self.hidden: list[int] = []
        self.start: int | None = None
        self.first = None
        s.subscribe("org/goal/status", lambda m, _k: self.statuses.append(m.state))
        s.subscribe("org/behaviors", self._on_behaviors)
        s.subscribe("vision/detections", self._on_detections)
        s.subscribe("sim/truth", lambda m, _k: setattr(self, "truth", m))
        vision, masker = s.nodes["vision"], VisionCore()
        fire = vision.tick_fn
        first, count = round(delay_s / s.tick_s), round(hide_s / s.tick_s)

        def hiding(tick, msgs):
            frame = msgs.get("camera/image")
            if frame is not None and self.first is None:
                self.first = image_from_message(frame)
            if (
                frame is not None
                and self.start is not None
                and self.start + first <= s.ticks < self.start + first + count
            ):
                msgs = {**msgs, "camera/image": _masked(frame, masker, "green")}
                self.hidden.append(s.ticks)
            fire(tick, msgs)

        vision.tick_fn = hiding

    def _on_behaviors(self, msg, _key) -> None:
        if self.start is None and any(a.label == "pursueTarget" for a in msg.active):
            self.start = self.system.ticks

    def _on_detections(self, msg, _key) -> None:
        for d in msg.detections:
            if d.color == "green" and d.held:
                self.held.append(self.system.ticks)
                self.held_touching += d.at_bottom or d.ahead

    def until_done(self) -> Run:
        while self.system.ticks < MAX_TICKS and not set(self.statuses) & {"reached", "failed"}:
            self.system.step()
        return self

    def verdict(self):
        s = self.system
        return judge(
            "deliver",
            Evidence(self.truth, PARAMS, patches_of(s.world.scenario), "green", "lightblue"),
        )


@pytest.mark.parametrize("scenario, bricks", [("twins2", 2), ("twins3", 3)])
def test_two_and_three_bricks_of_the_target_colour_reach_the_goal(scenario, bricks):
    run = Run(scenario).until_done()
    assert run.statuses[-1] == "reached" and "regenerated" not in run.statuses
    assert run.verdict().ok  # the ground truth agrees
    core = VisionCore()  # every brick of the colour is in view at the start, as the file says
    core.segment(run.first)
    assert len(core.last_candidates["green"]) == bricks


def test_a_target_hidden_for_3_s_during_the_approach_is_approached_and_grasped():
    run = Run("task1a", hide_s=3.0).until_done()
    assert len(run.hidden) == round(3.0 / run.system.tick_s)
    assert run.statuses[-1] == "reached" and "regenerated" not in run.statuses
    assert run.verdict().ok
    # vision held the target through the whole gap, flagged, never touching anything from memory
    assert set(run.held) >= set(run.hidden[1:])
    assert run.held_touching == 0
