"""FloorBalance's 4 x 4 block means: the bytes cv2.resize's INTER_AREA gives, on any frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nad.services.vision.constancy import block_means


def _frames() -> list[np.ndarray]:
    rng = np.random.default_rng(11)
    noise = [rng.integers(0, 256, (120, 160, 3), dtype=np.uint8) for _ in range(8)]
    # sums of 16 that end in 8 (ties, rounded to even) and the largest ones
    ties = [(rng.integers(0, 3, (120, 160, 3)) * 8 + 100).astype(np.uint8) for _ in range(4)]
    extremes = [(rng.integers(0, 2, (60, 80, 3)) * 255).astype(np.uint8) for _ in range(4)]
    odd = [rng.integers(0, 256, shape, dtype=np.uint8) for shape in ((121, 160, 3), (6, 7, 3))]
    return noise + ties + extremes + odd + [np.full((4, 4, 3), 255, np.uint8)]


@pytest.mark.parametrize("with_bgra", [False, True])
def test_block_means_are_the_area_resize(with_bgra):
    for image in _frames():
        rows, cols = image.shape[:2]
        want = cv2.resize(
            image, (max(1, cols // 4), max(1, rows // 4)), interpolation=cv2.INTER_AREA
        )
        bgra = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA) if with_bgra else None
        got = block_means(image, bgra)
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got, want), image.shape
