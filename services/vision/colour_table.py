"""The colour masks of a frame from a table by BGR colour: what ``cv2.inRange`` on its HSV gives.

Whether a pixel passes a colour's thresholds depends on its BGR value alone (HSV is a function
of it, and ``inRange`` tests each pixel by itself), so one byte per BGR colour (2^24 of them)
holds the answer for up to seven colours, a bit each, and the eighth bit says the byte is filled
in. A colour is converted and tested the first time a frame shows it (``cv2.cvtColor`` and
``cv2.inRange`` on those colours alone, the same functions as on a whole frame); a rendered
arena shows a few hundred. A frame then costs one gather instead of a conversion and one or two
threshold passes per colour: about 80 instead of 220 us on 160 x 120. A camera's noise shows
thousands of new colours in every frame: vision segments those frames with ``inRange``.

The table is zeroed memory that the operating system maps only where a colour was written, a
few megabytes at most, and it is shared by every VisionCore of a process with the same bounds
(threads too: a colour's byte is written with the same value by whoever fills it in).
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

KNOWN = 0x80  # the byte of this colour is filled in
MAX_COLOURS = 7  # bits below KNOWN

Bounds = list[tuple[np.ndarray, np.ndarray]]  # inRange (low, high) HSV pairs of one colour


class ColourTable:
    """Per BGR colour, which of ``bounds`` (one entry per colour, each one or two HSV ranges
    that are or-ed) it passes; :meth:`masks` gives a frame's masks as ``inRange`` would."""

    def __init__(self, bounds: list[Bounds]) -> None:
        if len(bounds) > MAX_COLOURS:
            raise ValueError(f"a colour table holds {MAX_COLOURS} colours, not {len(bounds)}")
        self.bounds = bounds
        self.table = np.zeros(1 << 24, np.uint8)

    def masks(self, image: np.ndarray) -> list[np.ndarray]:
        """One uint8 mask (0 or 255) per colour of an (H, W, 3) uint8 BGR frame."""
        shape = image.shape[:2]
        return [np.zeros(shape, np.uint8) if m is None else m for m in self.masks_in_view(image)]

    def masks_in_view(self, image: np.ndarray) -> list[np.ndarray | None]:
        """:meth:`masks`, with None for a colour not in view (no zero mask made for it)."""
        bits, present = self.bits(image)
        return [mask_of(bits, k) if present & (1 << k) else None for k in range(len(self.bounds))]

    def bits(self, image: np.ndarray) -> tuple[np.ndarray, int]:
        """Per pixel of an (H, W, 3) uint8 BGR frame its colour's byte (bit k set: it passes
        colour k), and the or of them all: the colours in view (:func:`mask_of` gives one's
        mask; a colour whose bit is not in view has none)."""
        rows, cols = image.shape[:2]
        # B, G, R and an alpha byte (cvtColor's SIMD packing is the cheapest way to 4 bytes a
        # pixel), its alpha masked off: b + g << 8 + r << 16
        index = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA).view(np.uint32).reshape(rows, cols)
        index &= 0xFFFFFF
        bits = self.table.take(index)
        if int(np.minimum.reduce(bits, axis=None)) < KNOWN:  # colours not seen yet
            self._learn(np.unique(index[bits < KNOWN]))
            bits = self.table.take(index)
        return bits, int(np.bitwise_or.reduce(bits, axis=None))

    def _learn(self, colours: np.ndarray) -> None:
        """Fill in the bytes of ``colours`` (packed BGR): convert and threshold them."""
        pixels = np.empty((1, colours.size, 3), np.uint8)
        for channel in range(3):
            pixels[0, :, channel] = (colours >> (8 * channel)) & 0xFF
        hsv = cv2.cvtColor(pixels, cv2.COLOR_BGR2HSV)
        bits = np.full(colours.size, KNOWN, np.uint8)
        for k, ranges in enumerate(self.bounds):
            mask = np.asarray(cv2.inRange(hsv, ranges[0][0], ranges[0][1]), np.uint8)
            for low, high in ranges[1:]:
                mask = np.asarray(cv2.bitwise_or(mask, cv2.inRange(hsv, low, high)), np.uint8)
            np.bitwise_or(bits, np.bitwise_and(mask.ravel(), np.uint8(1 << k)), out=bits)
        self.table[colours] = bits


_BITS = [np.uint8(1 << k) for k in range(8)]  # uint8 scalars: numpy ands them as they are


def mask_of(bits: np.ndarray, k: int) -> np.ndarray:
    """255 where colour ``k``'s bit of :meth:`ColourTable.bits` is set, else 0: its bit masked
    out, then thresholded above 0 (two vectorised passes; a cv2.LUT from the bits is a scalar
    loop, 5x the instructions). The and by numpy and a threshold, not cv2's and and compare
    with a scalar: those make the scalar an array first, which takes longer than the pass."""
    return cv2.threshold(np.bitwise_and(bits, _BITS[k]), 0, 255, cv2.THRESH_BINARY)[1]


@functools.lru_cache(maxsize=4)
def _shared(key: tuple) -> ColourTable:
    bounds = [
        [(np.array(lo, np.uint8), np.array(hi, np.uint8)) for lo, hi in ranges] for ranges in key
    ]
    return ColourTable(bounds)


def colour_table(bounds: list[Bounds]) -> ColourTable | None:
    """The process's table for these bounds (None for more colours than a table holds)."""
    if len(bounds) > MAX_COLOURS:
        return None
    key = tuple(
        tuple((tuple(lo.tolist()), tuple(hi.tolist())) for lo, hi in ranges) for ranges in bounds
    )
    return _shared(key)
