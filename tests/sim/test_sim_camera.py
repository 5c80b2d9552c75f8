"""Camera: intrinsics, bearing, the bottom-edge row, occlusion, near-plane clipping."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from nad.sim.world import Commands
from tests.sim.sim_testkit import HUE, brick, color_mask, make_world, run


def project(model, robot, point):
    """Pinhole projection worked out here from the CameraModel alone (not the renderer's code)."""
    rx, ry, rth = robot
    c, s = math.cos(rth), math.sin(rth)
    cx, cy, cz = rx + model.forward * c, ry + model.forward * s, model.height
    dx, dy, dz = point[0] - cx, point[1] - cy, point[2] - cz
    ahead, left = dx * c + dy * s, -dx * s + dy * c
    ct, st = math.cos(model.tilt), math.sin(model.tilt)
    z = ahead * ct - dz * st
    return model.cx + model.fx * (-left) / z, model.cy + model.fy * (-(ahead * st + dz * ct)) / z


def test_image_and_model_follow_the_camera_defaults():
    w = make_world()
    image, model = w.camera()
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert model.height == 0.060 and model.tilt == 0.61 and model.forward == 0.020
    assert model.hfov == pytest.approx(math.radians(60)) and model.vfov == pytest.approx(
        math.radians(45)
    )
    assert model.fx == pytest.approx(80 / math.tan(math.radians(30)))
    assert model.fy == pytest.approx(60 / math.tan(math.radians(22.5)))
    assert (model.cx, model.cy) == (79.5, 59.5)


def test_camera_parameters_are_configurable():
    w = make_world(camera={"image_width": 320, "image_height": 240, "tilt": 0.4, "height": 0.08})
    image, model = w.camera()
    assert image.shape == (240, 320, 3)
    assert (model.tilt, model.height, model.cx) == (0.4, 0.08, 159.5)


def test_a_brick_straight_ahead_appears_centred():
    w = make_world(robot={"x": 0.3}, bricks=[brick(x=0.45, y=0.5)])
    mask = color_mask(w.camera()[0], HUE["green"])
    assert mask.sum() > 100
    cols = np.nonzero(mask)[1]
    assert cols.mean() == pytest.approx(w.camera()[1].cx, abs=0.5)


@pytest.mark.parametrize("bearing_deg", [20.0, -20.0])
def test_a_brick_off_axis_appears_where_the_intrinsics_put_it(bearing_deg):
    robot = (0.3, 0.5, 0.0)
    b = math.radians(bearing_deg)
    cam_x = robot[0] + 0.02
    # brick centre at this bearing from the optical centre, turned to face the camera
    bx, by = cam_x + 0.16 * math.cos(b), robot[1] + 0.16 * math.sin(b)
    w = make_world(robot={"x": robot[0], "y": robot[1]}, bricks=[brick(x=bx, y=by, theta=b)])
    image, model = w.camera()
    mask = color_mask(image, HUE["green"])
    u_expected, _ = project(model, robot, (bx, by, 0.0125))
    assert np.nonzero(mask)[1].mean() == pytest.approx(u_expected, abs=1.0)
    # left of centre for a positive bearing, and by more than a few pixels
    assert math.copysign(1, model.cx - u_expected) == math.copysign(1, bearing_deg)
    assert abs(model.cx - u_expected) > 30


@pytest.mark.parametrize("distance", [0.08, 0.12, 0.18, 0.24])
def test_the_bottom_edge_of_a_brick_lies_on_the_predicted_row(distance):
    size = 0.025
    w = make_world(robot={"x": 0.3}, bricks=[brick(x=0.3 + distance + size / 2, y=0.5)])
    image, m = w.camera()
    rows = np.nonzero(color_mask(image, HUE["green"]))[0]
    predicted = m.cy + m.fy * math.tan(math.atan(m.height / (distance - m.forward)) - m.tilt)
    assert rows.max() == pytest.approx(predicted, abs=1.0)


def test_a_brick_behind_an_obstacle_is_hidden():
    b = brick(x=0.55, y=0.5)
    box = {"shape": "box", "x": 0.45, "y": 0.5, "length": 0.02, "width": 0.1, "height": 0.05}
    seen = make_world(robot={"x": 0.3}, bricks=[b]).camera()[0]
    hidden = make_world(robot={"x": 0.3}, bricks=[b], obstacles=[box]).camera()[0]
    assert color_mask(seen, HUE["green"]).sum() > 50
    assert color_mask(hidden, HUE["green"]).sum() == 0


def test_a_brick_in_front_of_an_obstacle_is_drawn_over_it():
    b = brick(x=0.42, y=0.5)
    box = {"shape": "box", "x": 0.50, "y": 0.5, "length": 0.03, "width": 0.1, "height": 0.05}
    alone = color_mask(make_world(robot={"x": 0.3}, bricks=[b]).camera()[0], HUE["green"])
    front = color_mask(
        make_world(robot={"x": 0.3}, bricks=[b], obstacles=[box]).camera()[0], HUE["green"]
    )
    assert front.sum() == alone.sum() > 50


def test_the_nearer_of_two_overlapping_bricks_wins():
    near, far = brick("n", "red", x=0.44, y=0.5), brick("f", "blue", x=0.47, y=0.508)
    alone = color_mask(make_world(robot={"x": 0.3}, bricks=[near]).camera()[0], HUE["red"])
    for order in ([near, far], [far, near]):
        image = make_world(robot={"x": 0.3}, bricks=order).camera()[0]
        assert color_mask(image, HUE["red"]).sum() == alone.sum()
        assert color_mask(image, HUE["blue"]).sum() > 0


def test_polygons_reaching_behind_the_camera_are_clipped():
    # standing on a ground patch: it reaches behind the camera and fills the bottom of the view
    patch = {"color": "lightblue", "rect": [0.3, 0.3, 0.7, 0.7]}
    image = make_world(patches=[patch]).camera()[0]
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    bottom = hsv[-1]
    assert np.all(np.abs(bottom[:, 0].astype(int) - 103) <= 3) and np.all(bottom[:, 1] > 70)
    # driving along a wall 45 mm to the right: the wall shows on the right, floor on the left
    image = make_world(robot={"x": 0.5, "y": 0.045}).camera()[0]
    value = image.max(axis=2).astype(int)
    assert (value[:, -10:] > 200).mean() > 0.3
    assert (value[:, :10] > 200).mean() == 0.0


def test_the_view_changes_as_the_robot_turns_and_frames_are_cached_per_tick():
    w = make_world(robot={"x": 0.3}, bricks=[brick(x=0.45, y=0.5)])
    before = w.camera()[0]
    assert np.array_equal(before, w.camera()[0])
    run(w, Commands(-0.05, 0.05), 0.15)  # turning left moves the brick to the right
    after = color_mask(w.camera()[0], HUE["green"])
    assert np.nonzero(after)[1].mean() > np.nonzero(color_mask(before, HUE["green"]))[1].mean() + 20


@pytest.mark.parametrize("tilt", [0.61, 0.45])  # default tilt, shipped task scenarios
def test_a_raised_carried_brick_is_out_of_view_a_lowered_one_is_seen(tilt):
    cam = {"tilt": tilt}
    up = make_world(
        robot={"arm": 0.0, "holding": "g"}, bricks=[brick("g", "green", x=0.2, y=0.2)], camera=cam
    )
    assert color_mask(up.camera()[0], HUE["green"]).sum() == 0
    down = make_world(
        robot={"arm": 1.0, "holding": "g"}, bricks=[brick("g", "green", x=0.2, y=0.2)], camera=cam
    )
    mask = color_mask(down.camera()[0], HUE["green"])
    assert mask.sum() > 100 and mask[-1].any()  # at the grasp point it touches the bottom row


def test_a_non_convex_patch_keeps_its_notch():
    # a "C" opening toward the robot: every image row through it crosses its outline 4 times
    c_shape = [
        [0.55, 0.40],
        [0.75, 0.40],
        [0.75, 0.60],
        [0.55, 0.60],
        [0.55, 0.55],
        [0.70, 0.55],
        [0.70, 0.45],
        [0.55, 0.45],
    ]
    robot = (0.4, 0.5, 0.0)
    w = make_world(
        robot={"x": 0.4},
        patches=[{"color": "lightyellow", "polygon": c_shape}],
        camera={"tilt": 0.45},
    )
    image, model = w.camera()
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)

    def sat_at(x, y):
        u, v = project(model, robot, (x, y, 0.0))
        return int(hsv[round(v), round(u), 1])

    assert sat_at(0.60, 0.42) > 80 and sat_at(0.72, 0.50) > 80  # on the patch
    assert sat_at(0.60, 0.50) < 30  # in the notch: floor


@pytest.mark.parametrize("given", ["wall first", "box first"])
def test_an_exact_occlusion_overrules_the_centroid_order(given):
    """A long wall's centre is far, but the part before a small box is near: the box is drawn
    first (behind it) whichever order they come in, as the separating edge says."""
    from nad.sim.camera import Camera, _Prism

    def box(x0, y0, x1, y1):
        return _Prism.build(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]), 0.05, (0, 0, 255))

    wall, small = box(0.20, 0.0, 0.22, 2.0), box(0.40, 0.10, 0.42, 0.12)
    seen = (0.0, 0.0, 100.0, 100.0)  # overlapping screen boxes: their order matters
    pair = [(wall, seen), (small, seen)] if given == "wall first" else [(small, seen), (wall, seen)]
    assert Camera._order(pair, (0.0, 0.05)) == [small, wall]
