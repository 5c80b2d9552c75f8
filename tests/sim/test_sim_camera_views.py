"""The renderer's kept views: a pose asked for again gives the same pixels, read-only."""

from __future__ import annotations

import numpy as np
import pytest

from nad.sim.camera import VIEWS_KEPT
from nad.sim.world import World


def _camera_and_bricks():
    world = World.from_scenario("task1a")
    return world.cam, world.visible_bricks()


def test_a_pose_asked_for_again_gives_the_same_pixels_that_no_caller_can_change():
    cam, bricks = _camera_and_bricks()
    first = cam.render(0.3, 0.4, 0.5, bricks)
    with pytest.raises(ValueError):  # a caller drawing on it would change what is kept
        first[:] = 0
    with pytest.raises(ValueError):
        first.flags.writeable = True
    again = cam.render(0.3, 0.4, 0.5, bricks)
    fresh, _ = _camera_and_bricks()
    assert np.array_equal(again, fresh.render(0.3, 0.4, 0.5, bricks))
    assert again.any()


def test_views_of_other_poses_and_moved_bricks_are_drawn_anew():
    cam, bricks = _camera_and_bricks()
    poses = [(0.2 + 0.03 * i, 0.5, 0.1 * i) for i in range(VIEWS_KEPT + 3)]
    frames = [cam.render(*pose, bricks) for pose in poses]  # more than are kept: some dropped
    reference, _ = _camera_and_bricks()
    for pose, frame in zip(poses, frames, strict=True):
        assert np.array_equal(frame, reference.render(*pose, bricks))
        assert np.array_equal(cam.render(*pose, bricks), frame)
    moved = [(name, x + 0.05, y, theta, size, color) for name, x, y, theta, size, color in bricks]
    assert not np.array_equal(cam.render(*poses[0], moved), frames[0])


def test_a_scripted_body_moved_between_two_frames_is_drawn_where_it_is_now():
    """The kept views are keyed on the movers too: the same robot pose with a box moved into
    view is not the view kept from before."""
    cam, bricks = _camera_and_bricks()
    pose = (0.3, 0.4, 0.0)
    square = np.array([[-0.04, -0.04], [0.04, -0.04], [0.04, 0.04], [-0.04, 0.04]])
    away = cam.render(*pose, bricks, movers=[(square + (0.05, 0.05), 0.06)])
    ahead = cam.render(*pose, bricks, movers=[(square + (0.45, 0.4), 0.06)])
    reference, _ = _camera_and_bricks()
    assert np.array_equal(
        ahead, reference.render(*pose, bricks, movers=[(square + (0.45, 0.4), 0.06)])
    )
    assert not np.array_equal(away, ahead)
