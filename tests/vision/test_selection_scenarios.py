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


def _occluded_stretches(run: Run, vision: VisionCore) -> list[list[int]]:
    """Wrap vision's tick: the ticks whose camera frame shows no pixel region of the target
    colour, as stretches of consecutive ticks (filled in while the run goes)."""
    system = run.system
    node = system.nodes["vision"]
    fire, stretches = node.tick_fn, []

    def spy(tick, msgs):
        frame = msgs.get("camera/image")
        if frame is not None:
            vision.segment(image_from_message(frame))
            if not vision.last_candidates["green"]:
                if not stretches or stretches[-1][-1] != system.ticks - 1:
                    stretches.append([])
                stretches[-1].append(system.ticks)
        fire(tick, msgs)

    node.tick_fn = spy
    return stretches


def test_a_target_hidden_by_a_scripted_box_is_approached_and_grasped_without_a_regeneration():
    """Scenario ``occluded``: a box 8 cm high, moved by the simulator's script ([[movers]]),
    crosses between the robot and the brick during the approach; the camera really loses the
    brick (no pixel of its colour), and the organization neither regenerates nor restarts the
    approach."""
    run = Run("occluded")
    stretches = _occluded_stretches(run, VisionCore())
    grasped: list[int] = []
    run.system.subscribe(
        "sim/truth", lambda m, _k: grasped.append(run.system.ticks) if m.grasped else None
    )
    pursuing: list[bool] = []  # pursueTarget active, per behaviors message
    run.system.subscribe(
        "org/behaviors",
        lambda m, _k: pursuing.append(any(a.label == "pursueTarget" for a in m.active)),
    )
    run.until_done()
    assert run.start is not None and grasped
    during = [t for t in stretches if run.start < t[0] < grasped[0]]  # hidden in the approach
    longest = max(during, key=len) if during else []
    seconds = len(longest) * run.system.tick_s
    assert 2.0 <= seconds <= 3.0  # hidden for up to 3 s, from nothing but the box
    assert run.statuses[-1] == "reached" and "regenerated" not in run.statuses
    assert run.verdict().ok
    assert set(run.held) >= set(longest[1:])  # vision held the target through the gap
    assert run.held_touching == 0
    starts = sum(1 for a, b in zip([False, *pursuing], pursuing, strict=False) if b and not a)
    assert starts == 1  # one approach, never begun again
