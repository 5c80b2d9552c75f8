"""The noise gate's measure equals its definition: usable pairs by cv2.inRange on the green
channel, their differences' median by np.median (the gate takes a subtract and compare, and a
histogram)."""

from __future__ import annotations

import cv2
import numpy as np

from nad.services.vision.constancy import (
    CLIPPED,
    DARK,
    MAD_TO_SIGMA,
    MIN_USABLE_PAIRS,
    NoiseGate,
)


def _defined(image: np.ndarray) -> tuple[float, float] | None:
    g = image[..., 1]
    ok = cv2.inRange(np.ascontiguousarray(g), DARK + 1, CLIPPED - 1) > 0
    usable = ok[:, :-1] & ok[:, 1:]
    n = int(usable.sum())
    if n < MIN_USABLE_PAIRS:
        return None
    diff = np.abs(g[:, :-1].astype(int) - g[:, 1:].astype(int))[usable]
    unequal = int(np.count_nonzero(diff))
    if n - unequal > n // 2:
        return 0.0, 1.0 - unequal / n
    return float(np.median(diff)) * MAD_TO_SIGMA, 1.0 - unequal / n


def test_measure_is_its_definition_on_flat_noisy_and_clipped_frames() -> None:
    rng = np.random.default_rng(760)
    kinds = {"none": 0, "flat": 0, "noisy": 0}
    for trial in range(300):
        rows, cols = int(rng.integers(8, 130)), int(rng.integers(8, 170))
        image = np.full((rows, cols, 3), rng.integers(0, 256, 3), np.uint8)
        if trial % 3:  # sensor noise of some sigma
            noise = rng.normal(0.0, rng.uniform(0.5, 12.0), image.shape)
            image = np.clip(image + noise, 0, 255).astype(np.uint8)
        if trial % 5 == 0:  # clipped and black pixels: every value near both ends
            spots = rng.random((rows, cols)) < 0.3
            image[spots] = rng.choice([0, 4, 5, 6, 7, 248, 249, 250, 251, 255], (spots.sum(), 3))
        want = _defined(image)
        assert NoiseGate._measure(image) == want
        kinds["none" if want is None else "flat" if want[0] == 0 else "noisy"] += 1
    assert min(kinds.values()) > 10  # every branch compared


def test_every_green_value_usable_as_in_range() -> None:
    values = np.arange(256, dtype=np.uint8)
    image = np.zeros((2, 256 * 2, 3), np.uint8)
    image[:, 0::2, 1] = values  # each value beside itself: a pair usable iff the value is
    image[:, 1::2, 1] = values
    gate = NoiseGate._measure(image)
    usable = int(((values > DARK) & (values < CLIPPED)).sum()) * 2
    assert usable >= MIN_USABLE_PAIRS and gate is not None
    assert _defined(image) == gate
