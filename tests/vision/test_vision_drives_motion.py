"""Vision and motion together: rendered frames -> VisionCore -> MotionCore -> kinematic robot.

Checks that the two cores agree on where a brick is (vision's distance is the region's lower edge,
motion adds half a brick to aim at the centre) so the brick ends up at the grasp point.
"""

from __future__ import annotations

import math

from nad.bus_schemas import Detections
from nad.services.motion import MotionCore
from nad.services.vision import VisionCore, default_camera_model
from tests.motion.kinematic_world import DT, HEADER, World, behaviors
from tests.vision.synthetic_camera import RED, Box, render


def test_rendered_brick_is_approached_to_the_grasp_point():
    camera = default_camera_model()
    vision, motion = VisionCore(), MotionCore()
    world = World(brick=(0.24, 0.06), brick_in_ir=False)
    active = behaviors("pursueTarget", "approachTarget")
    seen = []
    for _ in range(250):
        bx, by = world.brick_relative()
        frame = render(camera, [Box(bx, by, 0.025, RED, yaw=-world.theta)])
        found = vision.process(frame, camera, "red")
        red = next(d for d in found if d.color == "red")
        seen.append((red.visible, red.at_bottom))
        out = motion.step(
            dt=DT,
            behaviors=active,
            odometry=world.odometry(),
            detections=Detections(
                header=HEADER, image_stamp=0, detections=found, target_color="red"
            ),
        )
        world.drive(*out.wheels)
        if out.state.target_reached and out.state.speed < 1e-3:
            break
    bx, by = world.brick_relative()
    assert out.state.target_reached
    assert abs(bx - 0.060) <= 0.012 and abs(by) <= 0.012, (bx, by)
    # Fully in view at first; at the end the brick's lower edge is below the view, so vision's
    # distance is only an upper bound and motion had to keep its dead-reckoned range.
    assert seen[0] == (True, False)
    assert seen[-1] in ((True, True), (False, False))
    assert math.hypot(world.x, world.y) > 0.15
