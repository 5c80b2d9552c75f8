"""A tiny scripted world for the offline harness: no physics, only the events the network waits for.

The active motor neurons move the world the way motion control would (arm and fingers ramp,
explore turns until the target comes into view, approach shortens the distance) and the world
answers with the bus messages the core reads: GripperState, Detections and MotionState.
``stall`` names events that never happen ("arm", "gripper", "target", "approach", "ground").
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from nad.bus_schemas import Detection, Detections, GripperState, Header, MotionState
from nad.bus_schemas.robot import GRASP_X

ARM_UP = {"doArmUp", "raiseArm", "secureTarget", "freeArm"}
ARM_DOWN = {"doArmDown", "lowerArm", "encloseTarget", "dropTarget"}
OPEN = {"openGripper", "doHandsSpread"}
CLOSE = {"closeGripper"}
GRASP_POINT = GRASP_X  # m ahead of the robot centre
GRASP_TOLERANCE = 0.012
VIEW_NEAR_EDGE = 0.065  # closer than this the brick is below the camera's view
STALLABLE = ("arm", "gripper", "target", "approach", "ground")


@dataclass
class ScriptedWorld:
    """A scripted stand-in for robot and arena: arm, fingers and bricks respond to the active
    behaviors step by step, so the organization runs without a simulator."""

    arm: float = 1.0  # 0 raised, 1 lowered
    opening: float = 1.0  # 0 closed, 1 open
    held: str | None = None  # colour of the brick between the closed fingers
    in_front: str | None = None  # colour of a brick at the grasp point
    target_distance: float = 0.30
    ground_distance: float = 0.35
    see_target_after: int = 12  # explore steps until the target comes into view
    see_ground_after: int = 10
    arm_steps: int = 8  # steps for a full arm movement
    finger_steps: int = 6
    speed: float = 0.005  # m per step while approaching
    brick_opening: float = 0.6
    stall: frozenset[str] = frozenset()
    target_seen: bool = False
    ground_seen: bool = False
    target_color: str | None = None
    ground_color: str | None = None
    steps: int = 0
    _turned: dict[str, int] = field(default_factory=lambda: {"target": 0, "ground": 0})

    def __post_init__(self) -> None:
        unknown = set(self.stall) - set(STALLABLE)
        if unknown:
            raise ValueError(f"unknown stall {sorted(unknown)}; valid: {', '.join(STALLABLE)}")

    def advance(
        self, active: Iterable[str], target_color: str | None, ground_color: str | None
    ) -> None:
        """Apply one step of the active motor neurons."""
        act = set(active)
        self.steps += 1
        self.target_color, self.ground_color = target_color, ground_color
        if "arm" not in self.stall:
            up, down = bool(act & ARM_UP), bool(act & ARM_DOWN)
            if up != down:
                delta = 1.0 / self.arm_steps
                self.arm = min(1.0, max(0.0, self.arm + (delta if down else -delta)))
        if "gripper" not in self.stall:
            self._move_fingers(bool(act & OPEN), bool(act & CLOSE))
        if "exploreTarget" in act:
            self.in_front = self.in_front if self.held else None  # turning leaves a dropped brick
            self.target_seen |= self._turn_to_see("target", target_color, self.see_target_after)
        if "exploreGround" in act:
            self.ground_seen |= self._turn_to_see("ground", ground_color, self.see_ground_after)
        if "approachTarget" in act and self.target_seen and "approach" not in self.stall:
            self.target_distance = max(GRASP_POINT, self.target_distance - self.speed)
        if (
            self.target_seen
            and self.target_distance <= GRASP_POINT + GRASP_TOLERANCE
            and not self.held
        ):
            self.in_front = target_color
        if "approachGround" in act and self.ground_seen and "approach" not in self.stall:
            self.ground_distance = max(-0.02, self.ground_distance - self.speed)

    def _turn_to_see(self, what: str, color: str | None, after: int) -> bool:
        """One more turn exploring for ``what``: seen from the ``after``-th on, if it has a colour
        and is not stalled."""
        self._turned[what] += 1
        return bool(color) and what not in self.stall and self._turned[what] >= after

    def _move_fingers(self, opening: bool, closing: bool) -> None:
        delta = 1.0 / self.finger_steps
        if opening and not closing:
            self.opening = min(1.0, self.opening + delta)
            if self.opening > 0.9 and self.held:
                self.in_front, self.held = self.held, None  # released where it stands
        elif closing and not opening:
            stop = self.brick_opening if (self.in_front and self.arm > 0.9) else 0.0
            self.opening = max(stop, self.opening - delta)
            if stop and self.opening <= stop:
                self.held = self.in_front

    # -- what the sensors report --------------------------------------------------------
    def _header(self, source: str) -> Header:
        return Header(stamp=self.steps * 45_000_000, seq=self.steps, source=source)

    def gripper_state(self) -> GripperState:
        present = self.arm > 0.9 and self.in_front is not None or self.held is not None
        return GripperState(
            header=self._header("world"), arm=self.arm, opening=self.opening, object_present=present
        )

    def _target_reached(self) -> bool:
        return self.target_seen and abs(self.target_distance - GRASP_POINT) <= GRASP_TOLERANCE

    def _ground_reached(self) -> bool:
        return self.ground_seen and self.ground_distance <= 0.0

    def detections(self) -> Detections:
        dets = []
        if self.target_color:
            visible = self.target_seen and self.target_distance >= VIEW_NEAR_EDGE and not self.held
            dets.append(
                Detection(
                    color=self.target_color,
                    kind="object",
                    visible=visible,
                    distance=self.target_distance if visible else 0.0,
                    area=0.02 if visible else 0.0,
                    at_bottom=visible and self.target_distance < 0.085,
                )
            )
        if self.ground_color:
            dets.append(
                Detection(
                    color=self.ground_color,
                    kind="ground",
                    visible=self.ground_seen,
                    distance=max(0.0, self.ground_distance) if self.ground_seen else 0.0,
                    area=0.2 if self.ground_seen else 0.0,
                    at_bottom=self.ground_seen and self.ground_distance < 0.05,
                )
            )
        return Detections(
            header=self._header("world"),
            image_stamp=self.steps,
            detections=dets,
            target_color=self.target_color,
            ground_color=self.ground_color,
        )

    def motion_state(self) -> MotionState:
        return MotionState(
            header=self._header("world"),
            target_distance=self.target_distance if self.target_seen else -1.0,
            ground_distance=self.ground_distance if self.ground_seen else -1.0,
            target_reached=self._target_reached(),
            ground_reached=self._ground_reached(),
        )
