"""Colour calibration in the console's camera panel: grabbed frames, marks, a fit, a saved TOML.

Marks come from the user's rectangles and clicks, or from showing the camera plain floor and
then each brick and patch in turn (:meth:`Calibration.show`: vision's in_turn finds them).

The frames and marks live in a folder, in exactly the files ``nad vision calibrate`` reads
(``frames/frame_0000.png`` ..., ``marks.toml`` in the marks format of vision's marks.py), so
the terminal tool refits from them: ``nad vision calibrate FOLDER/frames --marks
FOLDER/marks.toml --out my-camera.toml``. The fit is vision's own (calibrate.fit), on every
grabbed frame in order, as that command runs it.

Every operation takes the session's lock: the web server calls them from worker threads.
Bad input raises :class:`CalibrationInputError` with the HTTP status and a message naming the
field; nothing a request sends reaches the files unchecked.
"""

from __future__ import annotations

import hashlib
import re
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from nad.services.vision.calibrate import CalibrationError, Fit, fit, run_frames
from nad.services.vision.config import VisionConfig
from nad.services.vision.in_turn import FloorModel, ShowError, color_marks, floor_marks, floor_model
from nad.services.vision.marks import (
    FLOOR,
    IMAGE_SUFFIXES,
    Mark,
    MarksError,
    frame_index,
    load_marks,
    marked_frames,
    read_sources,
    write_marks,
)
from nad.sim.colors import BGR

# Bounds of one session (a browser must not fill the disk or the memory): frames kept, the
# size of each (the fit holds them all: 40 x 1280 x 960 x 3 bytes is 147 MB at most), marks.
MAX_FRAMES = 40
MAX_FRAME_PIXELS = 1280 * 960
MAX_MARKS = 400
CLICK_HALF = 4  # a click marks the 9 x 9 px square around it (clipped to the frame)
THUMB_WIDTH = 320  # mask pictures wider than this are scaled down
MARKS_FILE = "marks.toml"
FRAMES_DIR = "frames"
SAVE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,79}\.toml")
DEFAULT_SAVE = "vision.toml"


class CalibrationInputError(ValueError):
    """A request the session cannot carry out: ``status`` is the HTTP status to answer with."""

    def __init__(self, message: str, status: int = 400):
        super().__init__(message)
        self.status = status


@dataclass
class _Result:
    """The last fit: the fitted configuration (None when refused), its report, the mask pictures
    per colour and frame (PNG), and the marks version it was made from."""

    version: int
    number: int
    fit: Fit | None
    refused: str | None = None
    refused_colors: tuple[str, ...] = ()
    masks: dict[str, list[bytes]] = field(default_factory=dict)


class Calibration:
    """One calibration session over a folder (created at the first grab when it does not exist;
    None: a new temporary folder, named in the state and the log)."""

    def __init__(
        self, base: VisionConfig, folder: Path | None = None, base_path: str | None = None
    ):
        self.base, self.base_path = base, base_path
        self._folder = folder.resolve() if folder is not None else None
        self._lock = threading.Lock()
        self._frames: list[tuple[str, tuple[int, int]]] = []  # (absolute path, (h, w))
        self._hashes: dict[str, str] = {}  # pixels' digest -> the frame's path
        self._marks: list[Mark] = []  # frame: the frame's absolute path, as load_marks gives it
        self._version = 0
        self._fits = 0
        self._result: _Result | None = None
        self._floor: FloorModel | None = None  # the plain floor shown last (show in turn)
        self._shown: list[str] = []  # what was shown, in order
        self.colors = [{"name": c.name, "kind": c.kind} for c in base.colors]
        self._names = {c["name"] for c in self.colors} | {FLOOR}
        if self._folder is not None:
            self._resume()

    # ---- the folder -----------------------------------------------------------------------
    @property
    def folder(self) -> Path | None:
        return self._folder

    def _ensure_folder(self) -> Path:
        if self._folder is None:
            self._folder = Path(tempfile.mkdtemp(prefix="nad-calibration-")).resolve()
        (self._folder / FRAMES_DIR).mkdir(parents=True, exist_ok=True)
        return self._folder

    def _resume(self) -> None:
        """Frames and marks a folder already holds (an earlier session, ``nad vision grab``
        into FOLDER/frames, or marks edited by hand); MarksError naming the file if unusable."""
        folder = self._folder
        assert folder is not None
        if folder.exists() and not folder.is_dir():
            raise MarksError(f"--calibration-dir {folder}: not a folder")
        frames_dir = folder / FRAMES_DIR
        if frames_dir.is_dir() and any(
            f.suffix.lower() in IMAGE_SUFFIXES for f in frames_dir.iterdir()
        ):
            frames = read_sources([frames_dir])
            if len(frames) > MAX_FRAMES:
                raise MarksError(
                    f"{frames_dir}: {len(frames)} frames, more than the console's "
                    f"{MAX_FRAMES}; use nad vision calibrate in the terminal"
                )
            for name, image in frames:
                if image.shape[0] * image.shape[1] > MAX_FRAME_PIXELS:
                    raise MarksError(
                        f"{name}: {image.shape[1]}x{image.shape[0]} px, more than "
                        f"the console's {MAX_FRAME_PIXELS} px a frame"
                    )
                self._hashes[_digest(image)] = name
                self._frames.append((name, image.shape[:2]))
        marks_path = folder / MARKS_FILE
        if marks_path.exists():
            marks = load_marks(marks_path)
            if len(marks) > MAX_MARKS:
                raise MarksError(
                    f"{marks_path}: {len(marks)} marks, more than the console's "
                    f"{MAX_MARKS}; use nad vision calibrate in the terminal"
                )
            pairs = [(name, np.zeros((*shape, 1), np.uint8)) for name, shape in self._frames]
            frame_index(marks, pairs, str(marks_path))  # every mark on a frame of the folder
            unknown = sorted({m.color for m in marks} - self._names)
            if unknown:
                raise MarksError(
                    f"{marks_path}: colour {unknown[0]!r} is not one of the vision "
                    f"configuration's ({', '.join(sorted(self._names))})"
                )
            by_number = [name for name, _ in self._frames]
            self._marks = [
                Mark(by_number[m.frame] if isinstance(m.frame, int) else m.frame, m.color, m.rect)
                for m in marks
            ]

    def _write_marks(self) -> None:
        folder = self._ensure_folder()
        write_marks(folder / MARKS_FILE, self._marks)
        self._version += 1

    # ---- what the page shows --------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        with self._lock:
            return self._state()

    def _state(self) -> dict[str, Any]:
        index = {name: i for i, (name, _) in enumerate(self._frames)}
        folder = str(self._folder) if self._folder else None
        r = self._result
        return {
            "folder": folder,
            "marks_file": str(self._folder / MARKS_FILE) if self._folder else None,
            "colors": self.colors,
            "floor": FLOOR,
            "base": self.base_path,
            "limits": {
                "frames": MAX_FRAMES,
                "marks": MAX_MARKS,
                "frame_pixels": MAX_FRAME_PIXELS,
                "click": 2 * CLICK_HALF + 1,
            },
            "frames": [
                {"index": i, "name": Path(name).name, "width": shape[1], "height": shape[0]}
                for i, (name, shape) in enumerate(self._frames)
            ],
            "marks": [
                {"index": k, "frame": index[str(m.frame)], "color": m.color, "rect": list(m.rect)}
                for k, m in enumerate(self._marks)
            ],
            "fit": None if r is None else self._fit_summary(r),
            "showing": {"floor": self._floor is not None, "shown": list(self._shown)},
            "terminal": self._terminal_command(),
        }

    def _terminal_command(self) -> str | None:
        if self._folder is None:
            return None
        base = f" --base {self.base_path}" if self.base_path else ""
        return (
            f"nad vision calibrate {self._folder / FRAMES_DIR} --marks "
            f"{self._folder / MARKS_FILE} --out my-camera.toml{base}"
        )

    def _fit_summary(self, r: _Result) -> dict[str, Any]:
        out: dict[str, Any] = {
            "number": r.number,
            "current": r.version == self._version,
            "ok": r.fit is not None,
        }
        if r.fit is None:
            out.update(refused=r.refused, colors=list(r.refused_colors))
        else:
            out.update(
                lines=r.fit.lines(),
                kept=r.fit.kept,
                colors=[
                    {
                        "name": n,
                        "pixels": r.fit.pixels.get(n),
                        "recall": r.fit.recall.get(n),
                        "frames": len(pics),
                    }
                    for n, pics in r.masks.items()
                ],
            )
        return out

    def frame_png(self, index: int) -> bytes:
        with self._lock:
            name, _ = self._frame(index)
        return Path(name).read_bytes()

    def mask_png(self, number: int, color: str, index: int) -> bytes:
        with self._lock:
            r = self._result
            if r is None or r.number != number:
                raise CalibrationInputError(f"fit {number} is not the last fit", 404)
            pictures = r.masks.get(color)
            if pictures is None:
                raise CalibrationInputError(f"colour {color!r} has no masks in fit {number}", 404)
            if not 0 <= index < len(pictures):
                raise CalibrationInputError(f"frame {index}: fit {number} has {len(pictures)}", 404)
            return pictures[index]

    def _frame(self, index: Any) -> tuple[str, tuple[int, int]]:
        if isinstance(index, bool) or not isinstance(index, int):
            raise CalibrationInputError(f"field 'frame' is {index!r}; allowed: a frame number")
        if not 0 <= index < len(self._frames):
            raise CalibrationInputError(
                f"field 'frame' is {index}; allowed: 0..{len(self._frames) - 1} "
                f"({len(self._frames)} frames grabbed)",
                404,
            )
        return self._frames[index]

    # ---- changes ----------------------------------------------------------------------------
    def grab(self, image: np.ndarray | None) -> dict[str, Any]:
        """Keep ``image`` (the newest camera frame, BGR) as the next frame."""
        _check_frame(image)
        assert image is not None
        with self._lock:
            name = self._keep(image)
            return {**self._state(), "grabbed": self._index_of(name)}

    def show(self, image: np.ndarray | None, body: Any) -> dict[str, Any]:
        """``{"color": NAME}``: keep ``image`` (the newest camera frame) as one showing NAME, or
        plain floor (``"floor"``, shown first), and mark what vision's in_turn finds in it: the
        floor's region, or the region that differs from the floor shown last."""
        if not isinstance(body, dict) or set(body) != {"color"}:
            raise CalibrationInputError("a JSON object {color} is needed (and nothing else)")
        color = body["color"]
        if color not in self._names:
            raise CalibrationInputError(
                f"field 'color' is {color!r}; allowed: {', '.join(sorted(self._names))}"
            )
        _check_frame(image)
        assert image is not None
        with self._lock:
            model = floor_model(image) if color == FLOOR else self._floor
            if model is None:
                raise CalibrationInputError(
                    "show the plain floor first: the colours are found against it", 409
                )
            try:
                found, pixels = (
                    floor_marks(0, image) if color == FLOOR else color_marks(model, color, 0, image)
                )
            except ShowError as err:
                raise CalibrationInputError(str(err).replace(" in frame 0", ""), 422) from None
            if len(self._marks) + len(found) > MAX_MARKS:
                raise CalibrationInputError(f"{MAX_MARKS} marks, the most a session keeps", 409)
            name = self._keep(image)
            self._marks += [Mark(name, m.color, m.rect) for m in found]
            self._write_marks()
            if color == FLOOR:
                self._floor = model
            self._shown.append(color)
            return {
                **self._state(),
                "grabbed": self._index_of(name),
                "shown": {"color": color, "pixels": pixels, "marks": len(found)},
            }

    def _keep(self, image: np.ndarray) -> str:
        """Write ``image`` as the next frame file of the folder (under the lock): its path."""
        if len(self._frames) >= MAX_FRAMES:
            raise CalibrationInputError(
                f"{MAX_FRAMES} frames grabbed, the most a session "
                "keeps: fit, or remove frames from the folder",
                409,
            )
        digest = _digest(image)
        if digest in self._hashes:
            raise CalibrationInputError(
                f"this frame is already grabbed (frame "
                f"{self._index_of(self._hashes[digest])}): is the "
                "camera still running?",
                409,
            )
        folder = self._ensure_folder()
        number = 1 + max(
            (
                int(m.group(1))
                for name, _ in self._frames
                if (m := re.fullmatch(r"frame_(\d+)\.png", Path(name).name))
            ),
            default=-1,
        )
        path = folder / FRAMES_DIR / f"frame_{number:04d}.png"
        if not cv2.imwrite(str(path), image):
            raise CalibrationInputError(f"cannot write {path}", 500)
        name = str(path.resolve())
        self._hashes[digest] = name
        self._frames.append((name, image.shape[:2]))
        self._frames.sort(key=lambda f: f[0])  # the order read_sources gives the folder
        self._version += 1
        return name

    def _index_of(self, name: str) -> int:
        return next(i for i, (n, _) in enumerate(self._frames) if n == name)

    def add_mark(self, body: Any) -> dict[str, Any]:
        """``{"frame": N, "color": NAME, "rect": [x, y, w, h]}`` or ``"point": [x, y]``."""
        if not isinstance(body, dict):
            raise CalibrationInputError("a JSON object {frame, color, rect | point} is needed")
        unknown = sorted(set(body) - {"frame", "color", "rect", "point"})
        if unknown:
            raise CalibrationInputError(
                f"unknown field {unknown[0]!r}; allowed: frame, color, rect, point"
            )
        color = body.get("color")
        if color not in self._names:
            raise CalibrationInputError(
                f"field 'color' is {color!r}; allowed: {', '.join(sorted(self._names))}"
            )
        with self._lock:
            name, (h, w) = self._frame(body.get("frame"))
            rect = _rect(body, w, h)
            if len(self._marks) >= MAX_MARKS:
                raise CalibrationInputError(f"{MAX_MARKS} marks, the most a session keeps", 409)
            self._marks.append(Mark(name, color, rect))
            self._write_marks()
            return self._state()

    def remove_mark(self, body: Any) -> dict[str, Any]:
        """``{"index": K}``: the K-th mark of the state's list goes."""
        index = body.get("index") if isinstance(body, dict) else None
        with self._lock:
            if (
                isinstance(index, bool)
                or not isinstance(index, int)
                or not 0 <= index < len(self._marks)
            ):
                raise CalibrationInputError(
                    f"field 'index' is {index!r}; allowed: a mark number 0..{len(self._marks) - 1}"
                )
            del self._marks[index]
            self._write_marks()
            return self._state()

    def remove_frame(self, body: Any) -> dict[str, Any]:
        """``{"frame": N}``: frame N goes, from the folder too, with its marks (a blurred or
        wrong grab: unmarked frames count as well, they carry vision's floor memory)."""
        with self._lock:
            name, _ = self._frame(body.get("frame") if isinstance(body, dict) else None)
            Path(name).unlink(missing_ok=True)
            self._frames = [f for f in self._frames if f[0] != name]
            self._hashes = {d: n for d, n in self._hashes.items() if n != name}
            self._marks = [m for m in self._marks if m.frame != name]
            self._write_marks()
            return self._state()

    def run_fit(self) -> dict[str, Any]:
        """Fit from the session's files as ``nad vision calibrate FOLDER/frames --marks
        FOLDER/marks.toml`` does (the same frames, unless more were put in the folder since);
        a refusal is a result (its text and colours), not an error."""
        with self._lock:
            if not self._marks:
                raise CalibrationInputError(
                    "nothing is marked yet: grab a frame and mark each "
                    "colour (and some plain floor) on it",
                    409,
                )
            folder = self._ensure_folder()
            marks_path = folder / MARKS_FILE
            try:
                frames, by_frame = marked_frames(marks_path, [name for name, _ in self._frames])
            except MarksError as err:
                raise CalibrationInputError(
                    f"the folder's files cannot be used: {err}", 409
                ) from None
            images = [image for _, image in frames]
            self._fits += 1
            result = _Result(self._version, self._fits, None)
            try:
                result.fit = fit(images, by_frame, self.base)
            except CalibrationError as err:
                result.refused, result.refused_colors = str(err), err.colors
            else:
                result.masks = _mask_pictures(result.fit, images, by_frame)
            self._result = result
            return self._state()

    def save(self, body: Any) -> dict[str, Any]:
        """``{"name": "my-camera.toml"}``: the last fit's TOML into the folder (a request may
        not choose where on disk the console writes); its path and the command that uses it."""
        name = body.get("name", DEFAULT_SAVE) if isinstance(body, dict) else None
        if not isinstance(name, str) or not SAVE_NAME.fullmatch(name) or name == MARKS_FILE:
            raise CalibrationInputError(
                f"field 'name' is {name!r}; allowed: a file name ending "
                f"in .toml (letters, digits, . _ -), not {MARKS_FILE}; it "
                "is written into the calibration folder"
            )
        with self._lock:
            r = self._result
            if r is None or r.fit is None:
                raise CalibrationInputError("no successful fit to save: fit first", 409)
            if r.version != self._version:
                raise CalibrationInputError(
                    "the frames or marks changed since the last fit: fit again before saving", 409
                )
            path = self._ensure_folder() / name
            path.write_text(r.fit.toml(r.fit.kept), encoding="utf-8")
            return {**self._state(), "saved": str(path), "command": f"nad-vision --config {path}"}


def _check_frame(image: np.ndarray | None) -> None:
    """A camera frame the session can keep (there is one, within the size bound)."""
    if image is None:
        raise CalibrationInputError(
            "no camera frame yet: is nad-camera (or the simulator) publishing camera/image?", 409
        )
    h, w = image.shape[:2]
    if h * w > MAX_FRAME_PIXELS:
        raise CalibrationInputError(
            f"the camera frame is {w}x{h} px, more than the console's "
            f"{MAX_FRAME_PIXELS} px a frame: grab with nad vision grab",
            409,
        )


def _digest(image: np.ndarray) -> str:
    return hashlib.blake2b(np.ascontiguousarray(image).tobytes(), digest_size=16).hexdigest()


def _int(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise CalibrationInputError(f"field {what!r} holds {value!r}; allowed: whole pixels")
    return value


def _rect(body: dict[str, Any], w: int, h: int) -> tuple[int, int, int, int]:
    """The mark's rectangle inside the w x h frame: the request's, or a click's square."""
    if ("rect" in body) == ("point" in body):
        raise CalibrationInputError("give exactly one of 'rect' [x, y, w, h] and 'point' [x, y]")
    if "point" in body:
        p = body["point"]
        if not isinstance(p, list) or len(p) != 2:
            raise CalibrationInputError(f"field 'point' is {p!r}; allowed: [x, y]")
        x, y = (_int(v, "point") for v in p)
        if not (0 <= x < w and 0 <= y < h):
            raise CalibrationInputError(f"field 'point' is [{x}, {y}]: outside the {w}x{h} frame")
        x0, y0 = max(0, x - CLICK_HALF), max(0, y - CLICK_HALF)
        return x0, y0, min(w, x + CLICK_HALF + 1) - x0, min(h, y + CLICK_HALF + 1) - y0
    r = body["rect"]
    if not isinstance(r, list) or len(r) != 4:
        raise CalibrationInputError(f"field 'rect' is {r!r}; allowed: [x, y, w, h]")
    x, y, rw, rh = (_int(v, "rect") for v in r)
    if x < 0 or y < 0 or rw < 1 or rh < 1 or x + rw > w or y + rh > h:
        raise CalibrationInputError(
            f"field 'rect' is [{x}, {y}, {rw}, {rh}]: not inside the "
            f"{w}x{h} frame (x, y >= 0, w, h >= 1)"
        )
    return x, y, rw, rh


def _mask_pictures(
    result: Fit, images: list[np.ndarray], by_frame: dict[int, list[Mark]]
) -> dict[str, list[bytes]]:
    """Per colour of the fitted configuration, per frame: the frame dimmed to grey with the
    colour's mask painted in its colour, and that colour's marks outlined in white."""
    seen = run_frames(result.config, images)
    out: dict[str, list[bytes]] = {}
    for spec in result.config.colors:
        ink = BGR.get(spec.name, (255, 255, 255))
        pictures = []
        for i, (image, (_, masks)) in enumerate(zip(images, seen, strict=True)):
            grey = cv2.cvtColor(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
            picture: np.ndarray = (grey * 0.35).astype(np.uint8)
            mask = masks.get(spec.name)
            if mask is not None:
                picture[mask > 0] = ink
            for m in by_frame.get(i, []):
                if m.color == spec.name:
                    x, y, w, h = m.rect
                    cv2.rectangle(picture, (x, y), (x + w - 1, y + h - 1), (255, 255, 255), 1)
            if picture.shape[1] > THUMB_WIDTH:
                scale = THUMB_WIDTH / picture.shape[1]
                picture = cv2.resize(
                    picture, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA
                )
            ok, png = cv2.imencode(".png", picture)
            pictures.append(png.tobytes() if ok else b"")
        out[spec.name] = pictures
    return out
