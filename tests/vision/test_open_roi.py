"""The opening computed around a mask's set pixels equals the opening of the whole frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nad.services.vision.core import _open_in_place


@pytest.mark.parametrize("k", [2, 3, 5])
def test_opening_around_the_set_pixels_equals_the_whole_frame(k):
    rng = np.random.default_rng(k)
    kernel = np.ones((k, k), np.uint8)
    for _ in range(300):
        mask = np.zeros((120, 160), np.uint8)
        for _ in range(rng.integers(0, 4)):  # boxes, some touching the frame's edges
            x, y = rng.integers(-10, 160), rng.integers(-10, 120)
            mask[max(0, y) : y + rng.integers(1, 40), max(0, x) : x + rng.integers(1, 40)] = 255
        mask[rng.random(mask.shape) < rng.random() * 0.03] = 255  # speckle
        whole = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
        _open_in_place(mask, kernel)
        assert np.array_equal(mask, whole)
