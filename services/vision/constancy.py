"""Colour constancy against the known floor, and noise-adaptive smoothing: the frame a real camera
gives, brought back to the colours the thresholds were fitted in before segmentation.

White balance: floor, walls and obstacles are grey, so the largest cluster of pixels in
log-chromaticity (log R/G, log B/G) near the reference floor's is the scenery under the camera's
cast. Its median, smoothed over frames, gives per-channel gains that move it back to the
reference floor's chromaticity (their geometric mean is 1: brightness is left alone, which the
thresholds' saturation bounds do not depend on). A cast inside ``dead_zone`` is left alone, so the
simulator's ideal frames pass through unchanged (their scenery is exactly the reference).

Noise: the median absolute difference of horizontally adjacent pixels of the green channel is
0 on flat-shaded frames and ``0.954 * sigma`` for sensor noise of ``sigma`` (edges are too few
to move the median); above ``min_sigma`` (smoothed over frames) the frame is median-filtered
before segmentation, which removes the salt of noisy pixels that the opening would not. Frames
with few exactly equal neighbours (``max_flat``) or noise come from a real camera: only those
get the cell-by-cell balance and the rim suppression of core.py, so the simulator's ideal
frames are segmented exactly as before.

Pure state machine: the same frames in the same order give the same gains.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

BIN = 0.02  # log-chromaticity histogram bin
MAD_TO_SIGMA = 1 / (0.6745 * math.sqrt(2))  # median |x1 - x2| of two N(0, s) samples -> s


@dataclass(frozen=True)
class ConstancyConfig:
    """White balance against the reference floor colour: the largest cast corrected, its
    smoothing over frames, the dead zone left alone, and the cell-by-cell (``local``) balance."""

    enabled: bool = True
    floor_bgr: tuple[int, int, int] = (160, 165, 168)
    max_cast: float = 0.35
    smoothing: float = 0.2
    dead_zone: float = 0.03
    min_floor_fraction: float = 0.1
    prior: float = 0.2
    hold: float = 0.1
    local: bool = True
    local_cells: tuple[int, int] = (4, 3)
    local_reach: float = 0.22


@dataclass(frozen=True)
class DenoiseConfig:
    """Noise-adaptive smoothing: the noise level above which frames are median-filtered, the
    kernel, and the rim and small-ground suppression used on real-camera frames."""

    enabled: bool = True
    min_sigma: float = 2.0
    kernel: int = 5
    smoothing: float = 0.2
    rim_px: int = 2
    min_ground_area_px: int = 30
    max_flat: float = 0.5
    # camera frames: least floor area of a ground region, m^2 (0 turns it off). Under a tinted
    # light a speck of floor reads as a light ground colour; such specks cover a few tens of
    # mm^2, near or far, while a patch's corner just in view at the image bottom (where the
    # whole view's floor is ~20 cm^2) covers several cm^2.
    min_ground_floor_m2: float = 0.0002


_LOG = np.log(np.arange(256, dtype=np.float32) + 1.0)
_sum = np.add.reduce  # what ndarray.sum(axis) computes


def log_chroma(bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(log R/G, log B/G) of BGR pixels (any shape ..., 3), +1 against log(0)."""
    f = np.log(bgr.astype(np.float32) + 1.0)
    return f[..., 2] - f[..., 1], f[..., 0] - f[..., 1]


class FloorBalance:
    """Per-channel gains that make the scenery's cast the reference floor's; see the module."""

    def __init__(self, config: ConstancyConfig) -> None:
        self.config = config
        ref = np.array(config.floor_bgr, np.float32).reshape(1, 3)
        r, b = log_chroma(ref)
        self.reference = (float(r[0]), float(b[0]))
        self.bins = max(3, int(math.ceil(2 * config.max_cast / BIN)))
        centres = -config.max_cast + (np.arange(self.bins) + 0.5) * (
            2 * config.max_cast / self.bins
        )
        d2 = centres[:, None] ** 2 + centres[None, :] ** 2
        # ties go to the smaller cast: a patch filling the view is 0.2-0.5 from the floor
        self._prior = np.exp(-d2 / (2 * config.prior**2)).astype(np.float32)
        # Hysteresis: near the last frame's floor bin the prior is at least a Gaussian of width
        # ``hold`` around it (one row per bin: the 2-D one is the outer product of two rows).
        # A light patch, which a strong cast can shift closer to the reference than the floor
        # itself, then takes the floor's place only when it far outweighs the floor in view.
        # Narrower than ``prior``, it changes nothing while the floor is the reference itself.
        off = centres[:, None] - centres[None, :]
        self._hold_rows = (
            np.exp(-(off**2) / (2 * config.hold**2)).astype(np.float32) if config.hold > 0 else None
        )
        self._held: tuple[tuple[int, int], np.ndarray] | None = None  # floor bin, its prior
        self._centres = centres
        self.memory = np.zeros((self.bins, self.bins), np.float32)
        self.estimate: tuple[float, float] | None = None  # scenery chromaticity
        self.gains: np.ndarray | None = None  # BGR gains in use; None = identity
        self.small: np.ndarray | None = None  # the last frame, 4 x 4 block means
        self._hist: np.ndarray | None = None  # the last frame's histogram
        self._floor_bin: tuple[int, int] | None = None  # the last frame's floor, in the histogram
        self._bin_of = _bin_tables(self.reference, config.max_cast, self.bins)

    def update(self, image: np.ndarray, again: bool = False) -> np.ndarray | None:
        """Take one frame into the estimate; the gains to apply to it (None: leave it as is).
        ``again``: the frame equals the one before (its histogram is that one's)."""
        c = self.config
        if again and self.small is not None:
            hist = self._hist
        else:
            # 4 x 4 block means: noise a quarter as strong, and 16 times fewer pixels to sort
            self.small = cv2.resize(
                image,
                (max(1, image.shape[1] // 4), max(1, image.shape[0] // 4)),
                interpolation=cv2.INTER_AREA,
            )
            hist = self._hist = self._histogram(self.small)
        if hist is None:
            return self.gains
        # the floor is the largest grey area over time, not in every frame: a decaying memory
        self.memory *= 1.0 - c.smoothing
        self.memory += hist
        score = (
            cv2.boxFilter(self.memory, -1, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
            * self._held_prior()
        )
        # the reductions by their ufuncs (what ndarray.argmax and .sum call, without the
        # Python wrapper each method goes through: a dozen of them a frame)
        i, j = divmod(int(score.argmax()), self.bins)
        self._floor_bin = (i, j)
        i0, i1, j0, j1 = max(0, i - 1), min(self.bins, i + 2), max(0, j - 1), min(self.bins, j + 2)
        w = self.memory[i0:i1, j0:j1]
        total = float(_sum(w, None))
        if total <= 0:
            return self.gains
        dr = float(_sum(_sum(w, 1) * self._centres[i0:i1], None) / total)
        db = float(_sum(_sum(w, 0) * self._centres[j0:j1], None) / total)
        self.estimate = (self.reference[0] + dr, self.reference[1] + db)
        if max(abs(dr), abs(db)) < c.dead_zone:
            self.gains = None
        else:
            lr, lb = -dr, -db  # log gains of R and B relative to G
            # the smallest gain 1: a channel clipped at 255 stays clipped instead of dropping
            # below an unclipped one (which would turn an over-exposed yellow green)
            low = min(lr, lb, 0.0)
            self.gains = np.exp(np.array([lb - low, -low, lr - low], np.float32))
        return self.gains

    def _held_prior(self) -> np.ndarray:
        """The prior of this frame's bins: ``prior`` toward no cast, raised near the last
        frame's floor bin (``hold``; made again only when that bin moves)."""
        if self._hold_rows is None or self._floor_bin is None:
            return self._prior
        if self._held is None or self._held[0] != self._floor_bin:
            i, j = self._floor_bin
            near = np.outer(self._hold_rows[i], self._hold_rows[j])
            self._held = (self._floor_bin, np.maximum(self._prior, near))
        return self._held[1]

    def local_gains(self, shape: tuple[int, int]) -> np.ndarray | None:
        """Per-pixel (H, W, 3) gains for light that is not the same everywhere (a tinted lamp
        on one side): in each of ``local_cells`` cells of the last frame, the mean
        log-chromaticity of the pixels within ``local_reach`` of the floor's estimate (the
        floor there; patches lie further off), smoothed across cells and interpolated; the
        global gains times the correction that makes each cell's floor the reference. None
        without an estimate."""
        c = self.config
        if self.estimate is None or self.small is None:
            return None
        cols, rows = c.local_cells
        h, w = self.small.shape[:2]
        ch, cw = max(1, h // rows), max(1, w // cols)
        small = self.small[: ch * rows, : cw * cols]  # whole cells only
        b, g, r = (small[..., k] for k in range(3))
        lg = _LOG[g]
        dr = _LOG[r] - lg - self.estimate[0]
        db = _LOG[b] - lg - self.estimate[1]
        hi = np.maximum(np.maximum(b, g), r)
        lo = np.minimum(np.minimum(b, g), r)
        floor = ((dr * dr + db * db <= c.local_reach**2) & (hi < 250) & (lo > 20)).astype(
            np.float32
        )

        def per_cell(x: np.ndarray) -> np.ndarray:
            return x.reshape(rows, ch, cols, cw).sum(axis=(1, 3))

        n = per_cell(floor)
        weight = (n >= 0.25 * ch * cw).astype(np.float32)
        if not weight.any():
            return None
        safe = np.maximum(n, 1.0)
        # the mean cast of a cell's floor pixels (all within local_reach of the estimate)
        cell_r, cell_b = per_cell(dr * floor) / safe, per_cell(db * floor) / safe
        # cells without floor take their neighbours' (weighted 3 x 3 means; none: no correction)
        den = cv2.blur(weight, (3, 3), borderType=cv2.BORDER_REPLICATE)
        base = np.log(self.gains) if self.gains is not None else np.zeros(3, np.float32)
        log_gains = np.empty((rows, cols, 3), np.float32)
        for k, cell in ((0, cell_b), (2, cell_r)):
            num = cv2.blur(
                (cell * weight).astype(np.float32), (3, 3), borderType=cv2.BORDER_REPLICATE
            )
            log_gains[..., k] = base[k] - np.where(den > 0, num / np.maximum(den, 1e-6), 0.0)
        log_gains[..., 1] = base[1]
        log_gains -= np.minimum(log_gains.min(axis=2, keepdims=True), 0.0)  # smallest gain >= 1
        return cv2.resize(np.exp(log_gains), (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)

    def _histogram(self, sample: np.ndarray) -> np.ndarray | None:
        """Share of the frame's lit pixels per log-chromaticity bin around the reference."""
        c = self.config
        # a pixel's B, G, R bytes read two at a time, as little-endian 16-bit words: at its
        # first byte b + 256 g, at its second g + 256 r (the tables' indices, no channel split)
        data = np.ascontiguousarray(sample).reshape(-1)
        n = data.size // 3
        blue_green = np.ndarray((n,), "<u2", data, 0, (3,))
        green_red = np.ndarray((n,), "<u2", data, 1, (3,))
        # the bin of each lit pixel near the reference; any other pixel's key is >= bins**2
        to_row, to_column = self._bin_of
        key = to_row.take(green_red)  # take: numpy's 1-D gather, without fancy indexing's set-up
        key += to_column.take(blue_green)
        np.minimum(key, self.bins**2, out=key)
        hist = np.bincount(key, minlength=self.bins**2 + 1)
        if self.bins**2 and n - int(hist[-1]) < c.min_floor_fraction * n:
            return None
        # the shares in float32 at once: counts and n are exact in float32, and a quotient
        # rounded to float64 then to float32 is the float32 quotient (53 >= 2 * 24 + 2 bits)
        return np.divide(hist[:-1].reshape(self.bins, self.bins), n, dtype=np.float32)


@functools.lru_cache(maxsize=8)
def _bin_tables(
    reference: tuple[float, float], max_cast: float, bins: int
) -> tuple[np.ndarray, np.ndarray]:
    """The histogram's tables, (green + 256 * red) -> bins * row and (blue + 256 * green)
    -> column, of a lit pixel (every channel above 20, below 250) within ``max_cast`` of
    the reference; else a value that makes the pair's sum at least ``bins**2``. The same
    arithmetic per pixel as computing it from the frame, done once per process for every
    pair (read-only: shared by every FloorBalance of the same reference)."""
    width = 2 * max_cast / bins
    green, other = np.arange(256)[:, None], np.arange(256)[None, :]
    lit = (green > 20) & (green < 250) & (other > 20) & (other < 250)
    out = []
    for k, scale in ((0, bins), (1, 1)):
        d = _LOG[other] - _LOG[green] - reference[k]
        index = np.minimum(((d + max_cast) / width).astype(np.intp), bins - 1)
        near = lit & (np.abs(d) < max_cast)
        # int16 (bins**2 + bins**2 fits): 128 KiB a table, which stays in the CPU's cache;
        # rows by green, columns by the other channel: red's table is read the other way
        table = np.where(near, index * scale, bins**2).astype(np.int16)
        table = np.ascontiguousarray(table.T if k == 0 else table).ravel()
        table.flags.writeable = False
        out.append(table)
    return out[0], out[1]


CLIPPED = 250  # a channel this bright has (probably) been clipped by the camera
DARK = 5  # ... and this dark, clipped at black
_ABOVE_DARK = np.uint8(DARK + 1)
MIN_USABLE_PAIRS = 200  # unclipped neighbour pairs a frame needs to say how noisy it is


class NoiseGate:
    """What kind of frames come in, smoothed over frames: their sensor noise ``sigma`` (median
    filter above ``min_sigma``) and the share of horizontally adjacent pixels that are exactly
    equal, ``flat`` (flat-shaded renders: most; a real camera, even after JPEG has smoothed its
    noise away: few)."""

    def __init__(self, config: DenoiseConfig) -> None:
        self.config = config
        self.sigma: float | None = None
        self.flat: float | None = None
        self._measured: tuple[float, float] | None = None  # the last frame's (sigma, flat)
        self._measured_any = False  # a frame has been measured (its result may be None)

    def update(self, image: np.ndarray, again: bool = False) -> None:
        """Take a frame in. Pairs with a clipped pixel (at or beyond ``CLIPPED``, or black) are
        left out: an over-exposed camera frame is flat where it clipped, which would make it
        look like a noise-free render; a frame with too few unclipped pairs changes nothing.
        ``again``: the frame equals the one before (it measures the same)."""
        if not (again and self._measured_any):
            self._measured, self._measured_any = self._measure(image), True
        if self._measured is None:
            return
        sigma, flat = self._measured
        a = self.config.smoothing
        self.sigma = sigma if self.sigma is None else self.sigma + a * (sigma - self.sigma)
        self.flat = flat if self.flat is None else self.flat + a * (flat - self.flat)

    @staticmethod
    def _measure(image: np.ndarray) -> tuple[float, float] | None:
        """The frame's own noise level and share of equal neighbours (None: too few pairs)."""
        # every row: an over-exposed frame has few unclipped pairs; the channel copied out
        # first (strided, every numpy pass over it costs several times more) by extractChannel:
        # half the time of a split, which writes out all three channels (a split counts fewer
        # instructions, its vectorised deinterleave, yet takes longer)
        g = cv2.extractChannel(image, 1)
        # a pair is usable when both pixels are in (DARK, CLIPPED): there g - (DARK + 1), which
        # wraps below 0 to 255 and down, is at most CLIPPED - DARK - 2 (a numpy subtract and a
        # threshold take 2/3 of the time of cv2.inRange, which makes its bounds arrays each call)
        shifted = np.subtract(g, _ABOVE_DARK)
        ok = cv2.threshold(shifted, CLIPPED - DARK - 2, 255, cv2.THRESH_BINARY_INV)[1]
        usable = cv2.bitwise_and(ok[:, :-1], ok[:, 1:])
        n = cv2.countNonZero(usable)
        if n < MIN_USABLE_PAIRS:
            return None
        diff = cv2.absdiff(g[:, :-1], g[:, 1:])
        # a flat-shaded render: most usable pairs are equal, so their median is 0 (no histogram)
        unequal = cv2.countNonZero(cv2.bitwise_and(diff, usable))
        if n - unequal > n // 2:
            return 0.0, 1.0 - unequal / n
        # the usable pairs' differences as a histogram: their median without sorting
        counts = cv2.calcHist([diff], [0], usable, [256], [0, 256]).ravel().astype(np.int64)
        return _median_of_counts(np.cumsum(counts), n) * MAD_TO_SIGMA, 1.0 - unequal / n

    @property
    def noisy(self) -> bool:
        return self.sigma is not None and self.sigma >= self.config.min_sigma

    @property
    def camera(self) -> bool:
        """The frames come from a real camera (not flat-shaded), or are noisy."""
        return self.noisy or (self.flat is not None and self.flat < self.config.max_flat)


def _median_of_counts(below: np.ndarray, n: int) -> float:
    """The median of ``n`` values 0-255 given as the running counts ``below[v]`` of values
    <= v: the mean of the two middle ones, as ``np.median`` gives it."""
    a = int(np.searchsorted(below, (n - 1) // 2, side="right"))
    b = int(np.searchsorted(below, n // 2, side="right"))
    return (a + b) / 2


def apply_gains(image: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """``image * gains`` (per channel (3,), or per pixel (H, W, 3)), rounded and clipped to
    uint8. In a pixel with clipped channels those stay at 255 and the others get their gains
    divided by the largest gain of the clipped ones: the clipped channels stay at the top and
    the others keep their ratios; with the plain gains an unclipped channel could overtake a
    clipped one, or a clipped one drop below another (an over-exposed light yellow, green and
    red clipped, turning light green; a light blue washing out to white)."""
    if gains.ndim == 1:
        out = cv2.transform(image, np.diag(gains.astype(np.float64)))
    else:
        out = cv2.convertScaleAbs(image.astype(np.float32) * gains)  # rounds, saturates
    top = cv2.max(cv2.max(image[..., 0], image[..., 1]), image[..., 2])
    rows, cols = np.nonzero(top >= CLIPPED)
    if len(rows):
        px = image[rows, cols].astype(np.float32)
        g = gains.astype(np.float32)
        g = np.broadcast_to(g, px.shape) if g.ndim == 1 else g[rows, cols]
        clipped = px >= CLIPPED
        top = np.where(clipped, g, 0.0).max(axis=1, keepdims=True)  # the clipped ones' largest gain
        px = np.where(clipped, 255.0, px * g / top)  # every clipped channel stays at the top
        out[rows, cols] = np.clip(np.rint(px), 0, 255).astype(np.uint8)
    return out
