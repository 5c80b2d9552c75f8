"""Fit the vision configuration to a camera from marked frames, and check one on labelled frames.

Pure functions of frames (BGR arrays) and marks (marks.py); the CLI (cli.py) reads and writes.

The fit, in the space segmentation sees (each frame prepared as the core does: median-filtered
when noisy, balanced against the floor):

1. The floor: ``constancy.floor_bgr`` becomes the grey of the floor marks' brightness, so
   every frame, at calibration and at run time, is balanced to make the floor neutral grey
   whatever the camera's white balance and the light do. Without floor marks constancy is
   switched off (there is nothing to hold to).
2. Each colour's pixels: those of its rectangles on the main hue mode (a brick's rectangle may
   hold a corner of a patch) and more saturated than the floor's pixels of that hue (99.5th
   percentile: the floor's hue is noise, few of its pixels share a colour's hue). Its box: hue, saturation and value from the 1st to 99th percentiles,
   widened by margins (MARGINS) for what the marked frames did not show (the light elsewhere in
   the arena, drift of the camera's automatics); saturation never reaches down to the floor.
3. Two colours whose boxes overlap (a brick and the patch of its hue) are split at the cut
   along saturation, value or hue that misplaces the fewest of their marked pixels (the middle
   of the best cuts: the widest margin). If every cut misplaces more than MAX_SPLIT_ERROR of
   them, the fit is refused, naming both colours.
4. The fitted configuration is run on every marked frame; a colour taking more than
   MAX_CONFUSION of another colour's (or the floor's) marked pixels refuses the fit too.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TypedDict

import cv2
import numpy as np

from nad.bus_schemas.perception import Kind
from nad.services.vision.config import ColorSpec, VisionConfig
from nad.services.vision.core import VisionCore
from nad.services.vision.marks import FLOOR, Mark, rect_mask
from nad.services.vision.temporal import TemporalConfig

# widening of each fitted box (OpenCV units): hue +-, saturation down, value down (a fraction)


class _Margins(TypedDict):
    hue: int  # hue steps (degrees / 2) beyond the marked range, each side
    saturation: int  # below the marked range
    value_fraction: float  # share of the marked minimum value given up


MARGINS: _Margins = {"hue": 6, "saturation": 25, "value_fraction": 0.5}
FLOOR_GUARD = 8  # saturation kept above the floor's 99.5th percentile
MIN_PIXELS = 20  # a colour with fewer usable marked pixels cannot be fitted
MAX_CONFUSION = 0.02  # share of another colour's marked pixels a colour may take
MAX_SPLIT_ERROR = 0.03  # share of two colours' marked pixels a cut between them may misplace
HUE_MODE = 14  # pixels this far (hue) from a colour's main mode are not its own


class CalibrationError(ValueError):
    """The marks cannot give a configuration (too few pixels, two colours not separable)."""

    def __init__(self, message: str, colors: tuple[str, ...] = ()):
        super().__init__(message)
        self.colors = colors


@dataclass
class Fit:
    """What ``fit`` found: the fitted configuration, usable marked pixels per colour, recall,
    confusion between colours and floor pixels taken, with notes for the user; ``toml`` writes it."""

    config: VisionConfig
    pixels: dict[str, int]  # usable marked pixels per colour
    recall: dict[str, float] = field(default_factory=dict)  # marked pixels found
    confusion: dict[tuple[str, str], float] = field(default_factory=dict)  # (marked, taken for)
    floor_false: float = 0.0  # floor marks' pixels taken for any colour
    notes: list[str] = field(default_factory=list)

    @property
    def kept(self) -> list[str]:
        """Colours of the configuration that were not marked (kept from the base one)."""
        return [c.name for c in self.config.colors if c.name not in self.pixels]

    def toml(self, kept: Sequence[str] = ()) -> str:
        """The configuration as a vision TOML file (every fitted field written out)."""
        c = self.config
        k = c.constancy
        lines = [
            "# Fitted by `nad vision calibrate` from marked frames.",
            "replace_colors = true",
            "",
            "[constancy]",
            f"enabled = {str(k.enabled).lower()}",
            f"floor_bgr = [{', '.join(str(v) for v in k.floor_bgr)}]",
            "",
        ]
        for spec in c.colors:
            note = "  # not marked: kept from the base configuration" if spec.name in kept else ""
            lines += [
                f"[colors.{spec.name}]{note}",
                f'kind = "{spec.kind}"',
                f"hue = [{spec.hue[0]}, {spec.hue[1]}]",
                f"saturation = [{spec.saturation[0]}, {spec.saturation[1]}]",
                f"value = [{spec.value[0]}, {spec.value[1]}]",
                "",
            ]
        return "\n".join(lines)

    def lines(self) -> list[str]:
        out = [f"{'colour':12s} {'pixels':>7s} {'found':>7s}  worst confusion"]
        for name, n in self.pixels.items():
            worst = max(
                ((b, v) for (a, b), v in self.confusion.items() if a == name),
                key=lambda t: t[1],
                default=None,
            )
            conf = (
                f"{100 * worst[1]:.1f} % taken for {worst[0]}" if worst and worst[1] > 0 else "none"
            )
            out.append(f"{name:12s} {n:7d} {100 * self.recall.get(name, 0):6.1f}%  {conf}")
        out.append(f"floor pixels taken for a colour: {100 * self.floor_false:.2f} %")
        return out + self.notes


def _fresh_core(config: VisionConfig) -> VisionCore:
    """A core without filtering over time (masks are wanted for every frame as it is)."""
    return VisionCore(dataclasses.replace(config, temporal=TemporalConfig(enabled=False)))


def run_frames(
    config: VisionConfig, frames: Sequence[np.ndarray]
) -> list[tuple[np.ndarray, dict[str, np.ndarray]]]:
    """Each frame as segmentation sees it and the masks it gets: one core over the frames in
    order, as the service goes through a stream (the floor's memory carries over)."""
    core = _fresh_core(config)
    out = []
    for frame in frames:
        prepared = core.prepare(frame)
        core.segment(prepared, keep_masks=True, camera=core.camera)
        out.append((prepared, dict(core.last_masks)))
    return out


def _marked(
    frames: Sequence[np.ndarray],
    marks: dict[int, list[Mark]],
    color: str,
    images: dict[int, np.ndarray],
) -> np.ndarray:
    """(n, 3) pixels of ``color``'s rectangles in ``images`` (prepared or raw)."""
    parts = [
        images[i][rect_mask(frames[i].shape[:2], m.rect)]
        for i, ms in marks.items()
        for m in ms
        if m.color == color
    ]
    return np.concatenate(parts) if parts else np.zeros((0, 3), np.uint8)


def _hsv(pixels: np.ndarray) -> np.ndarray:
    if not len(pixels):
        return np.zeros((0, 3), int)
    return cv2.cvtColor(pixels.reshape(-1, 1, 3), cv2.COLOR_BGR2HSV).reshape(-1, 3).astype(int)


def _hue_mode(h: np.ndarray) -> int:
    hist = np.bincount(h, minlength=180).astype(float)
    smooth = sum(np.roll(hist, k) for k in range(-4, 5))
    return int(np.argmax(smooth))


def _hue_offsets(h: np.ndarray, centre: int) -> np.ndarray:
    """Signed hue distance from ``centre``, -90..89 (hue is circular, 180 units)."""
    return (h - centre + 90) % 180 - 90


@dataclass
class _Stats:
    name: str
    kind: Kind
    centre: int  # hue mode
    ranges: dict[str, tuple[int, int]]  # channel -> (p1, p99); hue as offsets from centre
    n: int
    pixels: np.ndarray  # (n, 3) HSV of its own marked pixels
    guard: int = 0  # saturation that keeps it off the floor


def _stats(name: str, kind: Kind, hsv: np.ndarray, floor: np.ndarray) -> _Stats:
    """A colour's own pixels among its rectangles' and their ranges. ``floor``: HSV of the
    floor marks. Own: on the main hue mode and more saturated than the floor pixels of that hue
    (at 99.5 %; the floor's hue is noise, so few of its pixels share a colour's hue)."""
    grey = int(np.percentile(floor[:, 1], 50)) if len(floor) else 0
    colourful = hsv[hsv[:, 1] > grey]
    if len(colourful) < MIN_PIXELS:
        raise CalibrationError(
            f"colour {name!r}: only {len(colourful)} marked pixels are more "
            f"saturated than the floor (need {MIN_PIXELS}); mark larger "
            f"rectangles inside its regions",
            (name,),
        )
    centre = _hue_mode(colourful[:, 0])
    guard = _floor_guard(floor, centre)
    off = _hue_offsets(hsv[:, 0], centre)
    own = (np.abs(off) <= HUE_MODE) & (hsv[:, 1] > guard)
    if own.sum() < MIN_PIXELS:
        raise CalibrationError(
            f"colour {name!r}: only {int(own.sum())} marked pixels differ from "
            f"the floor (need {MIN_PIXELS}); mark larger rectangles inside its "
            f"regions, or it is too close to the floor's colour",
            (name,),
        )
    hsv, off = hsv[own], off[own]
    pct = lambda a: (int(np.percentile(a, 1)), int(np.percentile(a, 99)))  # noqa: E731
    return _Stats(
        name,
        kind,
        centre,
        {"hue": pct(off), "saturation": pct(hsv[:, 1]), "value": pct(hsv[:, 2])},
        len(hsv),
        hsv,
        guard,
    )


def _floor_guard(floor: np.ndarray, centre: int) -> int:
    """Saturation a colour of hue ``centre`` must exceed not to take the floor: the 99.5th
    percentile of the floor pixels' of about that hue (0 without floor marks)."""
    if not len(floor):
        return 0
    near = np.abs(_hue_offsets(floor[:, 0], centre)) <= HUE_MODE + MARGINS["hue"]
    sat = floor[near, 1] if near.sum() >= MIN_PIXELS else floor[:, 1]
    return int(np.percentile(sat, 99.5))


@dataclass
class _Box:
    hue: tuple[int, int]  # offsets from the colour's centre
    saturation: tuple[int, int]
    value: tuple[int, int]


def _box(s: _Stats) -> _Box:
    h, sat, val = s.ranges["hue"], s.ranges["saturation"], s.ranges["value"]
    return _Box(
        (h[0] - MARGINS["hue"], h[1] + MARGINS["hue"]),
        (max(s.guard + FLOOR_GUARD, sat[0] - MARGINS["saturation"]), 255),
        (max(0, int(val[0] * (1 - MARGINS["value_fraction"]))), 255),
    )


def _absolute_hue(s: _Stats, box: _Box) -> tuple[int, int]:
    lo, hi = s.centre + max(box.hue[0], -89), s.centre + min(box.hue[1], 89)
    return lo % 180, hi % 180


def _best_cut(low: np.ndarray, high: np.ndarray, span: int) -> tuple[float, int]:
    """The cut t (``low`` <= t < ``high``) with the fewest pixels on the wrong side, as the mean
    of both colours' wrong shares; among equally good cuts the middle one (the widest margin)."""
    lo = np.bincount(np.clip(low, 0, span - 1), minlength=span).cumsum() / max(1, len(low))
    hi = np.bincount(np.clip(high, 0, span - 1), minlength=span).cumsum() / max(1, len(high))
    error = ((1 - lo) + hi) / 2  # low pixels above t, high pixels at or below t
    best = float(error.min())
    ties = np.flatnonzero(error <= best + 1e-3)
    return best, int(ties[len(ties) // 2])


def _separate(a: _Stats, b: _Stats, boxes: dict[str, _Box]) -> bool:
    """Make the boxes of a and b disjoint at the cut along saturation, value or hue that
    misplaces the fewest of their marked pixels; False when every cut misplaces more than
    MAX_SPLIT_ERROR of them."""
    ba, bb = boxes[a.name], boxes[b.name]
    shift = int(_hue_offsets(np.array([b.centre]), a.centre)[0])  # b's hue in a's offsets
    ha = a.pixels[:, 0] - a.centre
    hb = _hue_offsets(b.pixels[:, 0], a.centre)
    options = []
    for ch, k, va, vb, off in (
        ("saturation", 1, None, None, 0),
        ("value", 2, None, None, 0),
        ("hue", 0, _hue_offsets(ha + a.centre, a.centre), hb, 90),
    ):
        xa = (a.pixels[:, k] if va is None else va) + off
        xb = (b.pixels[:, k] if vb is None else vb) + off
        span = 180 if ch == "hue" else 256
        for a_low in (True, False):
            err, cut = _best_cut(xa, xb, span) if a_low else _best_cut(xb, xa, span)
            options.append((err, ch, a_low, cut - off))
    err, ch, a_low, cut = min(options, key=lambda o: o[0])
    if err > MAX_SPLIT_ERROR:
        return False
    if ch == "hue":
        cut_b = cut - shift
        if a_low:
            ba.hue = (ba.hue[0], min(ba.hue[1], cut))
            bb.hue = (max(bb.hue[0], cut_b + 1), bb.hue[1])
        else:
            ba.hue = (max(ba.hue[0], cut + 1), ba.hue[1])
            bb.hue = (bb.hue[0], min(bb.hue[1], cut_b))
        return True
    lo_box, hi_box = (ba, bb) if a_low else (bb, ba)
    lo_r, hi_r = getattr(lo_box, ch), getattr(hi_box, ch)
    setattr(lo_box, ch, (lo_r[0], min(lo_r[1], cut)))
    setattr(hi_box, ch, (max(hi_r[0], cut + 1), hi_r[1]))
    return True


def _overlap(a: _Stats, b: _Stats, boxes: dict[str, _Box]) -> bool:
    ba, bb = boxes[a.name], boxes[b.name]
    for ch in ("saturation", "value"):
        ra, rb = getattr(ba, ch), getattr(bb, ch)
        if ra[1] < rb[0] or rb[1] < ra[0]:
            return False
    shift = int(_hue_offsets(np.array([b.centre]), a.centre)[0])
    return not (ba.hue[1] < bb.hue[0] + shift or bb.hue[1] + shift < ba.hue[0])


def _marked_kinds(
    names: list[str], marks: dict[int, list[Mark]], base: VisionConfig
) -> dict[str, Kind]:
    """Each marked colour's kind: as a mark gives it, else as the base configuration has it."""
    kinds: dict[str, Kind] = {}
    for name in names:
        given = {m.kind for ms in marks.values() for m in ms if m.color == name and m.kind}
        known = base.color(name)
        kind = given.pop() if given else known.kind if known else None
        if kind is None:
            raise CalibrationError(
                f"colour {name!r} is not in the base configuration: give its "
                f"kind (object or ground) in one of its marks",
                (name,),
            )
        kinds[name] = kind
    return kinds


def _check_separable(names: list[str], stats: dict[str, _Stats], boxes: dict[str, _Box]) -> None:
    """Every two colours' boxes overlap in no channel, or a cut separates them (narrowing the boxes)."""
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            if _overlap(stats[a], stats[b], boxes) and not _separate(stats[a], stats[b], boxes):
                raise CalibrationError(
                    f"cannot separate {a} from {b}: their marked pixels overlap in hue, "
                    f"saturation and value alike (mark them under the same light, or give the "
                    f"bricks and patches colours further apart)",
                    (a, b),
                )


def fit(
    frames: Sequence[np.ndarray], marks: dict[int, list[Mark]], base: VisionConfig | None = None
) -> Fit:
    """The configuration the marks give; raises CalibrationError when they cannot."""
    base = base or VisionConfig.default()
    names = list(dict.fromkeys(m.color for ms in marks.values() for m in ms if m.color != FLOOR))
    if not names:
        raise CalibrationError("no colour is marked (only floor marks)")
    kinds = _marked_kinds(names, marks, base)
    raw = {i: frames[i] for i in marks}
    floor_raw = _marked(frames, marks, FLOOR, raw)
    notes = []
    if len(floor_raw):
        # the fitted space has a neutral floor: the floor's brightness in grey, so that the
        # frames are balanced to make it grey and every colour's saturation is its own
        grey = int(round(float(np.median(floor_raw, axis=0).mean())))
        floor_bgr = (grey, grey, grey)
        constancy = dataclasses.replace(base.constancy, enabled=True, floor_bgr=floor_bgr)
    else:
        constancy = dataclasses.replace(base.constancy, enabled=False)
        notes.append(
            "no floor marks: colour constancy is off in the fitted configuration "
            "(mark plain floor in some frames to have it)"
        )
    prepared_config = dataclasses.replace(base, constancy=constancy)
    seen = run_frames(prepared_config, frames)
    prepared = {i: seen[i][0] for i in marks}
    floor_hsv = _hsv(_marked(frames, marks, FLOOR, prepared))
    stats = {
        n: _stats(n, kinds[n], _hsv(_marked(frames, marks, n, prepared)), floor_hsv) for n in names
    }
    boxes = {n: _box(s) for n, s in stats.items()}
    _check_separable(names, stats, boxes)
    colors = []
    for n in names:
        box = boxes[n]
        colors.append(
            ColorSpec(n, kinds[n], _absolute_hue(stats[n], box), box.saturation, box.value)
        )
    kept = [c for c in base.colors if c.name not in names]
    config = dataclasses.replace(base, colors=tuple(colors), constancy=constancy)
    result = Fit(config, {n: s.n for n, s in stats.items()}, notes=notes)
    if kept:
        result.notes.append(
            "not marked, kept from the base configuration: " + ", ".join(c.name for c in kept)
        )
        result.config = dataclasses.replace(config, colors=tuple(colors) + tuple(kept))
    _measure(result, frames, marks, stats)
    bad = [(a, b, v) for (a, b), v in result.confusion.items() if v > MAX_CONFUSION]
    if bad:
        a, b, v = max(bad, key=lambda t: t[2])
        what = "the floor" if a == FLOOR else a
        raise CalibrationError(
            f"cannot separate {what} from {b}: the fitted {b} takes "
            f"{100 * v:.1f} % of the pixels marked {what}",
            (a, b),
        )
    return result


def _measure(
    result: Fit,
    frames: Sequence[np.ndarray],
    marks: dict[int, list[Mark]],
    stats: dict[str, _Stats],
) -> None:
    """Recall and confusion of the fitted configuration on the marked frames. A rectangle's
    own pixels are those the fit used (more saturated than the floor, on the colour's hue
    mode); a floor rectangle's are all of it."""
    counts: dict[tuple[str, str], list[int]] = {}  # (marked, taken for) -> [taken, own pixels]
    seen = run_frames(result.config, frames)
    for i, ms in marks.items():
        prepared, masks = seen[i]
        hsv = cv2.cvtColor(prepared, cv2.COLOR_BGR2HSV)
        for m in ms:
            own = rect_mask(frames[i].shape[:2], m.rect)
            if m.color != FLOOR:
                st = stats[m.color]
                near = np.abs(_hue_offsets(hsv[..., 0].astype(int), st.centre)) <= HUE_MODE
                own &= near & (hsv[..., 1] > st.guard)
            n = int(own.sum())
            anything = np.zeros(own.shape, bool)
            for name, mask in masks.items():
                hit = (mask > 0) & own
                anything |= hit
                c = counts.setdefault((m.color, name), [0, 0])
                c[0] += int(hit.sum())
                c[1] += n
            if m.color == FLOOR:
                c = counts.setdefault((FLOOR, "*"), [0, 0])
                c[0] += int(anything.sum())
                c[1] += n
    share = {k: v[0] / v[1] for k, v in counts.items() if v[1]}
    result.recall = {n: share.get((n, n), 0.0) for n in stats}
    result.floor_false = share.pop((FLOOR, "*"), 0.0)
    result.confusion = {(a, b): v for (a, b), v in share.items() if a != b}


@dataclass
class Check:
    """Detection rates and false pixels of a configuration on labelled frames."""

    marked: dict[str, int] = field(default_factory=dict)  # frames in which a colour is marked
    found: dict[str, int] = field(default_factory=dict)  # ... and its region hits a mark
    false: dict[str, int] = field(default_factory=dict)  # reported where it is not marked
    floor_px: int = 0
    floor_false_px: int = 0
    frames: int = 0

    def lines(self) -> list[str]:
        out = [f"{'colour':12s} {'marked':>6s} {'found':>6s} {'rate':>7s} {'false':>6s}"]
        for name in sorted(set(self.marked) | set(self.false)):
            n, f = self.marked.get(name, 0), self.found.get(name, 0)
            rate = f"{100 * f / n:6.1f}%" if n else "      -"
            out.append(f"{name:12s} {n:6d} {f:6d} {rate} {self.false.get(name, 0):6d}")
        floor_rate = 100 * self.floor_false_px / self.floor_px if self.floor_px else 0.0
        out.append(
            f"{self.frames} frames; floor pixels taken for a colour: {floor_rate:.2f} % "
            f"of {self.floor_px}"
        )
        return out


def check(
    config: VisionConfig, frames: Sequence[np.ndarray], labels: dict[int, list[Mark]]
) -> Check:
    """Run the configuration over ``frames`` in order (as the service does, memory and
    filtering over time included) and score the labelled ones. A colour counts as found in a
    frame when its reported region's centroid or a tenth of its pixels lie in one of its marks;
    reported in a labelled frame where none of its marks is, it is a false detection."""
    core = VisionCore(config)
    out = Check()
    for i, frame in enumerate(frames):
        regions = core.regions(frame, keep_masks=True)
        if i not in labels:
            continue
        out.frames += 1
        shape = frame.shape[:2]
        by_color: dict[str, np.ndarray] = {}
        for m in labels[i]:
            by_color[m.color] = by_color.get(m.color, np.zeros(shape, bool)) | rect_mask(
                shape, m.rect
            )
        floor = by_color.pop(FLOOR, None)
        if floor is not None:
            taken = np.zeros(shape, bool)
            for mask in core.last_masks.values():
                taken |= mask > 0
            out.floor_px += int(floor.sum())
            out.floor_false_px += int((taken & floor).sum())
        for name, region in regions.items():
            marked = by_color.get(name)
            hit = False
            if region is not None and marked is not None:
                u, v = (
                    min(int(round(c)), s - 1)
                    for c, s in zip(region.centroid, shape[::-1], strict=True)
                )
                mask = core.last_masks[name] > 0
                hit = bool(marked[v, u]) or (mask & marked).sum() >= 0.1 * region.area_px
            if marked is not None:
                out.marked[name] = out.marked.get(name, 0) + 1
                out.found[name] = out.found.get(name, 0) + int(hit)
            elif region is not None:
                out.false[name] = out.false.get(name, 0) + 1
    return out
