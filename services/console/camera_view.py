"""Camera frames -> JPEG for the page, and detections -> where to draw them on the image."""

from __future__ import annotations

import base64
import math
from typing import Any

import cv2
import numpy as np

from nad.bus_schemas import CameraImage, Detections


def jpeg_b64(img: CameraImage, quality: int = 85) -> str | None:
    """The frame as base64 JPEG, or None when its size does not match its data."""
    channels = 1 if img.encoding == "mono8" else 3
    if (
        img.width <= 0
        or img.height <= 0
        or img.step < img.width * channels
        or len(img.data) < img.step * img.height
    ):
        return None
    rows = np.frombuffer(img.data, np.uint8, count=img.step * img.height).reshape(
        img.height, img.step
    )
    pixels = rows[:, : img.width * channels].reshape(img.height, img.width, channels)
    if img.encoding == "rgb8":
        pixels = pixels[:, :, ::-1]
    ok, buf = cv2.imencode(
        ".jpg", np.ascontiguousarray(pixels), [cv2.IMWRITE_JPEG_QUALITY, quality]
    )
    return base64.b64encode(buf.tobytes()).decode() if ok else None


def overlay(det: Detections, img: CameraImage | None) -> list[dict[str, Any]]:
    """Each visible region as image coordinates: the centroid column from its angle (pinhole),
    the lower edge row, and a square of the region's area (vision reports no bounding box)."""
    out = []
    for d in det.detections:
        if not d.visible:
            continue
        item: dict[str, Any] = {
            "color": d.color,
            "kind": d.kind,
            "role": d.role,
            "distance": round(d.distance, 3),
            "angle": round(d.angle, 4),
            "area": round(d.area, 5),
            "at_bottom": d.at_bottom,
        }
        if img is not None:
            cam, w, h = img.camera, img.width, img.height
            item["x"] = round(cam.cx - cam.fx * math.tan(d.angle), 1)  # angle left-positive
            item["bottom"] = d.bottom_row if d.bottom_row >= 0 else h - 1
            item["size"] = round(math.sqrt(max(d.area, 0.0) * w * h), 1)
        out.append(item)
    return out
