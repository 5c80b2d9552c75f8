"""Ground truth decides whether a goal was reached: one rule per goal of the network.

The organization says when it *believes* a goal is reached (its intention neurons are on); these
rules say whether the world agrees, from the simulator's ground truth alone (SimTruth) and the
scenario's patches. A brick is "inside" a patch when its centre lies in it; "released" when it
is not in the gripper; the arm counts as up below 0.1 and down above 0.9 (the thresholds of the
perceptual neurons), the fingers as open above 0.9 and closed below 0.1.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from nad.bus_schemas import BrickTruth, SimTruth
from nad.bus_schemas.robot import GRASP_X

ARM_UP, ARM_DOWN = 0.1, 0.9
CLOSED, OPEN = 0.1, 0.9
AT_GRASP_POINT = 0.02  # m: a target this close to the grasp point has been approached
IN_VIEW_HALF_ANGLE = 0.52  # rad, half the camera's 60 deg field of view
ANY = "any"


@dataclass(frozen=True)
class Verdict:
    """Whether the ground truth shows the goal reached, and why, in words."""

    ok: bool
    reason: str  # what holds or what does not, in words


@dataclass(frozen=True)
class Evidence:
    """What a rule looks at: the last ground truth, the goal's parameters, the patch colours."""

    truth: SimTruth
    params: Mapping[str, str]
    patches: Mapping[str, tuple[str, list[tuple[float, float]]]]  # name -> colour, vertices
    target_color: str | None = None  # the organization's decision (determine_* goals only)
    ground_color: str | None = None

    def targets(self) -> list[BrickTruth]:
        obj = self.params.get("object", ANY)
        return [b for b in self.truth.bricks if obj == ANY or b.color == obj]

    def in_ground(self, brick: BrickTruth) -> bool:
        ground = self.params.get("ground")
        return (
            brick.patch is not None
            and brick.patch in self.patches
            and self.patches[brick.patch][0] == ground
        )

    def robot_frame(self, x: float, y: float) -> tuple[float, float]:
        r = self.truth.robot
        dx, dy = x - r.x, y - r.y
        c, s = math.cos(r.theta), math.sin(r.theta)
        return c * dx + s * dy, -s * dx + c * dy


def _object(w: Evidence) -> str:
    return w.params.get("object", ANY)


def _placed(w: Evidence, released: bool, arm_up: bool) -> Verdict:
    obj, ground = _object(w), w.params.get("ground")
    for b in w.targets():
        if w.in_ground(b) and (not released or not b.grasped):
            if arm_up and w.truth.arm >= ARM_UP:
                return Verdict(
                    False, f"{b.name} inside {ground} but the arm is not up (arm {w.truth.arm:.2f})"
                )
            return Verdict(
                True, f"{b.name} inside {ground}" + (", released, arm up" if arm_up else "")
            )
    held = [b.name for b in w.targets() if b.grasped]
    where = (
        ", ".join(
            f"{b.name} at ({b.pose.x:.3f}, {b.pose.y:.3f}) in {b.patch or 'no patch'}"
            for b in w.targets()
        )
        or f"no {obj} brick"
    )
    extra = f" (still held: {', '.join(held)})" if held and released else ""
    return Verdict(False, f"no {obj} brick inside {ground}: {where}{extra}")


def _deliver(w: Evidence) -> Verdict:
    return _placed(w, released=True, arm_up=True)


def _push(w: Evidence) -> Verdict:
    return _placed(w, released=True, arm_up=False)


def _grasp(w: Evidence) -> Verdict:
    held = [b for b in w.targets() if b.grasped]
    if not held:
        return Verdict(False, f"no {_object(w)} brick in the gripper")
    if w.truth.arm >= ARM_UP:
        return Verdict(False, f"{held[0].name} held but the arm is not up (arm {w.truth.arm:.2f})")
    return Verdict(True, f"{held[0].name} held and lifted")


def _approached(w: Evidence) -> Verdict:
    for b in w.targets():
        x, y = w.robot_frame(b.pose.x, b.pose.y)
        if b.grasped or math.hypot(x - GRASP_X, y) <= AT_GRASP_POINT:
            return Verdict(True, f"{b.name} at the grasp point")
    return Verdict(False, f"no {_object(w)} brick at the grasp point")


def _in_view(w: Evidence) -> Verdict:
    for b in w.targets():
        x, y = w.robot_frame(b.pose.x, b.pose.y)
        if b.grasped or _ahead(x, y):
            return Verdict(True, f"{b.name} ahead, within the camera's field of view")
    return Verdict(False, f"no {_object(w)} brick within the camera's field of view")


def _ahead(x: float, y: float) -> bool:
    return x > 0 and abs(math.atan2(y, x)) <= IN_VIEW_HALF_ANGLE


def _ground_in_view(w: Evidence) -> Verdict:
    """find_ground: a corner or the centre of the goal patch lies ahead, within the view."""
    ground = w.params.get("ground")
    for name, (color, vertices) in w.patches.items():
        if color != ground:
            continue
        cx = sum(p[0] for p in vertices) / len(vertices)
        cy = sum(p[1] for p in vertices) / len(vertices)
        if any(_ahead(*w.robot_frame(px, py)) for px, py in [*vertices, (cx, cy)]):
            return Verdict(
                True, f"patch {name} ({ground}) ahead, within the camera's field of view"
            )
    return Verdict(False, f"no {ground} patch within the camera's field of view")


def _arm(up: bool) -> Callable[[Evidence], Verdict]:
    def rule(w: Evidence) -> Verdict:
        arm = w.truth.arm
        ok = arm < ARM_UP if up else arm > ARM_DOWN
        return Verdict(
            ok,
            f"arm at {arm:.2f} ({'up' if up else 'down'} is "
            f"{'< ' + str(ARM_UP) if up else '> ' + str(ARM_DOWN)})",
        )

    return rule


def _fingers(opened: bool) -> Callable[[Evidence], Verdict]:
    def rule(w: Evidence) -> Verdict:
        g = w.truth.opening
        if opened:
            return Verdict(g > OPEN, f"fingers at {g:.2f} (open is > {OPEN})")
        ok = g < CLOSED or w.truth.grasped is not None
        return Verdict(
            ok, f"fingers at {g:.2f}" + (f", holding {w.truth.grasped}" if w.truth.grasped else "")
        )

    return rule


def _decided(kind: str) -> Callable[[Evidence], Verdict]:
    """A determine_* goal changes no physical state: its truth is the organization's decision."""

    def rule(w: Evidence) -> Verdict:
        wanted = w.params.get(kind)
        got = w.target_color if kind == "object" else w.ground_color
        return Verdict(got == wanted, f"{kind} colour decided: {got or 'none'} (wanted {wanted})")

    return rule


RULES: dict[str, Callable[[Evidence], Verdict]] = {
    "deliver": _deliver,
    "put": _deliver,
    "deposit": _deliver,
    "push": _push,
    "approach_ground": _push,
    "grasp": _grasp,
    "pick": _grasp,
    "approach_target": _approached,
    "find_target": _in_view,
    "find_ground": _ground_in_view,
    "open_gripper": _fingers(True),
    "close_gripper": _fingers(False),
    "lower_arm": _arm(False),
    "raise_arm": _arm(True),
    "determine_target": _decided("object"),
    "determine_ground": _decided("ground"),
}


def patches_of(scenario) -> dict[str, tuple[str, list[tuple[float, float]]]]:
    """A scenario's ground patches as the rules see them: name -> (colour, vertices)."""
    return {p.name: (p.color, [tuple(v) for v in p.polygon]) for p in scenario.patches}


def judge(goal: str, world: Evidence) -> Verdict:
    """The ground-truth verdict on ``goal``; an unknown goal is never judged reached."""
    rule = RULES.get(goal)
    if rule is None:
        return Verdict(
            False, f"no ground-truth rule for goal {goal!r}; known: {', '.join(sorted(RULES))}"
        )
    return rule(world)
