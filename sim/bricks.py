"""Pushable bricks with floor friction.

Top-down there is no gravity, so floor friction is a pivot and a gear joint to the static body
with no error correction (max_bias = 0) and a force / torque cap: they only brake motion,
up to mu * m * g, like sliding friction.
"""

from __future__ import annotations

import pymunk

from nad.sim import layers
from nad.sim.bodies import body_pose
from nad.sim.scenario import BrickSpec

GRAVITY = 9.81
BRICK_FRICTION = 0.6


class Brick:
    """A square brick: a pymunk box dragged by floor friction (pivot and gear joints to the
    static body, force ``floor_mu * m * g``), lifted off the floor while the gripper holds it."""

    def __init__(self, spec: BrickSpec, space: pymunk.Space, floor_mu: float):
        self.name, self.color, self.size = spec.name, spec.color, spec.size
        self.space = space
        self.body = pymunk.Body()
        self.body.position = (spec.x, spec.y)
        self.body.angle = spec.theta
        self.shape = pymunk.Poly.create_box(self.body, (spec.size, spec.size))
        self.shape.mass = spec.mass
        self.shape.friction = BRICK_FRICTION
        self.shape.elasticity = 0.0
        self.shape.filter = layers.BRICK_FILTER
        static = space.static_body
        slide = pymunk.PivotJoint(static, self.body, (0, 0), (0, 0))
        slide.max_bias = 0.0
        slide.max_force = floor_mu * spec.mass * GRAVITY
        spin = pymunk.GearJoint(static, self.body, 0.0, 1.0)
        spin.max_bias = 0.0
        # a sliding square's friction torque is about force times a third of its side
        spin.max_force = floor_mu * spec.mass * GRAVITY * spec.size / 3
        self.friction = (slide, spin)
        space.add(self.body, self.shape, *self.friction)
        self.on_floor = True

    def lift(self) -> None:
        """Grasped: no floor friction any more."""
        if self.on_floor:
            self.space.remove(*self.friction)
            self.on_floor = False

    def put_down(self) -> None:
        if not self.on_floor:
            self.space.add(*self.friction)
            self.shape.filter = layers.BRICK_FILTER
            self.on_floor = True

    @property
    def pose(self) -> tuple[float, float, float]:
        return body_pose(self.body)
