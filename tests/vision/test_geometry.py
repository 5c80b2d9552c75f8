"""Angle and distance of detected regions against the geometry that rendered them."""

from __future__ import annotations

import math

import pytest

from nad.services.vision import VisionCore, camera_model, default_camera_model
from tests.vision.synthetic_camera import (
    BLUE,
    GREEN,
    LIGHTYELLOW,
    RED,
    Box,
    near_edge_point,
    project,
    rectangle,
    render,
)

CAMERAS = {
    "default": default_camera_model(),
    "steep": camera_model(160, 120, tilt=0.95),  # sees 4-12 cm
    "shallow": camera_model(160, 120, tilt=0.22),  # sees 12-60 cm
}
# (camera, near-edge distance m, bearing deg) covering 5-60 cm with the region fully in view.
CASES = [
    ("steep", 0.05, 0),
    ("steep", 0.05, 12),
    ("steep", 0.07, -10),
    ("steep", 0.09, 5),
    ("default", 0.08, 0),
    ("default", 0.10, 15),
    ("default", 0.15, -20),
    ("default", 0.22, 10),
    ("default", 0.26, -5),
    ("shallow", 0.15, 0),
    ("shallow", 0.25, 18),
    ("shallow", 0.35, -15),
    ("shallow", 0.45, 8),
    ("shallow", 0.60, 0),
    ("shallow", 0.60, -12),
]


def _detection(detections, color):
    return next(d for d in detections if d.color == color)


def _assert_close(det, true_angle, true_distance):
    assert det.visible
    assert abs(math.degrees(det.angle - true_angle)) <= 2.0, (
        f"angle {math.degrees(det.angle):.2f} deg, true {math.degrees(true_angle):.2f} deg"
    )
    tolerance = max(0.10 * true_distance, 0.01)
    assert abs(det.distance - true_distance) <= tolerance, (
        f"distance {det.distance:.4f} m, true {true_distance:.4f} m"
    )


@pytest.mark.parametrize(("cam", "distance", "bearing_deg"), CASES)
def test_brick_angle_and_distance_match_geometry(cam, distance, bearing_deg):
    camera = CAMERAS[cam]
    b = math.radians(bearing_deg)
    side = 0.025
    box = Box(distance * math.cos(b) + side / 2, distance * math.sin(b), side, RED)
    core = VisionCore()
    det = _detection(core.process(render(camera, [box]), camera, "red"), "red")
    near = near_edge_point(box)
    _assert_close(det, math.atan2(box.y, box.x), math.hypot(*near))
    assert not det.at_bottom
    assert det.role == "target"


@pytest.mark.parametrize(("cam", "distance", "bearing_deg"), CASES)
def test_floor_patch_angle_and_distance_match_geometry(cam, distance, bearing_deg):
    camera = CAMERAS[cam]
    b = math.radians(bearing_deg)
    depth = width = max(0.03, 0.15 * distance)  # far patches need more pixels
    patch = rectangle(distance * math.cos(b), distance * math.sin(b), depth, width, LIGHTYELLOW)
    core = VisionCore()
    det = _detection(
        core.process(render(camera, [patch]), camera, None, "lightyellow"), "lightyellow"
    )
    near = near_edge_point(patch)
    centre = (near[0] + depth / 2, near[1])
    _assert_close(det, math.atan2(centre[1], centre[0]), math.hypot(*near))
    assert det.kind == "ground" and det.role == "ground"


def test_bottom_row_and_at_bottom_follow_the_image_edge():
    camera = default_camera_model()
    core = VisionCore()
    # A long patch starting right under the robot reaches the bottom image row.
    under = rectangle(0.0, 0.0, 0.2, 0.1, LIGHTYELLOW)
    det = _detection(core.process(render(camera, [under]), camera), "lightyellow")
    assert det.at_bottom and det.bottom_row == 119
    # The bottom row looks at the nearest visible floor, so the distance is the view's lower limit
    # (the floor line at the image's lower boundary), an upper bound of the true 0.0 m.
    assert project([(det.distance, 0.0, 0.0)], camera)[0][1] == pytest.approx(119.5, abs=0.05)
    assert 0.05 < det.distance < 0.065
    # Farther away it does not.
    far = rectangle(0.15, 0.0, 0.05, 0.05, LIGHTYELLOW)
    det = _detection(core.process(render(camera, [far]), camera), "lightyellow")
    assert not det.at_bottom and det.bottom_row < 119


def test_angle_sign_is_left_positive():
    camera = default_camera_model()
    core = VisionCore()
    left = _detection(
        core.process(render(camera, [Box(0.15, 0.04, 0.025, GREEN)]), camera), "green"
    )
    right = _detection(
        core.process(render(camera, [Box(0.15, -0.04, 0.025, GREEN)]), camera), "green"
    )
    assert left.angle > 0.1 and right.angle < -0.1
    assert left.angle == pytest.approx(-right.angle, abs=math.radians(1.0))


def test_camera_none_uses_the_default_camera():
    camera = default_camera_model()
    image = render(camera, [Box(0.12, 0.01, 0.025, BLUE)])
    core = VisionCore()
    assert core.process(image, None) == core.process(image, camera)


def test_distance_uses_camera_forward_offset():
    core = VisionCore()
    near = default_camera_model()
    shifted = camera_model(160, 120, forward=0.05)
    box = Box(0.20, 0.0, 0.025, RED)
    # Same picture, camera 3 cm further forward on the robot: distance from the centre grows by 3 cm.
    image = render(near, [box])
    d0 = _detection(core.process(image, near), "red").distance
    d1 = _detection(core.process(image, shifted), "red").distance
    assert d1 - d0 == pytest.approx(0.03, abs=1e-6)


def test_pixel_floor_areas_add_up_to_the_floor_a_patch_covers():
    """A 10 x 10 cm floor square 0.15-0.25 m ahead: its pixels' floor areas sum to 0.01 m^2."""
    import numpy as np

    from nad.services.vision.geometry import floor_pixel, pixel_floor_area

    cam = default_camera_model(160, 120)
    corners = [
        floor_pixel(x, y, cam, 120, 160)
        for x, y in ((0.15, 0.05), (0.15, -0.05), (0.25, -0.05), (0.25, 0.05))
    ]
    assert all(c is not None for c in corners)
    mask = np.zeros((120, 160), np.uint8)
    import cv2

    cv2.fillConvexPoly(mask, np.array([[round(u), round(v)] for u, v in corners], np.int32), 1)
    rows, cols = np.nonzero(mask)
    total = sum(pixel_floor_area(float(v), cam, 120, 160) or 0.0 for v in rows)
    assert total == pytest.approx(0.01, rel=0.12), total
    assert pixel_floor_area(0.0, camera_model(160, 120, tilt=0.0), 120, 160) is None  # sky
