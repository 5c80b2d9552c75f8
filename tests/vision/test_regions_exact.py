"""A colour's regions (a single one found without the stats) are what
``connectedComponentsWithStats`` on its mask's bounding box gives: areas, boxes, centroids
(the same floats: the box's centroid plus its corner) and, for a brick colour, the pixels per
image column."""

from __future__ import annotations

import cv2
import numpy as np

from nad.services.vision import VisionCore
from nad.services.vision.core import _bounding_box


def _masks(seed: int, count: int = 200):
    """Masks of 0-3 boxes and some speckle, often a single region, some touching the edges."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        mask = np.zeros((120, 160), np.uint8)
        for _ in range(rng.integers(0, 4)):
            x, y = rng.integers(-10, 160), rng.integers(-10, 120)
            mask[max(0, y) : y + rng.integers(1, 40), max(0, x) : x + rng.integers(1, 40)] = 255
        if rng.random() < 0.3:
            mask[rng.random(mask.shape) < 0.002] = 255
        yield mask


def _reference(mask: np.ndarray, min_area: int) -> list[tuple]:
    """Every region of at least ``min_area`` pixels, largest first (ties in label order)."""
    x0, y0, w, h = cv2.boundingRect(mask)
    if w == 0:
        return []
    _, labels, stats, centroids = cv2.connectedComponentsWithStats(
        mask[y0 : y0 + h, x0 : x0 + w], connectivity=8
    )
    areas = stats[1:, cv2.CC_STAT_AREA]
    out = []
    for k in np.argsort(-areas, kind="stable"):
        if areas[k] >= min_area:
            per_column = np.zeros(mask.shape[1])
            per_column[x0 : x0 + w] = np.count_nonzero(labels == k + 1, axis=0)
            left, top, width, height = (int(v) for v in stats[k + 1, :4])
            cu, cv = (float(v) for v in centroids[k + 1])
            box = (left + x0, top + y0, width, height)
            out.append((int(areas[k]), box, (cu + x0, cv + y0), per_column))
    return out


def test_brick_regions_and_their_columns_are_the_whole_mask_labelling():
    core = VisionCore()
    spec = next(s for s in core.config.colors if s.kind == "object")
    singles = 0
    for mask in _masks(1):
        got = core._components(mask, _bounding_box(mask), spec, 12)
        want = _reference(mask, 12)
        assert len(got) == len(want)
        for (region, counts), (area, box, centroid, per_column) in zip(got, want, strict=True):
            assert (region.area_px, region.bbox, region.centroid) == (area, box, centroid)
            assert counts.dtype == np.float64 and np.array_equal(counts, per_column)
        singles += len(want) == 1 and cv2.connectedComponents(mask)[0] == 2
    assert singles > 20  # the single-region path was taken, not only the labelled one


def test_the_largest_ground_region_is_the_whole_mask_labellings():
    core = VisionCore()
    spec = next(s for s in core.config.colors if s.kind == "ground")
    for mask in _masks(2):
        got = core._largest(mask, _bounding_box(mask), spec, None, 12, None)
        want = _reference(mask, 0)
        if not want or want[0][0] < 12:
            assert got is None
            continue
        assert got is not None
        assert (got.area_px, got.bbox, got.centroid) == want[0][:3]
