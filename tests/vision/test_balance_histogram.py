"""The floor balance's histogram, read from its bin tables two bytes at a time, equals the
log-chromaticity binning of each lit pixel computed from its channels directly."""

from __future__ import annotations

import numpy as np

from nad.services.vision.constancy import BIN, ConstancyConfig, FloorBalance, log_chroma


def _direct(balance: FloorBalance, sample: np.ndarray) -> np.ndarray | None:
    """What the histogram means, pixel by pixel from the channels (the definition)."""
    c, bins = balance.config, balance.bins
    width = 2 * c.max_cast / bins
    pixels = sample.reshape(-1, 3)
    r, b = log_chroma(pixels)
    dr, db = r - np.float32(balance.reference[0]), b - np.float32(balance.reference[1])
    lit = np.all((pixels > 20) & (pixels < 250), axis=1)
    near = lit & (np.abs(dr) < c.max_cast) & (np.abs(db) < c.max_cast)
    if near.sum() < c.min_floor_fraction * len(pixels):
        return None
    rows = np.minimum(((dr[near] + c.max_cast) / width).astype(np.intp), bins - 1)
    cols = np.minimum(((db[near] + c.max_cast) / width).astype(np.intp), bins - 1)
    hist = np.zeros((bins, bins))
    np.add.at(hist, (rows, cols), 1)
    return (hist / len(pixels)).astype(np.float32)


def test_histogram_is_the_binning_of_every_lit_pixel():
    balance = FloorBalance(ConstancyConfig())
    assert balance.bins == int(np.ceil(2 * balance.config.max_cast / BIN))
    rng = np.random.default_rng(7)
    seen = 0
    for k in range(200):
        centre = np.array(balance.config.floor_bgr) + rng.integers(-25, 25, 3)
        sample = np.clip(centre + rng.integers(-20, 20, (30, 40, 3)), 0, 255).astype(np.uint8)
        if k % 4 == 0:  # clipped and dark pixels too
            sample[rng.random((30, 40)) < 0.3] = rng.choice([0, 10, 252, 255], 3)
        got, want = balance._histogram(sample), _direct(balance, sample)
        assert (got is None) == (want is None)
        if got is not None:
            seen += 1
            assert np.array_equal(got, want)
    assert seen > 100
