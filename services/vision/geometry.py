"""Pinhole geometry of the tilted robot camera: image pixel -> point on the floor.

Pixel coordinates follow OpenCV: integer (u, v) is the centre of pixel column u / row v, so the
lower boundary of row r lies at v = r + 0.5. The camera looks forward along the robot's x axis,
pitched down by ``tilt``; it has no roll or yaw.
"""

from __future__ import annotations

import math

from nad.bus_schemas import CameraModel, robot

MIN_DEPRESSION = 1e-3  # rays flatter than this never meet the floor within the arena


def default_camera_model(
    width: int = robot.CAMERA_WIDTH, height: int = robot.CAMERA_HEIGHT_PX
) -> CameraModel:
    """The default camera (bus_schemas.robot) for a ``width`` x ``height`` image."""
    return camera_model(width, height)


def camera_model(
    width: int,
    height: int,
    *,
    cam_height: float = robot.CAMERA_HEIGHT,
    tilt: float = robot.CAMERA_TILT,
    hfov: float = robot.CAMERA_HFOV,
    vfov: float = robot.CAMERA_VFOV,
    forward: float = robot.CAMERA_FORWARD,
) -> CameraModel:
    """A centred pinhole model with focal lengths from the fields of view."""
    return CameraModel.from_fov(
        width, height, hfov=hfov, vfov=vfov, cam_height=cam_height, tilt=tilt, forward=forward
    )


def focal_y(camera: CameraModel, rows: int) -> float:
    """fy, or (when the model leaves it 0) the one implied by the vertical field of view."""
    if camera.fy > 0:
        return camera.fy
    return (rows / 2) / math.tan(camera.vfov / 2)


def focal_x(camera: CameraModel, cols: int) -> float:
    if camera.fx > 0:
        return camera.fx
    return (cols / 2) / math.tan(camera.hfov / 2)


def row_forward_distance(v: float, camera: CameraModel, rows: int) -> float | None:
    """Forward floor distance from the *camera* of the floor line seen at image row ``v``.

    A pitched pinhole maps every image row onto a floor line perpendicular to the heading, at
    height / tan(tilt + atan((v - cy) / fy)). None when the row looks at or above the horizon.
    """
    depression = camera.tilt + math.atan((v - camera.cy) / focal_y(camera, rows))
    if depression < MIN_DEPRESSION:
        return None
    return camera.height / math.tan(depression)


def pixel_azimuth(u: float, v: float, camera: CameraModel, rows: int, cols: int) -> float:
    """Horizontal direction (rad, left positive) of the ray through pixel (u, v), from the camera.

    The plain pinhole angle atan((cx - u) / fx) ignores the tilt and underestimates the floor
    bearing by up to ~5 deg at the image edges for a 35 deg tilt; the ray's true azimuth does not.
    """
    xu = (u - camera.cx) / focal_x(camera, cols)
    yv = (v - camera.cy) / focal_y(camera, rows)
    ahead = math.cos(camera.tilt) - yv * math.sin(camera.tilt)
    return math.atan2(-xu, ahead)


def pixel_floor_area(v: float, camera: CameraModel, rows: int, cols: int) -> float | None:
    """Floor area, m^2, one pixel of image row ``v`` covers: its depth (the floor between the
    row's two edges) times its width (the ray's distance along the optical axis over fx). None
    when the row does not see the floor."""
    near, far = (
        row_forward_distance(v + 0.5, camera, rows),
        row_forward_distance(v - 0.5, camera, rows),
    )
    if near is None or far is None:
        return None
    ahead = row_forward_distance(v, camera, rows) or near
    depth_on_axis = ahead * math.cos(camera.tilt) + camera.height * math.sin(camera.tilt)
    return (far - near) * depth_on_axis / focal_x(camera, cols)


def floor_point(
    u_bearing: float, v_bearing: float, v_edge: float, camera: CameraModel, rows: int, cols: int
) -> tuple[float, float] | None:
    """Robot-frame floor point (x, y) on the row ``v_edge``, in the direction of pixel
    (u_bearing, v_bearing). None when that row does not meet the floor."""
    ahead = row_forward_distance(v_edge, camera, rows)
    if ahead is None:
        return None
    azimuth = pixel_azimuth(u_bearing, v_bearing, camera, rows, cols)
    return ahead + camera.forward, ahead * math.tan(azimuth)


def floor_pixel(
    x: float, y: float, camera: CameraModel, rows: int, cols: int
) -> tuple[float, float] | None:
    """Image pixel (u, v) of the robot-frame floor point (x, y); None behind the camera."""
    ahead = x - camera.forward
    z = ahead * math.cos(camera.tilt) + camera.height * math.sin(camera.tilt)
    if z <= 1e-6:
        return None
    u = camera.cx - focal_x(camera, cols) * y / z
    v = (
        camera.cy
        - focal_y(camera, rows)
        * (ahead * math.sin(camera.tilt) - camera.height * math.cos(camera.tilt))
        / z
    )
    return u, v
