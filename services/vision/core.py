"""The vision core: one BGR frame -> one region of every configured colour -> Detections.

A ground colour's region is its largest; a brick colour's is the one its selection field
(selection.py) has its peak on, or the largest while it has none. Pure and deterministic: no bus,
no clock (time is the frames' stamps). Per frame each colour's mask is what ``cv2.inRange`` gives
on the frame's HSV (read from a table by BGR colour, colour_table.py); per colour an optional
opening and one ``connectedComponentsWithStats`` (skipped when the mask is empty), so there are
no Python loops over pixels.
"""

from __future__ import annotations

import functools
import math

import cv2
import msgspec
import numpy as np

from nad.bus_schemas import CameraImage, CameraModel, Detection
from nad.bus_schemas.perception import Role
from nad.services.camera.core import frame_bytes
from nad.services.vision.colour_table import colour_table
from nad.services.vision.config import ColorSpec, VisionConfig
from nad.services.vision.constancy import FloorBalance, NoiseGate, apply_gains
from nad.services.vision.geometry import (
    default_camera_model,
    floor_pixel,
    floor_point,
    pixel_floor_area,
)
from nad.services.vision.selection import Candidate, Selection, all_of
from nad.services.vision.temporal import Persistence

Box = tuple[int, int, int, int]  # left, top, width, height, px


class Region(msgspec.Struct, frozen=True, gc=False):
    """One connected region of one colour, in pixels (``held``: the last region of a brick its
    selection field still holds, with no pixels in this frame). A frozen struct: built in a
    tenth of a frozen dataclass's time (which sets each field through object.__setattr__), a
    few a frame; untracked by the garbage collector (its fields hold no references back)."""

    color: str
    kind: str
    area_px: int
    centroid: tuple[float, float]  # (u, v), first moments
    bbox: Box
    rows: int
    cols: int
    ahead: bool = False  # the region covers the bottom row's middle band
    held: bool = False
    under: bool = False  # the region flanks the target brick on the bottom row, both sides

    @property
    def bottom_row(self) -> int:
        return self.bbox[1] + self.bbox[3] - 1

    @property
    def at_bottom(self) -> bool:
        return self.bottom_row >= self.rows - 1


class VisionCore:
    """Colour segmentation and camera geometry; see :meth:`process`."""

    def __init__(self, config: VisionConfig | None = None) -> None:
        self.config = config or VisionConfig.default()
        k = self.config.open_kernel
        self._kernel = np.ones((k, k), np.uint8) if k > 1 else None
        self._bounds = [_bounds(spec) for spec in self.config.colors]
        self._table = colour_table(self._bounds)  # None: more colours than a table holds
        self.last_masks: dict[str, np.ndarray] = {}  # filled by segment(keep_masks=True)
        self.balance = FloorBalance(self.config.constancy)
        self.noise = NoiseGate(self.config.denoise)
        self.persistence = Persistence(self.config.temporal)
        sel = self.config.selection
        self.selection = Selection(sel) if sel.enabled else None
        self.last_candidates: dict[str, list[Candidate]] = {}  # brick colours, by segment()
        # A robot standing still sees the same frame again (a fifth to a third of the frames
        # of an evaluation run): the frame before is kept as bytes, and what prepare() and
        # segment() compute from a frame alone is taken over when it comes again.
        self._frame: tuple[tuple[int, ...], bytes] | None = None  # the last frame prepare() took
        self._segmented: tuple[tuple, dict[str, Region | None], dict[str, list]] | None = None
        self._stamp: int | None = None  # ns, the last frame's
        self._strip: tuple[tuple, tuple[int, int, int] | None] | None = None  # by camera, size
        self._noisy = False  # the frames are noisy: median filter
        self._camera = False  # the frames come from a real camera (noisy or not flat-shaded)
        r = self.config.denoise.rim_px
        self._rim = (
            cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)) if r > 0 else None
        )
        # per colour: the brick colours before it whose hue ranges meet its own (its rims)
        specs = self.config.colors
        self._grounds = {spec.name for spec in specs if spec.kind == "ground"}
        self._family = [
            [
                j
                for j, o in enumerate(specs[:i])
                if o.kind == "object" and spec.kind == "ground" and _hues_meet(o, spec)
            ]
            for i, spec in enumerate(specs)
        ]

    def prepare(self, image: np.ndarray, update: bool = True) -> np.ndarray:
        """The frame as segmentation sees it: median-filtered when noisy, white-balanced against
        the floor (constancy.py; cell by cell for a real camera's frames). ``update`` takes it into the running estimates; ideal frames
        come back unchanged (the same array)."""
        _check_image(image)
        c = self.config
        gains = self.balance.gains
        if update:
            # a frame decoded from a message is a view of its immutable bytes: those are the key
            # (no copy; the simulator hands out the same bytes again for the same view)
            data = frame_bytes(image)
            frame = (image.shape, image.tobytes() if data is None else data)
            again = frame == self._frame
            if not again:  # the same frame: the bytes kept stay, so keys made of them compare
                self._frame = frame  # by identity (no second pass over the frame's bytes)
            if c.constancy.enabled:
                gains = self.balance.update(image, again)
            if c.denoise.enabled:
                self.noise.update(image, again)
                self._noisy, self._camera = self.noise.noisy, self.noise.camera
        if self._noisy:
            image = cv2.medianBlur(image, c.denoise.kernel)
        # a real camera: the light may differ across the view, balance it cell by cell
        if self._camera and c.constancy.enabled and c.constancy.local:
            local = self.balance.local_gains(image.shape[:2])
            gains = local if local is not None else gains
        if gains is not None:
            image = apply_gains(image, gains)
        return image

    @property
    def noisy(self) -> bool:
        """The frames :meth:`prepare` takes in are noisy (they are median-filtered)."""
        return self._noisy

    @property
    def camera(self) -> bool:
        """The frames :meth:`prepare` takes in come from a real camera, not a flat renderer."""
        return self._camera

    def regions(
        self,
        image: np.ndarray,
        keep_masks: bool = False,
        strip: tuple[int, int, int] | None = None,
        update: bool = True,
        camera: CameraModel | None = None,
        stamp: int | None = None,
        under: str | None = None,
    ) -> dict[str, Region | None]:
        """:meth:`prepare`, :meth:`segment`, then for a brick colour the region its selection
        field chooses (or holds), and each region filtered over time (temporal.py): what
        :meth:`process` reports. ``stamp`` (ns) times the fields' step (None: one nominal frame
        interval). ``update`` False looks without advancing any state (the largest regions).
        ``camera`` also measures the floor a ground region covers on camera frames; ``under``
        names the brick colour whose flanks make a ground region ``under`` (the target).
        Stamped frames are a stream: there a real camera's ground region must persist
        (temporal.py); unstamped ones are stills, each taken as it is."""
        prepared = self.prepare(image, update)
        # a frame prepare() passed through unchanged: its bytes are the ones it just kept
        data = self._frame[1] if update and prepared is image and self._frame else None
        found = self._segment_once(prepared, data, keep_masks, strip, self._camera, under)
        if self._camera and camera is not None:
            found = {
                name: r if r is None or self._covers_enough_floor(r, camera) else None
                for name, r in found.items()
            }
        if not update:
            return found
        if self.selection is not None:
            rows, cols = image.shape[:2]
            camera = camera or default_camera_model(cols, rows)
            dt = self._interval(stamp)
            for name, candidates in self.last_candidates.items():
                found[name] = self.selection.choose(name, candidates, camera, cols, dt)
        out: dict[str, Region | None] = {}
        for name, r in found.items():
            current = r is not None and not r.held
            # a ground colour of a real camera's stream must persist (stills: each as it is)
            persist = self._camera and stamp is not None and name in self._grounds
            shown = self.persistence.update(name, r.area_px if current and r else None, persist)
            out[name] = r if shown or (r is not None and r.held) else None
        return out

    def _interval(self, stamp: int | None) -> float:
        """Seconds since the last frame, for the fields' step: 0 for the first frame and for a
        stamp not after the last; a gap over ``selection.max_gap_s`` resets the fields (the
        stream was paused: what they held is stale)."""
        sel = self.config.selection
        if stamp is None:
            return sel.nominal_dt_s
        last, self._stamp = self._stamp, stamp
        if last is None or stamp <= last:
            return 0.0
        dt = (stamp - last) / 1e9
        if dt > sel.max_gap_s and self.selection is not None:
            self.selection.reset()
            return 0.0
        return dt

    def segment(
        self,
        image: np.ndarray,
        keep_masks: bool = False,
        strip: tuple[int, int, int] | None = None,
        camera: bool = False,
        under: str | None = None,
    ) -> dict[str, Region | None]:
        """Largest region per configured colour (None when absent) of this frame as it is (no
        balance, no filtering over time). With ``keep_masks`` the masks are kept in
        ``self.last_masks`` for :func:`debug_image`. ``camera``: the frame comes from a real
        (blurring, noisy) camera: a ground colour loses the pixels within ``denoise.rim_px`` of
        a brick of its hue (the blurred rim of a blue brick on grey is light blue) and needs
        ``denoise.min_ground_area_px`` pixels. ``under``: a brick colour; a ground region is
        ``under`` it when it flanks that colour's pixels on the bottom row (:func:`_flanks`)."""
        _check_image(image)
        return self._segment_once(image, None, keep_masks, strip, camera, under)

    def _segment_once(
        self,
        image: np.ndarray,
        data: bytes | None,
        keep_masks: bool,
        strip: tuple[int, int, int] | None,
        camera: bool,
        under: str | None,
    ) -> dict[str, Region | None]:
        """:meth:`segment` of a checked frame whose bytes are ``data`` (None: not known yet)."""
        key = (image.shape, image.tobytes() if data is None else data, strip, camera, under)
        if not keep_masks and self._segmented is not None and self._segmented[0] == key:
            # the same frame as last time, segmented alike: the same regions and candidates
            self.last_candidates.update(self._segmented[2])
            return dict(self._segmented[1])
        found = self._segment(image, keep_masks, strip, camera, under)
        candidates = {n: self.last_candidates[n] for n in found if n in self.last_candidates}
        self._segmented = (key, dict(found), candidates)
        return found

    def _segment(
        self,
        image: np.ndarray,
        keep_masks: bool,
        strip: tuple[int, int, int] | None,
        camera: bool,
        under: str | None,
    ) -> dict[str, Region | None]:
        rows, cols = image.shape[:2]
        regions: dict[str, Region | None] = {}
        masks: dict[str, np.ndarray] = {}
        opened: list[np.ndarray | None] = []
        flanks: tuple[tuple[int, int], tuple[int, int]] | None = None
        masks_of = self._masks(image, camera)
        for i, (spec, mask) in enumerate(zip(self.config.colors, masks_of, strict=True)):
            if mask is not None and camera and self._rim is not None:
                self._rims_off(mask, [opened[j] for j in self._family[i]])
            # the box of the mask's pixels (width 0: none, most colours of a frame); the opening
            # and every count and box below look only inside it (the opening only takes pixels)
            box = _bounding_box(mask) if mask is not None else (0, 0, 0, 0)
            empty = box[2] == 0
            if self._kernel is not None and mask is not None and not empty:
                _open_in_place(mask, self._kernel, box)
            opened.append(mask)
            if spec.name == under and spec.kind == "object" and mask is not None:
                flanks = self._flank_columns(mask, box)
            if keep_masks:
                masks[spec.name] = np.zeros((rows, cols), np.uint8) if mask is None else mask
            if empty or mask is None:  # what the regions of an empty mask are, without a look
                regions[spec.name] = None
                if self.selection is not None and spec.kind == "object":
                    self.last_candidates[spec.name] = []
                continue
            min_area = self.config.min_area_px
            if camera and spec.kind == "ground":
                min_area = max(min_area, self.config.denoise.min_ground_area_px)
            if self.selection is not None and spec.kind == "object":
                found = self._components(mask, box, spec, min_area)
                self.last_candidates[spec.name] = found
                regions[spec.name] = found[0][0] if found else None
            else:
                ground = spec.kind == "ground"
                regions[spec.name] = self._largest(
                    mask, box, spec, strip if ground else None, min_area, flanks if ground else None
                )
        if camera:
            self._distrust_enclosed(regions, opened)
        if keep_masks:
            self.last_masks = masks
        return regions

    def _distrust_enclosed(
        self, regions: dict[str, Region | None], masks: list[np.ndarray | None]
    ) -> None:
        """Camera frames: a ground colour whose pixels are mostly ringed by another ground
        colour's is one patch read in two colours (a tinted light shifts the hue of its middle;
        patches lie apart, with floor between): neither tells where that patch's ground is, so
        the enclosed one is not ``ahead`` and not ``under`` (it may have a brick delivered onto
        the wrong patch)."""
        flagged = [r for r in regions.values() if r is not None and (r.ahead or r.under)]
        if not flagged:  # most frames: nothing to distrust, no mask looked at
            return
        grounds = {
            spec.name: mask
            for spec, mask in zip(self.config.colors, masks, strict=True)
            if spec.kind == "ground" and mask is not None and cv2.countNonZero(mask)
        }
        if len(grounds) < 2:
            return
        near = {name: cv2.dilate(mask, _RING) for name, mask in grounds.items()}
        for region in flagged:
            mask = grounds[region.color]
            ring = cv2.bitwise_and(near[region.color], cv2.bitwise_not(mask))
            around = cv2.countNonZero(ring)
            others = np.zeros_like(mask)
            for other, grown in near.items():
                if other != region.color:
                    cv2.bitwise_or(others, grown, dst=others)
            if around and cv2.countNonZero(cv2.bitwise_and(ring, others)) > ENCLOSED * around:
                regions[region.color] = msgspec.structs.replace(region, ahead=False, under=False)

    def _rims_off(self, mask: np.ndarray, bricks: list[np.ndarray | None]) -> None:
        """Take the pixels within ``denoise.rim_px`` of the (opened) ``bricks`` of a ground's
        hue off its ``mask``: the blurred rim of a brick on a camera frame."""
        assert self._rim is not None
        for brick in bricks:
            if brick is not None and cv2.countNonZero(brick):
                cv2.bitwise_and(mask, cv2.bitwise_not(cv2.dilate(brick, self._rim)), dst=mask)

    def _masks(self, image: np.ndarray, camera: bool = False) -> list[np.ndarray | None]:
        """Per configured colour the pixels within its HSV bounds (0 or 255), as ``inRange`` on
        the frame's HSV gives them; None for a colour the table says is not in view. From the
        colour table (colour_table.py) for rendered frames, which show a few hundred colours; a
        camera's noise shows thousands new in every frame, which the table would convert one by
        one (1.4 ms a frame, not 0.23)."""
        if self._table is not None and not camera:
            return self._table.masks_in_view(np.ascontiguousarray(image))
        hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
        masks: list[np.ndarray | None] = []
        for bounds in self._bounds:
            mask = cv2.inRange(hsv, bounds[0][0], bounds[0][1])
            if len(bounds) == 2:
                cv2.bitwise_or(mask, cv2.inRange(hsv, bounds[1][0], bounds[1][1]), dst=mask)
            masks.append(mask)
        return masks

    def _largest(
        self,
        mask: np.ndarray,
        box: Box,
        spec: ColorSpec,
        strip: tuple[int, int, int] | None,
        min_area: int,
        flanks: tuple[tuple[int, int], tuple[int, int]] | None,
    ) -> Region | None:
        """The largest region of ``mask``, whose pixels lie in ``box``; None below ``min_area``.
        ``strip``: a ground's region is ``ahead`` when it covers it; ``flanks``: the ground's
        pixels are ``under`` the target when they cover both (:meth:`_flank_columns`)."""
        rows, cols = mask.shape
        found = _pixels_in(mask, box)
        if found is None or found[0] < min_area:
            return None
        pixels, (x0, y0, w, h) = found
        # Labelling only the mask's bounding box, with the block-based (Grana) algorithm, is
        # several times faster than labelling the whole frame (the cost scales with pixels).
        box_px = mask[y0 : y0 + h, x0 : x0 + w]
        one = _one_region(box_px, pixels)  # most ground masks: one patch, without the stats
        if one is not None:
            area, (cu, cv), labels, label = pixels, one[0], box_px, 255
            left, top, width, height = 0, 0, w, h
        else:
            _, labels, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(
                box_px, 8, cv2.CV_32S, cv2.CCL_GRANA
            )
            areas = stats[1:, cv2.CC_STAT_AREA]
            label = int(areas.argmax()) + 1
            area = int(areas[label - 1])
            left, top, width, height = (int(v) for v in stats[label, :4])
            cu, cv = (float(v) for v in centroids[label])
        if area < min_area:
            return None
        return Region(
            spec.name,
            spec.kind,
            area,
            (cu + x0, cv + y0),
            (left + x0, top + y0, width, height),
            rows,
            cols,
            strip is not None and _covers(labels, label, x0, y0, strip),
            # the ground's pixels, not only its largest region's: a brick near the
            # patch's far edge may part it in two on the image
            under=flanks is not None
            and all(bool(all_of(mask[rows - 1, c0:c1], None)) for c0, c1 in flanks),
        )

    def _flank_columns(
        self, mask: np.ndarray, box: Box
    ) -> tuple[tuple[int, int], tuple[int, int]] | None:
        """Column ranges [c0, c1) of the bottom row beside a brick's pixels there (all in
        ``box``), left and right: ``under_gap`` of the width beyond its outermost pixels,
        ``under_width`` wide. None when the brick is not on the bottom row or a side is outside
        the image."""
        rows, cols = mask.shape
        if box[2] == 0 or box[1] + box[3] < rows:  # no pixel on the bottom row
            return None
        on = mask[-1].nonzero()[0]
        if on.size == 0:
            return None
        gap = max(1, round(self.config.under_gap * cols))
        width = max(1, round(self.config.under_width * cols))
        left = (int(on[0]) - gap - width, int(on[0]) - gap)
        right = (int(on[-1]) + 1 + gap, int(on[-1]) + 1 + gap + width)
        return (left, right) if left[0] >= 0 and right[1] <= cols else None

    def _covers_enough_floor(self, region: Region, camera: CameraModel) -> bool:
        """A ground region covers at least ``denoise.min_ground_floor_m2`` of floor (its pixels
        at the floor area of a pixel of its centroid's row); objects always pass."""
        least = self.config.denoise.min_ground_floor_m2
        if region.kind != "ground" or least <= 0:
            return True
        per_pixel = pixel_floor_area(region.centroid[1], camera, region.rows, region.cols)
        return per_pixel is not None and region.area_px * per_pixel >= least

    def _components(
        self, mask: np.ndarray, box: Box, spec: ColorSpec, min_area: int
    ) -> list[Candidate]:
        """Every region of ``mask`` (its pixels in ``box``) with at least ``min_area`` pixels,
        largest first (ties in label order, so the first is :meth:`_largest`'s), each with its
        pixel count per image column: the input of the colour's selection field. Bricks are
        never ``ahead``."""
        rows, cols = mask.shape
        found = _pixels_in(mask, box)
        if found is None or found[0] < min_area:
            return []
        pixels, (x0, y0, w, h) = found
        box_px = mask[y0 : y0 + h, x0 : x0 + w]
        one = _one_region(box_px, pixels)  # most brick masks: one region, without the stats
        if one is not None:
            (cu, cv), per_column_255 = one
            region = Region(
                spec.name, spec.kind, pixels, (cu + x0, cv + y0), (x0, y0, w, h), rows, cols
            )
            counts = np.zeros(cols)
            np.floor_divide(per_column_255, 255, out=counts[x0 : x0 + w])
            return [(region, counts)]
        n, labels, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(
            box_px, 8, cv2.CV_32S, cv2.CCL_GRANA
        )
        areas = stats[1:, cv2.CC_STAT_AREA]
        keep = [k for k in (-areas).argsort(kind="stable") if areas[k] >= min_area]
        if not keep:
            return []
        # pixels per (label, column) in one pass: label * w + column, counted
        per_column = np.bincount((labels * w + np.arange(w)).ravel(), minlength=n * w).reshape(n, w)
        out: list[Candidate] = []
        for k in keep:
            left, top, width, height = (int(v) for v in stats[k + 1, :4])
            cu, cv = centroids[k + 1]
            region = Region(
                spec.name,
                spec.kind,
                int(areas[k]),
                (float(cu) + x0, float(cv) + y0),
                (left + x0, top + y0, width, height),
                rows,
                cols,
            )
            counts = np.zeros(cols)
            counts[x0 : x0 + w] = per_column[k + 1]
            out.append((region, counts))
        return out

    def _ahead_strip(
        self, camera: CameraModel, rows: int, cols: int
    ) -> tuple[int, int, int] | None:
        """Image row and columns [c0, c1) of the floor strip ``ahead_distance`` ahead of the
        robot's centre, ``ahead_half_width`` to each side: beyond a brick held low in front of
        the gripper, which hides the floor nearer than that. None when it is outside the image."""
        c = self.config
        left = floor_pixel(c.ahead_distance, c.ahead_half_width, camera, rows, cols)
        right = floor_pixel(c.ahead_distance, -c.ahead_half_width, camera, rows, cols)
        if left is None or right is None:
            return None
        row, c0, c1 = round(left[1]), math.floor(left[0]), math.ceil(right[0]) + 1
        return (row, c0, c1) if 0 <= row < rows and 0 <= c0 < c1 <= cols else None

    def measure(self, region: Region, camera: CameraModel) -> tuple[float, float] | None:
        """(angle, distance) of a region from the robot's centre: the floor point on the region's
        lower boundary, in the direction of its centroid. None when that row sees no floor."""
        u, v = region.centroid
        point = floor_point(u, v, region.bottom_row + 0.5, camera, region.rows, region.cols)
        if point is None:
            return None
        return math.atan2(point[1], point[0]), math.hypot(point[0], point[1])

    def process(
        self,
        image: np.ndarray,
        camera: CameraModel | None,
        target_color: str | None = None,
        ground_color: str | None = None,
        stamp: int | None = None,
    ) -> list[Detection]:
        """One Detection per configured colour, in config order; absent colours have visible=False.

        ``camera`` None uses the default camera for the image size; ``stamp`` is the frame's time
        (ns; None: frames a nominal interval apart). A brick held by its selection field is
        visible with ``held`` set: its last angle and distance, never ``at_bottom`` or ``ahead``
        (nothing is seen to touch anything). Raises ValueError
        (with what was expected) for an image that is not HxWx3 uint8.
        """
        if camera is None:
            camera = default_camera_model(image.shape[1], image.shape[0])
        strip_key = (camera, image.shape[:2])
        if self._strip is None or self._strip[0] != strip_key:  # the same camera every frame
            self._strip = (strip_key, self._ahead_strip(camera, *image.shape[:2]))
        regions = self.regions(
            image,
            strip=self._strip[1],
            camera=camera,
            stamp=stamp,
            under=target_color,
        )
        pixels = image.shape[0] * image.shape[1]
        out = []
        for spec in self.config.colors:
            role = _role(spec, target_color, ground_color)
            region = regions[spec.name]
            polar = self.measure(region, camera) if region is not None else None
            if region is None or polar is None:
                out.append(Detection(color=spec.name, kind=spec.kind, visible=False, role=role))
                continue
            out.append(
                Detection(
                    color=spec.name,
                    kind=spec.kind,
                    visible=True,
                    angle=polar[0],
                    distance=polar[1],
                    area=region.area_px / pixels,
                    bottom_row=region.bottom_row,
                    at_bottom=region.at_bottom and not region.held,
                    ahead=region.ahead and not region.held,
                    role=role,
                    held=region.held,
                    under=region.under and not region.held,
                )
            )
        return out


# OpenCV's own threads cost more than they save on frames this small (160x120: a busy frame
# took 0.55 ms with 2 threads, 0.40 ms with 1 on a 2-core machine), and the vision service
# shares the cores with the others. Process-wide, so the node (and the benchmark) set it.
OPENCV_THREADS = 1


# A ground colour whose ring (the pixels within 3 px of it) lies more than this share within
# 3 px of another ground colour is enclosed by it (_distrust_enclosed).
ENCLOSED = 0.5
_RING = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (7, 7))


def use_opencv_threads() -> None:
    cv2.setNumThreads(OPENCV_THREADS)


def _open_in_place(mask: np.ndarray, kernel: np.ndarray, box: Box | None = None) -> None:
    """Morphological opening of ``mask``, computed only around its set pixels: the box that
    holds them (``box``, or found), widened by the kernel's reach twice (erosion, then
    dilation). Outside that box the mask is 0 and stays 0; inside it every pixel sees what it
    would see in the whole frame, so the result is the same as opening the whole frame, at a
    fraction of the cost for a small region."""
    x, y, w, h = _bounding_box(mask) if box is None else box
    if w == 0:
        return
    reach = 2 * (max(kernel.shape) // 2 + 1)
    rows, cols = mask.shape
    x0, y0 = max(0, x - reach), max(0, y - reach)
    x1, y1 = min(cols, x + w + reach), min(rows, y + h + reach)
    view = mask[y0:y1, x0:x1]
    # in place (OpenCV's filters buffer the source rows a result row needs before writing it)
    cv2.morphologyEx(view, cv2.MORPH_OPEN, kernel, dst=view)


def _bounding_box(mask: np.ndarray) -> Box:
    """(left, top, width, height) of ``mask``'s set pixels; width 0 when it has none."""
    x, y, w, h = cv2.boundingRect(mask)
    return x, y, w, h


def _pixels_in(mask: np.ndarray, box: Box) -> tuple[int, Box] | None:
    """The count of ``mask``'s pixels, all inside ``box``, and their bounding box in the frame
    (None: no pixels), looked for inside ``box`` only."""
    x, y, w, h = box
    view = mask[y : y + h, x : x + w]
    pixels = cv2.countNonZero(view)
    if pixels == 0:
        return None
    bx, by, bw, bh = _bounding_box(view)
    return pixels, (x + bx, y + by, bw, bh)


def _one_region(box: np.ndarray, pixels: int) -> tuple[tuple[float, float], np.ndarray] | None:
    """The centroid (in ``box``) of a mask that holds a single region (8-connected, ``pixels``
    set, ``box`` its bounding box, so the region's), as ``connectedComponentsWithStats`` gives
    it, and the box's column sums (255 a pixel); None when it holds several. Labelling without
    the stats costs half as much, and a single region's centroid is the mean of its pixels'
    coordinates: exact sums of integers over the same count, so the same floats."""
    count = cv2.connectedComponents(box, connectivity=8, ltype=cv2.CV_32S)[0]
    if count != 2:  # the background and one region
        return None
    h, w = box.shape
    per_column = cv2.reduce(box, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel()
    per_row = cv2.reduce(box, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel()
    # the coordinate sums 255 times over (every pixel is 255), divided exactly
    sx, sy = int(per_column @ _steps(w)) // 255, int(per_row @ _steps(h)) // 255
    return (sx / pixels, sy / pixels), per_column


@functools.lru_cache(maxsize=64)
def _steps(n: int) -> np.ndarray:
    """0, 1, ..., n - 1 (read-only: shared by every call with ``n``)."""
    steps = np.arange(n)
    steps.flags.writeable = False
    return steps


def _covers(labels: np.ndarray, label: int, x0: int, y0: int, strip: tuple[int, int, int]) -> bool:
    """Does component ``label`` of a labelling that starts at (x0, y0) cover the whole strip?"""
    row, c0, c1 = strip[0] - y0, strip[1] - x0, strip[2] - x0
    if not 0 <= row < labels.shape[0] or c0 < 0 or c1 > labels.shape[1]:
        return False
    return bool(all_of(labels[row, c0:c1] == label, None))


def image_from_message(msg: CameraImage) -> np.ndarray:
    """The HxWx3 BGR uint8 frame of a CameraImage (bgr8, rgb8 or mono8, any row ``step``).

    Raises ValueError naming what is inconsistent, so a node can log it and drop the frame.
    """
    channels = {"bgr8": 3, "rgb8": 3, "mono8": 1}.get(msg.encoding)
    if channels is None:
        raise ValueError(f"CameraImage.encoding {msg.encoding!r}; allowed: bgr8, rgb8, mono8")
    if msg.width <= 0 or msg.height <= 0 or msg.step < msg.width * channels:
        raise ValueError(
            f"CameraImage {msg.width}x{msg.height} step {msg.step}: need width, height > 0 and "
            f"step >= width * {channels}"
        )
    if len(msg.data) < msg.step * msg.height:
        raise ValueError(
            f"CameraImage.data has {len(msg.data)} bytes; {msg.height} rows of step {msg.step} "
            f"need {msg.step * msg.height}"
        )
    data: bytes | memoryview = msg.data
    if (
        isinstance(data, memoryview)
        and isinstance(data.obj, bytes)
        and data.c_contiguous
        and data.nbytes == len(data.obj)
    ):
        data = data.obj  # the bytes it shows, all in order: a frame of those (frame_bytes)
    rows = np.frombuffer(data, np.uint8, msg.step * msg.height).reshape(msg.height, msg.step)
    pixels = rows[:, : msg.width * channels].reshape(msg.height, msg.width, channels)
    if msg.encoding == "rgb8":
        return cv2.cvtColor(pixels, cv2.COLOR_RGB2BGR)
    if msg.encoding == "mono8":
        return cv2.cvtColor(pixels, cv2.COLOR_GRAY2BGR)
    return np.ascontiguousarray(pixels)


def _role(spec: ColorSpec, target_color: str | None, ground_color: str | None) -> Role:
    if spec.name == target_color:
        return "target"
    if spec.name == ground_color:
        return "ground"
    return "none"


def _bounds(spec: ColorSpec) -> list[tuple[np.ndarray, np.ndarray]]:
    """inRange bounds; a wrapping hue range becomes two ranges [lo, 179] and [0, hi]."""
    s, v = spec.saturation, spec.value
    hue_ranges = [(spec.hue[0], 179), (0, spec.hue[1])] if spec.wraps else [spec.hue]
    return [
        (np.array([h0, s[0], v[0]], np.uint8), np.array([h1, s[1], v[1]], np.uint8))
        for h0, h1 in hue_ranges
    ]


def _hues_meet(a: ColorSpec, b: ColorSpec) -> bool:
    """Do the hue ranges of two colours share a hue (either may wrap around 0)?"""

    def hues(c: ColorSpec) -> set[int]:
        lo, hi = c.hue
        return set(range(lo, 180)) | set(range(0, hi + 1)) if lo > hi else set(range(lo, hi + 1))

    return bool(hues(a) & hues(b))


def _check_image(image: object) -> None:
    if (
        not isinstance(image, np.ndarray)
        or image.dtype != np.uint8
        or image.ndim != 3
        or image.shape[2] != 3
        or image.shape[0] < 1
        or image.shape[1] < 1
    ):
        got = (
            f"{image.dtype} array of shape {image.shape}"
            if isinstance(image, np.ndarray)
            else type(image).__name__
        )
        raise ValueError(f"vision expects an HxWx3 uint8 BGR image; got {got}")
