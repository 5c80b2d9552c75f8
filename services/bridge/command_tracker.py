"""Bus commands -> the serial requests that bring the robot there, and the wheel deadman (pure).

The tracker remembers what the robot was last told (confirmed by its acknowledgement), so it
writes the arm only when its 8-bit position changes by at least one unit and the fingers only
when open/close changes (``hold`` sends nothing). Every wheel command is forwarded (the newest
one if several arrived during an exchange): a D is a few bytes, and a lost one is repaired by
the next. After a reconnect the robot's state is unknown and everything is written again.

Deadman: a motion controller that dies must not leave the robot driving. When no wheel command
arrived for ``deadman_s``, the wheels are stopped (one D,0,0) until the next wheel command.
Before the first wheel command the wanted speed is zero too, so a freshly connected robot is
stopped whatever it was doing.
"""

from __future__ import annotations

from dataclasses import dataclass

from nad.services.bridge.protocol import units
from nad.services.bridge.protocol.requests import Request, SetArm, SetGripper, SetSpeed

STOP = (0, 0)
GRIPPER_ACTIONS = ("open", "close", "hold")


@dataclass
class CommandTracker:
    """The commands the robot should follow now, what it acknowledged, and the wheel deadman."""

    deadman_s: float = 0.2  # > 0: LoopSettings, which the loop builds this from, checks it
    wheels: tuple[int, int] = STOP  # D units of the newest wheel command
    wheels_at: float | None = None  # when it arrived (monotonic s)
    deadman_tripped: bool = False
    wheels_fresh: bool = False  # a wheel command arrived since the last pending()
    arm: int | None = None  # T,1,E position wanted (None: never commanded)
    close_fingers: bool | None = None  # T,1,D wanted (None: never commanded)
    sent_wheels: tuple[int, int] | None = None  # what the robot acknowledged (None: unknown)
    sent_arm: int | None = None
    sent_close: bool | None = None
    deadman_stops: int = 0

    # --- from the bus ---------------------------------------------------------------------------

    def on_wheels(self, left_mps: float, right_mps: float, now: float) -> None:
        """Raises InvalidArgument (a ValueError) for NaN speeds; infinities saturate."""
        self.wheels = (units.speed_units_from_mps(left_mps), units.speed_units_from_mps(right_mps))
        self.wheels_at = now
        self.wheels_fresh = True
        self.deadman_tripped = False

    def on_arm(self, fraction: float) -> None:
        self.arm = units.arm_position_from_fraction(fraction)

    def on_gripper(self, action: str) -> None:
        if action not in GRIPPER_ACTIONS:
            raise ValueError(
                f"gripper action {action!r} is not one of {', '.join(GRIPPER_ACTIONS)}"
            )
        if action != "hold":
            self.close_fingers = action == "close"

    # --- to the robot ---------------------------------------------------------------------------

    def deadman_due(self) -> float | None:
        """When the deadman trips if no wheel command arrives before (None: nothing to stop)."""
        if self.wheels_at is None or self.deadman_tripped:
            return None
        return self.wheels_at + self.deadman_s

    def check_deadman(self, now: float) -> bool:
        """True exactly once per lapse: the wheel commands stopped coming; the wheels now stop."""
        due = self.deadman_due()
        if due is None or now < due:
            return False
        self.deadman_tripped = True
        self.deadman_stops += 1
        # the stop is written even if the robot acknowledged zero before: one request, and the
        # robot's state is not something to trust when a controller has gone quiet
        self.sent_wheels = None
        return True

    def wanted_wheels(self) -> tuple[int, int]:
        return STOP if self.deadman_tripped or self.wheels_at is None else self.wheels

    def pending(self) -> list[Request]:
        """The requests that bring the robot to the wanted state (call check_deadman first)."""
        out: list[Request] = []
        wheels = self.wanted_wheels()
        if self.wheels_fresh or wheels != self.sent_wheels:
            out.append(SetSpeed(*wheels))
        self.wheels_fresh = False
        if self.arm is not None and self.arm != self.sent_arm:
            out.append(SetArm(self.arm))
        if self.close_fingers is not None and self.close_fingers != self.sent_close:
            out.append(SetGripper(close=self.close_fingers))
        return out

    def confirm(self, request: Request) -> None:
        """The robot acknowledged ``request``."""
        if isinstance(request, SetSpeed):
            self.sent_wheels = (request.left, request.right)
        elif isinstance(request, SetArm):
            self.sent_arm = request.position
        elif isinstance(request, SetGripper):
            self.sent_close = request.close

    def forget_robot_state(self) -> None:
        """The link was re-established: the robot may have been reset, so write everything."""
        self.sent_wheels = self.sent_arm = self.sent_close = None

    @property
    def stop_request(self) -> SetSpeed:
        return SetSpeed(*STOP)


def is_command(request: Request) -> bool:
    return isinstance(request, SetSpeed | SetArm | SetGripper)
