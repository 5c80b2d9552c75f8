"""The Khepera II base: a dynamic disc driven by two wheels, with encoders and odometry.

Each substep the wheel speeds move toward the command at a finite acceleration and the body's
velocity is set from them inside pymunk's velocity update, i.e. *before* the collision solver
runs (setting ``body.velocity`` before ``space.step`` would move the body by the unsolved
velocity first and let it creep into walls). The solver may then stop or deflect it: a blocked
robot keeps its wheels turning, so the encoders count slip. The encoders count whole pulses of
0.08 mm of wheel travel; the odometry pose is integrated from the pulse counts only.
"""

from __future__ import annotations

import math

import pymunk
from pymunk._chipmunk import ffi, lib

from nad.bus_schemas import UNSTAMPED, Odometry
from nad.bus_schemas.robot import (
    BODY_RADIUS,
    METRES_PER_PULSE,
    WHEEL_BASE,
    odometry_step,
)
from nad.sim import layers
from nad.sim.bodies import body_pose
from nad.sim.realism.spec import IDEAL, WheelsRealism, stream
from nad.sim.scenario import RobotSpec

MASS = 0.08
BODY_FRICTION = 0.5


def _finite_or_zero(v: float) -> float:
    return v if math.isfinite(v) else 0.0


class DiffDrive:
    """The robot's disc body driven by two wheels: speeds approach the command at ``max_accel``,
    encoders count pulses and integrate an odometry pose (slip shows as its drift)."""

    def __init__(
        self,
        spec: RobotSpec,
        space: pymunk.Space,
        filters: layers.RobotLayers = layers.FIRST_ROBOT,
        wheels: WheelsRealism = IDEAL.wheels,
        seed: int = 0,
        index: int = 0,
    ):
        """``wheels``: drawn slip and motor lag (default: none); slip noise comes from the
        ``wheels.slip`` stream of ``seed`` and robot ``index``."""
        self.max_speed = spec.max_speed
        self.max_accel = spec.max_accel
        self.body = pymunk.Body(MASS, pymunk.moment_for_circle(MASS, 0, BODY_RADIUS))
        self.body.position = (spec.x, spec.y)
        self.body.angle = spec.theta
        self.shape = pymunk.Circle(self.body, BODY_RADIUS)
        self.shape.filter = filters.body
        self.shape.friction = BODY_FRICTION
        self.shape.elasticity = 0.0
        # Chipmunk calls the velocity function straight (a cffi callback kept alive here),
        # not through pymunk's ``velocity_func`` wrapper, which costs more than the function
        self._velocity_cb = ffi.callback("cpBodyVelocityFunc", self._drive)
        lib.cpBodySetVelocityUpdateFunc(self.body._body, self._velocity_cb)
        space.add(self.body, self.shape)
        self.command = (0.0, 0.0)
        self.wheel = [0.0, 0.0]  # actual wheel surface speeds, m/s
        self._travel = [0.0, 0.0]  # exact wheel travel in pulses (hidden; encoders quantise it)
        self.pulses = [0, 0]
        self._pose = [0.0, 0.0, 0.0]  # odometry pose from the pulse counts
        self.real = wheels
        self.slips = wheels.slip > 0 or wheels.slip_noise > 0
        self.traction = (1.0, 1.0)  # share of the wheel speed the floor turns into motion
        self._slip_rng = stream(seed, "wheels.slip", index) if self.slips else None
        self._v = self._omega = 0.0  # the body's speed and turn rate the wheels impose

    @property
    def pose(self) -> tuple[float, float, float]:
        """The body's x, y and angle by Chipmunk's getters (which pymunk's properties call)."""
        return body_pose(self.body)

    def new_tick(self) -> None:
        """Draw this tick's traction per wheel (wheels that slip); the encoders count the wheel,
        not the motion, so slip shows as odometry drift."""
        if self._slip_rng is not None:  # set exactly when the wheels slip
            w = self.real
            lost = w.slip + w.slip_noise * self._slip_rng.standard_normal(2)
            left, right = (float(min(1.0, max(0.0, 1.0 - x))) for x in lost)
            self.traction = (left, right)

    def set_command(self, left: float, right: float) -> None:
        lim = self.max_speed
        self.command = (
            max(-lim, min(lim, _finite_or_zero(left))),
            max(-lim, min(lim, _finite_or_zero(right))),
        )

    def before_step(self, h: float) -> None:
        """Count this substep's encoder pulses, then ramp the wheels toward the command.

        pymunk moves the body at the start of a step with the velocity set in the previous
        step, so the encoders advance with the wheel speeds from before the ramp.
        """
        self._count(h)
        dv = self.max_accel * h
        lag = self.real.motor_lag
        wheel, command = self.wheel, self.command
        for i in (0, 1):
            if wheel[i] == command[i] and wheel[i] != 0.0:
                continue  # at the command: the ramp adds +0.0 (zero is ramped: its sign may flip)
            err = command[i] - wheel[i]
            if lag > 0:  # the speed controller's first-order response, then the acceleration limit
                err *= 1.0 - math.exp(-h / lag)
            wheel[i] += max(-dv, min(dv, err))
        vl, vr = wheel
        if self.slips:
            vl, vr = vl * self.traction[0], vr * self.traction[1]
        self._v, self._omega = (vl + vr) / 2, (vr - vl) / WHEEL_BASE

    def substeps(self, h: float, n: int, step, cp_space) -> None:
        """``n`` substeps of ``h`` of the only robot of a world with nothing else to move
        between them: ``before_step`` then ``step(cp_space, h)`` each time. Wheels at their
        (non-zero) command stay there all tick, so there only the encoders' count is left of
        ``before_step``: the same additions of the same constant travel, one after another."""
        wheel, command = self.wheel, self.command
        k = 0
        while k < n and not (wheel[0] == command[0] != 0.0 and wheel[1] == command[1] != 0.0):
            self.before_step(h)
            step(cp_space, h)
            k += 1
        if k == n:
            return
        if k == 0:  # this tick's traction (or the first speeds) as before_step sets them
            vl, vr = wheel
            if self.slips:
                vl, vr = vl * self.traction[0], vr * self.traction[1]
            self._v, self._omega = (vl + vr) / 2, (vr - vl) / WHEEL_BASE
        travel = self._travel
        t0, t1 = travel
        c0, c1 = wheel[0] * h / METRES_PER_PULSE, wheel[1] * h / METRES_PER_PULSE
        p0, p1 = self.pulses
        floor, mpp = math.floor, METRES_PER_PULSE
        for _ in range(n - k):
            t0 += c0
            t1 += c1
            # the epsilon as in _count
            q0, q1 = floor(t0 + 1e-6), floor(t1 + 1e-6)
            if q0 != p0 or q1 != p1:
                x, y, th = self._pose
                dl, dr = (q0 - p0) * mpp, (q1 - p1) * mpp
                self._pose = list(odometry_step(x, y, th, dl, dr, WHEEL_BASE))
                p0, p1 = q0, q1
            step(cp_space, h)
        travel[0], travel[1] = t0, t1
        self.pulses = [p0, p1]

    def _drive(
        self,
        cp_body,
        gravity,
        damping: float,
        dt: float,
        angle=lib.cpBodyGetAngle,
        velocity=lib.cpBodySetVelocity,
        turn=lib.cpBodySetAngularVelocity,
        cos=math.cos,
        sin=math.sin,
    ) -> None:
        """Chipmunk's velocity function: the wheels impose the body's velocity, along its
        heading after this step's position update (Chipmunk's own getter and setters, bound
        as defaults: this runs in every substep)."""
        a = angle(cp_body)
        v = self._v
        velocity(cp_body, (v * cos(a), v * sin(a)))
        turn(cp_body, self._omega)

    def _count(self, h: float) -> None:
        """Advance the encoders by the wheels' travel and integrate odometry from whole pulses."""
        wheel, travel = self.wheel, self._travel
        if not (wheel[0] or wheel[1]):
            return  # still wheels: the travel, and so the pulses counted from it, stay
        old = self.pulses
        travel[0] += wheel[0] * h / METRES_PER_PULSE
        travel[1] += wheel[1] * h / METRES_PER_PULSE
        # the epsilon keeps an exact multiple (0.8 mm = 10 pulses) from reading one short
        new = [math.floor(travel[0] + 1e-6), math.floor(travel[1] + 1e-6)]
        self.pulses = new
        dl = (new[0] - old[0]) * METRES_PER_PULSE
        dr = (new[1] - old[1]) * METRES_PER_PULSE
        if dl or dr:
            x, y, th = self._pose
            self._pose = list(odometry_step(x, y, th, dl, dr, WHEEL_BASE))

    def odometry(self) -> Odometry:
        """Encoders (m) and the pose integrated from them, in the odometry frame (start pose = 0);
        the raw pulse counts (what the emulated serial firmware reports) are :attr:`pulses`."""
        vl, vr = self.wheel
        x, y, th = self._pose
        return Odometry(
            header=UNSTAMPED,
            left=self.pulses[0] * METRES_PER_PULSE,
            right=self.pulses[1] * METRES_PER_PULSE,
            x=x,
            y=y,
            theta=th,
            v=(vl + vr) / 2,
            omega=(vr - vl) / WHEEL_BASE,
        )
