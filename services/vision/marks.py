"""Marked frames for calibration and checking: which rectangle of which frame shows which colour.

A marks (or labels) file is TOML::

    [[mark]]
    frame = "frames/0003.png"   # an image path (relative to this file), or a frame number
    color = "red"               # a colour name, or "floor" for plain floor
    rect = [40, 62, 14, 11]     # x, y, width, height in pixels
    kind = "object"             # only for a colour the default configuration lacks: object | ground

A frame number counts the frames of the sources in order (all frames of a video, one per
image file), from 0. Every error names the file, the mark and the field.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import cv2
import msgspec
import numpy as np

from nad.bus_schemas.perception import Kind
from nad.services.runtime.config_file import ProblemError, decode, read_toml
from nad.services.vision.config import KindField

FLOOR = "floor"
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm", ".webp")


class MarksError(ValueError):
    """A marks file or a frame source is invalid; the message names what and where."""


@dataclass(frozen=True)
class Mark:
    """One marked rectangle (x, y, w, h in px) of a colour in a frame (index or image path), with
    the colour's kind when the mark names it."""

    frame: int | str
    color: str
    rect: tuple[int, int, int, int]
    kind: Kind | None = None


Pixels = Annotated[int, msgspec.Meta(ge=0, le=100_000)]
Side = Annotated[int, msgspec.Meta(ge=1, le=100_000)]


class _Mark(msgspec.Struct, forbid_unknown_fields=True):
    frame: int | str
    color: Annotated[str, msgspec.Meta(min_length=1)]
    rect: tuple[Pixels, Pixels, Side, Side]
    kind: KindField | None = None


class _MarksFile(msgspec.Struct, forbid_unknown_fields=True):
    mark: list[dict[str, Any]] = []


def load_marks(path: str | Path) -> list[Mark]:
    """The marks of a file; paths of frames are resolved relative to the file."""
    path = Path(path)
    data = read_toml(path, MarksError)
    try:
        file = decode(data, _MarksFile)
    except ProblemError as err:
        raise MarksError(f"{path}: field '{err.problem.field}': {err.problem.allowed}") from None
    if not file.mark:
        raise MarksError(f"{path}: no [[mark]] entries")
    out = []
    for i, entry in enumerate(file.mark):
        try:
            m = decode(entry, _Mark)
        except ProblemError as err:
            p = err.problem
            what = "unknown field" if p.kind == "unknown" else "field"
            raise MarksError(
                f"{path}: mark[{i}]: {what} '{p.field}' is {p.value!r}; allowed: {p.allowed}"
            ) from None
        frame: int | str = m.frame
        if isinstance(frame, str):
            frame = str((path.parent / frame).resolve())
        elif frame < 0:
            raise MarksError(f"{path}: mark[{i}]: field 'frame' is {frame}; allowed: >= 0")
        out.append(Mark(frame, m.color, m.rect, m.kind))
    return out


def write_marks(path: str | Path, marks: Sequence[Mark]) -> None:
    """Write ``marks`` as a marks file (frame paths relative to its folder where possible)."""
    path = Path(path)
    lines = []
    for m in marks:
        frame = m.frame
        if isinstance(frame, str):
            with contextlib.suppress(ValueError):  # elsewhere: stays absolute
                frame = str(Path(frame).resolve().relative_to(path.parent.resolve()))
            frame_text = '"' + frame.replace("\\", "\\\\").replace('"', '\\"') + '"'
        else:
            frame_text = str(frame)
        lines += [
            "[[mark]]",
            f"frame = {frame_text}",
            f'color = "{m.color}"',
            f"rect = [{', '.join(str(v) for v in m.rect)}]",
        ]
        if m.kind:
            lines.append(f'kind = "{m.kind}"')
        lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")


def read_sources(sources: Sequence[str | Path]) -> list[tuple[str, np.ndarray]]:
    """Every frame of the sources, in order: (name, BGR image). A source is an image file, a
    folder of them (sorted by name) or a video file (all of its frames)."""
    frames: list[tuple[str, np.ndarray]] = []
    for source in sources:
        p = Path(source)
        if p.is_dir():
            files = sorted(f for f in p.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)
            if not files:
                raise MarksError(f"{p}: a folder with no image files")
            frames += [(str(f.resolve()), _image(f)) for f in files]
        elif p.suffix.lower() in IMAGE_SUFFIXES:
            frames.append((str(p.resolve()), _image(p)))
        else:
            frames += _video(p)
    return frames


def _image(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise MarksError(f"{path}: not a readable image")
    return image


def _video(path: Path) -> list[tuple[str, np.ndarray]]:
    if not path.exists():
        raise MarksError(f"{path}: no such file")
    cap = cv2.VideoCapture(str(path))
    out: list[tuple[str, np.ndarray]] = []
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            out.append((f"{path.resolve()}#{len(out)}", frame))
    finally:
        cap.release()
    if not out:
        raise MarksError(f"{path}: neither an image nor a video OpenCV can read")
    return out


def frame_index(
    marks: Sequence[Mark], frames: Sequence[tuple[str, np.ndarray]], source: str = "marks"
) -> dict[int, list[Mark]]:
    """The marks of each frame (by position in ``frames``); a mark naming a frame that is not
    among them, or a rectangle outside its frame, is an error naming the mark."""
    by_name = {name: i for i, (name, _) in enumerate(frames)}
    out: dict[int, list[Mark]] = {}
    for n, m in enumerate(marks):
        if isinstance(m.frame, int):
            if m.frame >= len(frames):
                raise MarksError(
                    f"{source}: mark[{n}]: frame {m.frame}, but the sources hold "
                    f"{len(frames)} frames"
                )
            i = m.frame
        elif m.frame in by_name:
            i = by_name[m.frame]
        else:
            raise MarksError(f"{source}: mark[{n}]: frame {m.frame!r} is not among the sources")
        h, w = frames[i][1].shape[:2]
        x, y, rw, rh = m.rect
        if x + rw > w or y + rh > h:
            raise MarksError(
                f"{source}: mark[{n}]: rect {list(m.rect)} reaches outside the {w}x{h} frame"
            )
        out.setdefault(i, []).append(m)
    return out


def marked_frames(
    marks_path: str | Path, sources: Sequence[str] = ()
) -> tuple[list[tuple[str, np.ndarray]], dict[int, list[Mark]]]:
    """The frames of ``sources`` (by default the image files the marks name) and the marks of
    each (:func:`frame_index`), as ``nad vision calibrate`` and the console's fit read them."""
    marks = load_marks(marks_path)
    if not sources:
        sources = list(dict.fromkeys(m.frame for m in marks if isinstance(m.frame, str)))
        if not sources:
            raise MarksError(f"{marks_path}: the marks give frame numbers: name the SOURCEs")
    frames = read_sources(sources)
    return frames, frame_index(marks, frames, str(marks_path))


def rect_mask(shape: tuple[int, int], rect: tuple[int, int, int, int]) -> np.ndarray:
    mask = np.zeros(shape, bool)
    x, y, w, h = rect
    mask[y : y + h, x : x + w] = True
    return mask
