"""A picture of what vision saw: region outlines, centroids, angle and distance per colour."""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from nad.bus_schemas import CameraModel
from nad.services.vision.config import HUE_MAX, ColorSpec, VisionConfig
from nad.services.vision.core import VisionCore
from nad.services.vision.geometry import default_camera_model

WHITE = (255, 255, 255)


def ink(spec: ColorSpec | None, unknown: tuple[int, int, int] = WHITE) -> tuple[int, int, int]:
    """The BGR a colour's annotations are drawn in: the middle of its hue and saturation
    thresholds at full value, so each colour (a calibrated one too) is drawn in the colour vision
    looks for; ``unknown`` for a name without thresholds."""
    if spec is None:
        return unknown
    low, high = spec.hue
    hue = (low + high + (HUE_MAX + 1 if spec.wraps else 0)) // 2 % (HUE_MAX + 1)
    saturation = sum(spec.saturation) // 2
    hsv = np.array([[[hue, saturation, 255]]], dtype=np.uint8)
    b, g, r = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)[0, 0]
    return int(b), int(g), int(r)


def debug_image(
    core: VisionCore,
    image: np.ndarray,
    camera: CameraModel | None = None,
    target_color: str | None = None,
    ground_color: str | None = None,
    scale: int = 4,
) -> np.ndarray:
    """The frame enlarged ``scale`` times with each colour's largest region outlined, its centroid
    marked and "colour angle(deg) distance(cm)" written beside it; target and ground are marked
    T / G. Returns a new BGR image; the input is not modified."""
    camera = camera or default_camera_model(image.shape[1], image.shape[0])
    regions = core.regions(image, keep_masks=True, update=False)
    scale = max(1, int(scale))
    out = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    line = 0
    for name, region in regions.items():
        if region is None:
            continue
        color = ink(core.config.color(name))
        mask = cv2.resize(
            core.last_masks[name], None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST
        )
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, color, 1)
        cu, cv = ((c + 0.5) * scale for c in region.centroid)
        cv2.drawMarker(out, (int(cu), int(cv)), color, cv2.MARKER_CROSS, 3 * scale, 1)
        polar = core.measure(region, camera)
        tag = "T " if name == target_color else "G " if name == ground_color else ""
        text = f"{tag}{name}"
        if polar is not None:
            text += f" {math.degrees(polar[0]):+.1f}deg {polar[1] * 100:.1f}cm"
        if region.at_bottom:
            text += " (bottom)"
        line += 1
        cv2.putText(out, text, (4, 12 * line), cv2.FONT_HERSHEY_SIMPLEX, 0.4, color, 1, cv2.LINE_AA)
    return out


def mask_picture(
    masks: dict[str, np.ndarray],
    image: np.ndarray,
    title: str = "",
    rects: Sequence[tuple[str, tuple[int, int, int, int]]] = (),
    scale: int = 2,
    config: VisionConfig | None = None,
) -> np.ndarray:
    """One frame beside what the masks make of it: left the frame, right each colour's mask
    painted in its ink on black; marked rectangles outlined on both halves in their colour (the
    thresholds of ``config``, by default vision's default ones, give each colour's ink)."""
    config = config or VisionConfig.default()
    left = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    right = np.zeros_like(left)
    for name, mask in masks.items():
        big = cv2.resize(mask, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST) > 0
        right[big] = ink(config.color(name))
    for name, (x, y, w, h) in rects:
        outline = ink(config.color(name), unknown=(200, 200, 200))
        for half in (left, right):
            cv2.rectangle(
                half, (x * scale, y * scale), ((x + w) * scale - 1, (y + h) * scale - 1), outline, 1
            )
    tile = np.hstack([left, np.full((left.shape[0], 2, 3), 255, np.uint8), right])
    if title:
        cv2.putText(tile, title, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0), 2, cv2.LINE_AA)
        cv2.putText(
            tile, title, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA
        )
    return tile


def grid(tiles: list[np.ndarray], columns: int = 3) -> np.ndarray:
    """Tiles of one size in rows of ``columns`` (the last row padded with grey)."""
    h, w = tiles[0].shape[:2]
    rows = [tiles[i : i + columns] for i in range(0, len(tiles), columns)]
    pad = np.full((h, w, 3), 64, np.uint8)
    lines = [np.hstack([*r, *[pad] * (columns - len(r))]) for r in rows]
    gap = np.full((4, lines[0].shape[1], 3), 32, np.uint8)
    return np.vstack([x for line in lines for x in (line, gap)][:-1])
