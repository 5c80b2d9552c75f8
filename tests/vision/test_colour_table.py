"""The colour table gives every colour's mask exactly as ``cv2.inRange`` on the frame's HSV."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nad.services.vision.colour_table import MAX_COLOURS, ColourTable, colour_table
from nad.services.vision.core import VisionCore, _bounds


def _in_range(image: np.ndarray, bounds) -> list[np.ndarray]:
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    out = []
    for ranges in bounds:
        mask = cv2.inRange(hsv, ranges[0][0], ranges[0][1])
        for low, high in ranges[1:]:
            mask = cv2.bitwise_or(mask, cv2.inRange(hsv, low, high))
        out.append(mask)
    return out


def _bounds_of_default() -> list:
    return [_bounds(spec) for spec in VisionCore().config.colors]


def test_bgr_colours_get_the_masks_in_range_gives():
    bounds = _bounds_of_default()
    # every blue and green with every 8th red (2^21 colours) in one frame, some of them
    # learned by the table in small frames first
    blue, green, red = np.meshgrid(
        np.arange(256, dtype=np.uint8),
        np.arange(256, dtype=np.uint8),
        np.arange(0, 256, 8, dtype=np.uint8),
        indexing="ij",
    )
    image = np.stack([blue, green, red], axis=-1).reshape(2048, 1024, 3)
    table = ColourTable(bounds)
    rng = np.random.default_rng(3)
    for _ in range(20):  # some colours learned a few at a time, at any place in a frame
        table.masks(rng.integers(0, 256, (7, 5, 3), dtype=np.uint8))
    got, want = table.masks(image), _in_range(image, bounds)
    for k, (g, w) in enumerate(zip(got, want, strict=True)):
        assert g.dtype == np.uint8 and g.shape == w.shape
        assert np.array_equal(g, w), f"colour {k}: {int(np.count_nonzero(g != w))} pixels differ"
    assert all(np.count_nonzero(w) for w in want)  # each colour's bounds take some colours


def test_frames_seen_again_and_new_ones_alike():
    bounds = _bounds_of_default()
    table = ColourTable(bounds)
    rng = np.random.default_rng(11)
    palette = rng.integers(0, 256, (40, 3), dtype=np.uint8)
    for _ in range(30):
        image = palette[rng.integers(0, len(palette), (120, 160))]
        image[rng.integers(0, 120, 50), rng.integers(0, 160, 50)] = rng.integers(0, 256, (50, 3))
        for g, w in zip(table.masks(image), _in_range(image, bounds), strict=True):
            assert np.array_equal(g, w)


def test_a_process_shares_one_table_per_bounds_and_too_many_colours_get_none():
    bounds = _bounds_of_default()
    assert colour_table(bounds) is colour_table([list(b) for b in bounds])
    assert colour_table(bounds * 2) is None
    with pytest.raises(ValueError, match="holds 7 colours"):
        ColourTable(bounds[:1] * (MAX_COLOURS + 1))


def test_a_noisy_camera_stream_is_segmented_without_the_table(monkeypatch):
    """A camera's noise shows thousands of new colours a frame, which the table would learn one
    by one: once the noise gate calls the stream a camera's, its frames go to inRange."""
    core = VisionCore()
    assert core._table is not None
    used: list[int] = []
    bits = core._table.bits
    monkeypatch.setattr(core._table, "bits", lambda image: used.append(1) or bits(image))
    rng = np.random.default_rng(5)
    flat = np.full((120, 160, 3), (160, 165, 168), np.uint8)
    flat[60:, 40:80] = (40, 160, 40)  # a green brick
    core.process(flat.copy(), None, stamp=0)
    assert used, "a rendered frame's masks come from the table"
    for k in range(1, 12):
        if core.camera:  # the gate's estimate is smoothed over frames: a few frames to say so
            used.clear()
        noisy = np.clip(flat + rng.normal(0, 8, flat.shape), 0, 255).astype(np.uint8)
        core.process(noisy, None, stamp=k * 45_000_000)
    assert core.camera and not used
