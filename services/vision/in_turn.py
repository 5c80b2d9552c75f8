"""Calibration by showing: the user shows the plain floor, then each brick and patch in turn,
and the colour's pixels are found here, turned into marks (marks.py) for the fitter
(calibrate.fit, which refuses two colours it cannot separate).

Pure and deterministic: frames (BGR arrays) in, marks out.

1. The floor frame(s) give the floor's colour: the median and spread of its chroma (the a, b
   channels of CIE Lab, after a small blur against sensor noise). Brightness is left out on
   purpose: vignetting, a stain, a shadow or a white wall change it, while every colour the
   vision tells apart differs from the grey floor in chroma (a dark blue brick included).
2. In a frame showing a colour, the pixels whose chroma differs from the floor's (beyond the
   floor's own spread, and where the floor frame is from the same view, from the floor pixel
   at the same place too) form regions; the largest one is what is shown. Its pixels on their
   main hue (something of another colour touching it is left out) again give the largest
   region, cut where its chroma difference falls to half (the middle of a blurred edge) and
   eroded to stay inside. A hand is close to red's and yellow's hue: the brick is best shown
   on the floor, or held by an edge.
3. That region, and the floor frame's floor (chroma and brightness as the floor's), are
   covered by a few rectangles inside them (the largest inscribed ones): the marks.

Each shown frame holds one colour: a frame in which nothing differs from the floor enough
raises :class:`ShowError` naming the colour.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from nad.bus_schemas.perception import Kind
from nad.services.vision.calibrate import HUE_MODE, CalibrationError
from nad.services.vision.marks import FLOOR, Mark

Frame = tuple[int | str, np.ndarray]  # (a marks frame reference: position or path, BGR image)

BLUR = 7  # px, Gaussian kernel against per-pixel noise before comparing
MIN_CHROMA = 6.0  # Lab a/b units (of 255): a smaller difference from the floor is floor
CHROMA_SPREAD = 1.5  # ... or this many times the floor's own spread (its 99th percentile)
RAYLEIGH_P99 = 2.58  # p99 / median of a 2-D Gaussian's distance (Rayleigh): the floor's
#                          spread from its median distance, robust to half of it being other
FLOOR_LIGHT = 3.5  # floor marks: brightness within this many robust sigmas of the median
MIN_SHARE = 0.004  # the shown region covers at least this share of the frame
EDGE_CONTRAST = 0.5  # a region's edge: where its chroma difference falls to this share
ERODE = 2  # px the region is eroded by (a mark stays inside it)
MAX_RECTS = 6  # rectangles a region is covered with
MIN_RECT_SHARE = 0.1  # a further rectangle has at least this share of the first's area
RECT_GRID = 160  # the rectangle search runs on a mask at most this many cells wide


class ShowError(CalibrationError):
    """A shown frame in which the colour cannot be found (named in ``colors``)."""


@dataclass(frozen=True)
class FloorModel:
    """The floor's chroma (a, b median), how far its own pixels stray from it (99th
    percentile, estimated from the median), its brightness (median, robust sigma) and the blurred Lab frame it came from
    (the background of a shown frame of the same view)."""

    chroma: tuple[float, float]
    spread: float
    light: tuple[float, float]
    background: np.ndarray

    @property
    def threshold(self) -> float:
        return max(MIN_CHROMA, CHROMA_SPREAD * self.spread)


@dataclass
class Shown:
    """What was found: the marks (in frame order: floor first), each colour's pixels in its
    region(s), and notes for the user."""

    marks: list[Mark] = field(default_factory=list)
    pixels: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def by_frame(self, refs: Sequence[int | str]) -> dict[int, list[Mark]]:
        """The marks per position among ``refs`` (the frame references in fit order)."""
        where = {ref: i for i, ref in enumerate(refs)}
        out: dict[int, list[Mark]] = {}
        for m in self.marks:
            out.setdefault(where[m.frame], []).append(m)
        return out


def _lab(image: np.ndarray) -> np.ndarray:
    blurred = cv2.GaussianBlur(image, (BLUR, BLUR), 0)
    return cv2.cvtColor(blurred, cv2.COLOR_BGR2LAB).astype(np.float32)


def _chroma_distance(lab: np.ndarray, ref: tuple[float, float] | np.ndarray) -> np.ndarray:
    if isinstance(ref, tuple):
        return np.hypot(lab[..., 1] - ref[0], lab[..., 2] - ref[1])
    return np.hypot(lab[..., 1] - ref[..., 1], lab[..., 2] - ref[..., 2])


def floor_model(image: np.ndarray) -> FloorModel:
    """The floor of a frame showing plain floor (a wall or anything else at its edge is an
    outlier the medians ignore)."""
    lab = _lab(image)
    chroma = (float(np.median(lab[..., 1])), float(np.median(lab[..., 2])))
    spread = RAYLEIGH_P99 * float(np.median(_chroma_distance(lab, chroma)))
    light = lab[..., 0]
    med = float(np.median(light))
    sigma = max(1.0, 1.4826 * float(np.median(np.abs(light - med))))
    return FloorModel(chroma, spread, (med, sigma), lab)


def floor_region(model: FloorModel) -> np.ndarray:
    """The floor frame's plain floor: chroma and brightness as the floor's, the largest
    region, eroded."""
    lab = model.background
    med, sigma = model.light
    mask = (_chroma_distance(lab, model.chroma) < model.threshold) & (
        np.abs(lab[..., 0] - med) < FLOOR_LIGHT * sigma
    )
    return _erode(_largest(mask))


def shown_region(model: FloorModel, image: np.ndarray) -> np.ndarray:
    """The region of ``image`` that differs from the floor in chroma: the largest one, on its
    main hue, cut at half its contrast with the floor, eroded (all False when there is none)."""
    lab = _lab(image)
    distance = _chroma_distance(lab, model.chroma)
    differs = distance >= model.threshold
    if model.background.shape == lab.shape:  # the same view: unchanged pixels are scenery
        differs &= _chroma_distance(lab, model.background) >= model.threshold
    region = _largest(differs)
    if not region.any():
        return region
    hue = cv2.cvtColor(cv2.GaussianBlur(image, (BLUR, BLUR), 0), cv2.COLOR_BGR2HSV)[..., 0]
    counts = np.bincount(hue[region].astype(int), minlength=180).astype(float)
    window = np.ones(2 * HUE_MODE + 1)
    smooth = np.convolve(
        np.concatenate([counts[-HUE_MODE:], counts, counts[:HUE_MODE]]), window, mode="valid"
    )
    mode = int(np.argmax(smooth))
    off = (hue.astype(int) - mode + 90) % 180 - 90
    region = _largest(region & (np.abs(off) <= HUE_MODE))
    if not region.any():
        return region
    # a blurred edge crosses half the contrast where the true edge is (blur is symmetric)
    half = EDGE_CONTRAST * float(np.median(distance[region]))
    return _erode(_largest(region & (distance >= half)))


def _largest(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected region of ``mask`` (the lowest label among equals)."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros(mask.shape, bool)
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return labels == best


def _erode(mask: np.ndarray) -> np.ndarray:
    if not mask.any():
        return mask
    kernel = np.ones((2 * ERODE + 1, 2 * ERODE + 1), np.uint8)
    return (
        cv2.erode(mask.astype(np.uint8), kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    )


def _largest_rect(mask: np.ndarray) -> tuple[int, int, int, int, int]:
    """The largest all-True axis-aligned rectangle (x, y, w, h, area): per row, the largest
    rectangle under the histogram of True runs ending there (a stack of rising heights)."""
    h, w = mask.shape
    heights = np.zeros(w, int)
    best = (0, 0, 0, 0, 0)
    for y in range(h):
        heights = np.where(mask[y], heights + 1, 0)
        if not heights.any():
            continue
        row = heights.tolist() + [0]
        stack: list[tuple[int, int]] = []  # (start column, height), heights rising
        for x, cur in enumerate(row):
            start = x
            while stack and stack[-1][1] >= cur:
                s, hh = stack.pop()
                if hh * (x - s) > best[4]:
                    best = (s, y - hh + 1, x - s, hh, hh * (x - s))
                start = s
            stack.append((start, cur))
    return best


def region_rects(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """A few rectangles inside ``mask`` (x, y, w, h in px), largest first: each the largest
    inscribed one of what the earlier ones left, searched on a grid of cells wholly inside."""
    h, w = mask.shape
    cell = max(1, math.ceil(max(h, w) / RECT_GRID))
    hh, ww = h // cell, w // cell
    grid: np.ndarray = np.asarray(
        mask[: hh * cell, : ww * cell].reshape(hh, cell, ww, cell).all(axis=(1, 3))
    )
    out: list[tuple[int, int, int, int]] = []
    first = 0
    while len(out) < MAX_RECTS:
        x, y, rw, rh, area = _largest_rect(grid)
        if area == 0 or area < MIN_RECT_SHARE * first or area * cell * cell < 4:
            break
        first = first or area
        grid[y : y + rh, x : x + rw] = False
        out.append((x * cell, y * cell, rw * cell, rh * cell))
    return out


def floor_marks(ref: int | str, image: np.ndarray) -> tuple[list[Mark], int]:
    """The floor marks of a frame showing plain floor, and the floor pixels found."""
    region = floor_region(floor_model(image))
    rects = region_rects(region)
    if not rects:
        raise ShowError(
            f"no plain floor found in the floor frame {ref}: show the floor alone, evenly lit",
            (FLOOR,),
        )
    return [Mark(ref, FLOOR, r) for r in rects], int(region.sum())


def color_marks(
    model: FloorModel, color: str, ref: int | str, image: np.ndarray, kind: Kind | None = None
) -> tuple[list[Mark], int]:
    """The marks of a frame showing ``color`` against the floor ``model``, and its pixels."""
    if color == FLOOR:
        raise ShowError(f"frame {ref}: the floor goes in the floor frames", (FLOOR,))
    region = shown_region(model, image)
    need = MIN_SHARE * image.shape[0] * image.shape[1]
    rects = region_rects(region) if region.sum() >= need else []
    if not rects:
        raise ShowError(
            f"colour {color!r}: nothing in frame {ref} differs from the floor "
            f"enough ({int(region.sum())} px, need {int(need)}): show it closer, "
            "filling a good part of the view, in the same light",
            (color,),
        )
    return [Mark(ref, color, r, kind) for r in rects], int(region.sum())


def marks_in_turn(
    floor: Sequence[Frame], shown: Sequence[tuple[str, Frame]], kinds: dict[str, Kind] | None = None
) -> Shown:
    """The marks of frames showing plain floor (``floor``, at least one) and frames each
    showing one colour (``(colour, frame)``, in any order). The first floor frame is the
    floor's model; ``kinds`` gives the kind of a colour the base configuration lacks."""
    if not floor:
        raise ShowError("show the plain floor first: the colours are found against it")
    kinds = kinds or {}
    out = Shown()
    model = floor_model(floor[0][1])
    found = [(FLOOR, floor_marks(ref, image)) for ref, image in floor]
    found += [
        (color, color_marks(model, color, ref, image, kinds.get(color)))
        for color, (ref, image) in shown
    ]
    for color, (marks, n) in found:
        out.marks += marks
        out.pixels[color] = out.pixels.get(color, 0) + n
    return out
