"""A video file stands in for the robot's camera: nad-camera publishes its frames with a camera model."""

from __future__ import annotations

import math
import time

import cv2
import numpy as np
import pytest

from nad.services.camera.core import Mounting, camera_image
from nad.services.runtime import Node


def test_model_follows_the_field_of_view():
    m = Mounting(hfov=math.radians(60)).model(160, 120)
    assert m.fx == pytest.approx(80 / math.tan(math.radians(30)))
    assert m.vfov == pytest.approx(2 * math.atan(60 / m.fx))
    assert (m.cx, m.cy) == (79.5, 59.5)
    with pytest.raises(ValueError, match="positive"):
        Mounting().model(0, 120)


def test_camera_image_rejects_a_wrong_frame():
    with pytest.raises(ValueError, match="HxWx3 uint8"):
        camera_image(np.zeros((4, 4, 3), np.float32), 0, Mounting().model(4, 4))
    grey = camera_image(np.full((2, 3), 7, np.uint8), 5, Mounting().model(3, 2))
    assert grey.step == 9 and grey.data == bytes([7]) * 18 and grey.timestamp.nsec == 5


def test_video_file_is_published(bus, procs, tmp_path):
    video = tmp_path / "run.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (320, 240))
    for i in range(5):
        frame = np.zeros((240, 320, 3), np.uint8)
        frame[:, : 60 * (i + 1)] = (0, 0, 200)
        writer.write(frame)
    writer.release()
    frames = []
    with Node("probe") as node:
        node.subscribe("camera/image", lambda m, _k: frames.append(m))
        procs.service("camera", "--device", str(video), "--fps", "20")
        deadline = time.monotonic() + 15
        while len(frames) < 3 and time.monotonic() < deadline:
            node.poll(0.1)
    assert len(frames) >= 3
    f = frames[0]
    assert (f.width, f.height, f.encoding, f.step) == (160, 120, "bgr8", 480)
    assert len(f.data) == 160 * 120 * 3
    assert f.camera.fx == pytest.approx(80 / math.tan(math.radians(30)))
    reds = [np.frombuffer(x.data, np.uint8).reshape(120, 160, 3)[60, :, 2].mean() for x in frames]
    assert reds == sorted(reds)  # the red band widens frame by frame


def test_missing_device_is_a_clear_error(bus, procs, tmp_path):
    p = procs.service("camera", "--device", str(tmp_path / "nope.avi"))
    assert p.wait(timeout=20) == 2
    assert "cannot open it as a camera" in procs.errors("camera")


def test_a_frame_bigger_than_the_bus_takes_is_a_clear_error(bus, procs, tmp_path):
    video = tmp_path / "one.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (64, 48))
    writer.write(np.zeros((48, 64, 3), np.uint8))
    writer.release()
    p = procs.service(
        "camera",
        "--device",
        str(video),
        "--width",
        "3840",
        "--height-px",
        "2160",
    )
    assert p.wait(timeout=20) == 2
    assert "3840x2160 are bigger than the bus takes (1920x1080)" in procs.errors("camera")
