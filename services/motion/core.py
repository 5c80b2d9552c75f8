"""The motion core: active motor neurons + sensors -> wheel speeds, arm set-point, gripper command.

Dynamical-systems approach (Schoner, Bicho): the heading direction phi relaxes to attractors at
the subjects' bearings and away from IR repellers; its rate omega = dphi/dt, evaluated at the
current heading (phi = 0 in the robot frame), is the turning rate. The path velocity v relaxes
with ``speed_tau`` to a desired speed that falls to zero as the subject reaches the grasp point.
Wheels: v_l = v - omega b/2, v_r = v + omega b/2. Pure and deterministic: time is the sum of
the ``dt`` passed in; there is no bus and no clock here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Literal

from bus_schemas import Behaviors, Detections, GripperState, Odometry, Proximity
from services.motion.binding import ActiveModes, resolve
from services.motion.config import MotionConfig
from services.motion.obstacles import obstacles, repeller_rate, speed_cap, unmask
from services.motion.tracking import Pose, Track, find_detection

GripperAction = Literal["open", "close", "hold"]


@dataclass(frozen=True)
class MotionReport:
    """The fields of bus_schemas.MotionState (without the header)."""

    target_distance: float = -1.0
    target_bearing: float = 0.0
    ground_distance: float = -1.0
    ground_bearing: float = 0.0
    target_reached: bool = False
    ground_reached: bool = False
    heading_rate: float = 0.0
    speed: float = 0.0
    modes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class MotionOutput:
    wheels: tuple[float, float]  # (left, right) m/s
    arm: float  # set-point, 0.0 raised .. 1.0 lowered
    gripper: GripperAction
    state: MotionReport


class MotionCore:
    """Call :meth:`step` once per control tick. Inputs that are None keep their last value
    (behaviors, proximity, gripper), mean "no new camera frame" (detections), or make the core
    dead-reckon from its own commands (odometry)."""

    def __init__(self, config: MotionConfig | None = None) -> None:
        self.config = config or MotionConfig()
        self.time = 0.0
        self.pose = Pose()
        self.speed = 0.0
        self.turn_rate = 0.0
        self.arm: float | None = None
        self._arm_goal: float | None = None  # the last attractor switched on
        self.tracks = {"target": Track(), "ground": Track()}
        self._labels: list[str] = []
        self._colors: dict[str, str | None] = {"target": None, "ground": None}
        self._proximity: Proximity | None = None
        self._gripper: GripperState | None = None
        self._explore_attractor: dict[str, float] = {}  # subject -> attractor heading (odometry)
        self._command = (0.0, 0.0)  # last (v, omega) sent, for dead reckoning without odometry
        self._dt = 0.0

    # -- inputs ------------------------------------------------------------------------------
    def _take_inputs(self, dt, behaviors, detections, proximity, odometry, gripper) -> None:
        if behaviors is not None:
            self._labels = [b.label for b in behaviors.active]
            self._colors = {"target": behaviors.target_color, "ground": behaviors.ground_color}
        if proximity is not None:
            self._proximity = proximity
        if gripper is not None:
            self._gripper = gripper
        if odometry is not None and all(map(math.isfinite, (odometry.x, odometry.y, odometry.theta))):
            self.pose = Pose(odometry.x, odometry.y, odometry.theta)
        else:
            self.pose = self.pose.moved(*self._command, dt)
        if self._holding():
            # A grasped brick moves with the robot: its centre stays at the grasp point.
            target = self.tracks["target"]
            target.aim = self.pose.to_odometry(self.config.grasp_x, 0.0)
        for subject, track in self.tracks.items():
            color = self._colors[subject]
            if detections is not None and color is None:
                color = detections.target_color if subject == "target" else detections.ground_color
            if color is not None and color != track.color:
                track.reset(color)  # a new target or ground: the old fix is meaningless
            if detections is None:
                continue
            det = find_detection(detections.detections, track.color, subject)
            if det is not None and not (subject == "target" and self._holding()):
                extra = self.config.object_half_depth if subject == "target" else self.config.ground_margin
                track.fix(det, self.pose, extra, self.time)

    def _holding(self) -> bool:
        """The fingers are closed on something: an object between them, opening in between."""
        g = self._gripper
        return g is not None and g.object_present and 0.1 <= g.opening <= 0.9

    # -- heading direction -------------------------------------------------------------------
    def _seen(self, subject: str) -> bool:
        return self.time - self.tracks[subject].last_fix <= self.config.seen_timeout

    def _heading_rate(self, modes: ActiveModes, relative: dict, found: list) -> float:
        c = self.config
        rate = 0.0
        # The target attractor: pursuit steers by the seen angle; an approach on its own (e.g. a
        # pushed brick hides the ground) steers by the dead-reckoned one, as the paper's path
        # planning uses the estimated target position. Sorted: float sums independent of order.
        for subject in sorted(modes.pursue | modes.approach):
            if relative[subject] is not None:
                rate += c.attractor_strength * math.sin(math.atan2(relative[subject][1],
                                                                   relative[subject][0]))
        for subject in sorted(modes.explore - modes.pursue):
            if self._seen(subject) and relative[subject] is not None:
                # Seen: the search is over; hold the subject ahead until pursuit takes over.
                self._explore_attractor.pop(subject, None)
                rate += c.explore_strength * math.sin(math.atan2(relative[subject][1],
                                                                 relative[subject][0]))
                continue
            # An attractor moving on a circular arc: the heading follows it, turning on the spot.
            psi = self._explore_attractor.get(subject, self.pose.theta + c.explore_lead *
                                              math.copysign(1.0, c.explore_rate))
            self._explore_attractor[subject] = psi + c.explore_rate * self._dt
            rate += c.explore_strength * math.sin(psi - self.pose.theta)
        for subject in set(self._explore_attractor) - modes.explore:
            del self._explore_attractor[subject]
        if modes.avoid:
            rate += repeller_rate(found, c)
        return rate

    # -- path velocity -----------------------------------------------------------------------
    def _desired_speed(self, modes: ActiveModes, relative: dict, found: list, demand: float
                       ) -> float:
        """Proportional to the distance still to go, slowed while the heading dynamics demands a
        fast turn: the robot first turns toward a subject off to the side, then drives; at a
        heading fixed point (facing the target, or sliding along an obstacle) it goes full speed."""
        c = self.config
        desired = None
        for subject in modes.approach:
            rel = relative[subject]
            if rel is None:
                continue
            v = c.approach_gain * (math.hypot(*rel) - c.grasp_x)
            desired = v if desired is None else min(desired, v)
        if desired is None:
            return 0.0
        desired *= math.exp(-0.5 * (demand / c.turn_slowdown) ** 2)
        desired = max(0.0, min(c.max_speed, desired))
        if modes.avoid:
            desired = min(desired, speed_cap(found, c))
        return desired

    # -- arm and gripper ---------------------------------------------------------------------
    def _arm_setpoint(self, modes: ActiveModes, dt: float) -> float:
        measured = self._gripper.arm if self._gripper is not None else None
        if self.arm is None:
            self.arm = measured if measured is not None and math.isfinite(measured) else 0.0
        if modes.arm_attractors:
            # Several attractors sum: the fixed point is their mean, reached exponentially.
            goal = sum(modes.arm_attractors) / len(modes.arm_attractors)
            rate = self.config.arm_rate * len(modes.arm_attractors)
            self._arm_goal = goal
        elif self._arm_goal is not None:
            # The neuron went off (e.g. a new goal reset the sequence) with the arm on its way:
            # finish the movement, or the arm would rest between up and down, a state no
            # perceptual neuron represents and no sequence starts from.
            goal, rate = self._arm_goal, self.config.arm_rate
        else:
            # Never commanded: hold where the arm is (no jump when a mode switches on later).
            if measured is not None and math.isfinite(measured):
                self.arm = min(1.0, max(0.0, measured))
            return self.arm
        self.arm = goal + (self.arm - goal) * math.exp(-rate * dt)
        return self.arm

    @staticmethod
    def _gripper_action(modes: ActiveModes) -> GripperAction:
        if len(modes.gripper) == 1:
            return "open" if "open" in modes.gripper else "close"
        return "hold"  # none, or open and close at once

    # -- one tick ----------------------------------------------------------------------------
    def step(
        self,
        *,
        dt: float,
        behaviors: Behaviors | None = None,
        detections: Detections | None = None,
        proximity: Proximity | None = None,
        odometry: Odometry | None = None,
        gripper: GripperState | None = None,
    ) -> MotionOutput:
        c = self.config
        dt = dt if isinstance(dt, int | float) and math.isfinite(dt) and dt > 0 else 0.0
        dt = min(dt, c.max_dt)
        self._dt = dt
        self.time += dt
        self._take_inputs(dt, behaviors, detections, proximity, odometry, gripper)
        modes = resolve(self._labels, c.bindings)
        relative = {s: t.relative(self.pose) for s, t in self.tracks.items()}
        found = self._obstacles(modes, relative)

        demand = self._heading_rate(modes, relative, found)
        self.turn_rate = max(-c.max_turn_rate, min(c.max_turn_rate, demand))
        desired = self._desired_speed(modes, relative, found, demand)
        self.speed = desired + (self.speed - desired) * math.exp(-dt / c.speed_tau)
        if modes.avoid:  # a hard cap: never coast into an obstacle while v relaxes
            self.speed = min(self.speed, speed_cap(found, c))
        left, right = self._wheels(self.speed, self.turn_rate)
        self._command = ((left + right) / 2, (right - left) / c.wheel_base)
        arm = self._arm_setpoint(modes, dt)
        return MotionOutput((left, right), arm, self._gripper_action(modes),
                            self._report(relative, modes))

    def _obstacles(self, modes: ActiveModes, relative: dict) -> list:
        prox = self._proximity
        if not modes.avoid or prox is None:
            return []
        angles = prox.angles if len(prox.angles) == len(prox.values) else self.config.sensor_angles
        known = []
        if relative["target"] is not None and "target" in (modes.avoid | modes.approach | modes.pursue):
            known.append(relative["target"])
        if self._gripper is not None and self._gripper.object_present:
            known.append((self.config.grasp_x, 0.0))
        return unmask(obstacles(prox.values, angles, self.config), known, self.config)

    def _wheels(self, v: float, omega: float) -> tuple[float, float]:
        half = omega * self.config.wheel_base / 2
        left, right = v - half, v + half
        peak = max(abs(left), abs(right))
        if peak > self.config.max_wheel_speed:  # scale both: keeps the curvature
            scale = self.config.max_wheel_speed / peak
            left, right = left * scale, right * scale
        return left, right

    def _report(self, relative: dict, modes: ActiveModes) -> MotionReport:
        c = self.config
        out: dict = {}
        for subject, rel in relative.items():
            if rel is None:
                continue
            out[f"{subject}_distance"] = math.hypot(*rel)
            out[f"{subject}_bearing"] = math.atan2(rel[1], rel[0])
        target, ground = relative["target"], relative["ground"]
        out["target_reached"] = target is not None and abs(target[0] - c.grasp_x) <= \
            c.target_tolerance and abs(target[1]) <= c.target_tolerance
        # The grasp point has reached the aim point (ground_margin inside the near edge) and is
        # not yet a further ground_margin beyond it (then the fix is stale, e.g. behind us).
        out["ground_reached"] = ground is not None and -c.ground_margin <= ground[0] - \
            c.grasp_x <= c.ground_tolerance and abs(ground[1]) <= c.ground_lateral_tolerance
        v, omega = self._command
        return MotionReport(**out, heading_rate=omega, speed=v, modes=modes.labels())
