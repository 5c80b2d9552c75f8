"""The colour table read once per run of equal pixels: per pixel the byte a gather of every
pixel gives, on rendered frames (long runs), noise (few) and frames that show new colours."""

from __future__ import annotations

import cv2
import numpy as np

from nad.services.vision.colour_table import ColourTable
from nad.services.vision.core import VisionCore, _bounds


def _table() -> ColourTable:
    return ColourTable([_bounds(spec) for spec in VisionCore().config.colors])


def _flat_shaded(rng: np.random.Generator) -> np.ndarray:
    """A floor, a wall and a few boxes of random colours, as a flat renderer draws them."""
    image = np.empty((120, 160, 3), np.uint8)
    image[:] = (160, 165, 168)
    image[:30] = (200, 200, 205)
    for _ in range(4):
        x, y = rng.integers(0, 150), rng.integers(0, 110)
        w, h = rng.integers(1, 40), rng.integers(1, 40)
        image[y : y + h, x : x + w] = rng.integers(0, 256, 3)
    return image


def _gathered(table: ColourTable, image: np.ndarray) -> np.ndarray:
    index = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA).view(np.uint32).reshape(image.shape[:2])
    return table.table.take(index & 0xFFFFFF)


def test_bits_read_per_run_are_those_of_every_pixel():
    table, rng = _table(), np.random.default_rng(21)
    frames = [_flat_shaded(rng) for _ in range(20)]
    frames += [rng.integers(0, 256, (120, 160, 3), dtype=np.uint8) for _ in range(2)]
    frames += [np.full((1, 1, 3), 7, np.uint8), np.full((3, 5, 3), 90, np.uint8)]
    for image in frames:
        bits, present = table.bits(image)  # learns the frame's new colours first
        want = _gathered(table, image)
        assert bits.shape == image.shape[:2] and bits.dtype == np.uint8
        assert np.array_equal(bits, want)
        assert present == int(np.bitwise_or.reduce(want, axis=None))
        assert int(want.min()) >= 0x80  # every colour of the frame is filled in
