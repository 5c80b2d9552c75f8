"""``nad vision show``: calibrate by showing the camera the floor, then each brick and patch in turn.

The colours' pixels are found by in_turn.py; the frames used and their marks are written as
files ``nad vision calibrate`` reads (FRAMES/00_floor_0.png ..., a marks file), and the fit is
calibrate.fit, as that command runs it.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import get_args

import cv2
import numpy as np

from nad.bus_schemas.perception import Kind
from nad.services.runtime.subcommands import add_documented, summary
from nad.services.vision.calibrate import CalibrationError, fit
from nad.services.vision.calibrate_cli import add_fit_files
from nad.services.vision.config import VisionConfig, VisionConfigError, load_vision_config
from nad.services.vision.in_turn import (
    MIN_SHARE,
    ShowError,
    floor_model,
    marks_in_turn,
    shown_region,
)
from nad.services.vision.marks import FLOOR, MarksError, read_sources, write_marks

KINDS: tuple[str, ...] = get_args(Kind)
HOW = {
    "object": "put the {c} brick on the floor in front of the camera (or hold it by an edge: a "
    "hand is found too when it is larger), filling a good part of the view",
    "ground": "put the camera over the {c} patch, the patch filling most of the view",
}


DESCRIPTION = (
    "Calibrate without marking: show the camera plain floor, then each brick "
    "(on the floor in front of it) and each ground patch (the camera over it), one at a "
    "time, under the light the robot will work in. The colour's region is found "
    "as what differs from the floor; the frames used and their marks are written "
    "(refit or edit them with nad vision calibrate), then the fit as nad vision "
    "calibrate does it, refusing two colours it cannot tell apart (exit 2).\n\n"
    "From files: --floor SOURCE and one --show COLOR=SOURCE per colour (an image, "
    "a folder of them or a video; up to --per-color frames of each, evenly "
    "spaced). Live: --live asks for the floor and each colour of --colors in turn "
    "on the nad-camera stream (press Enter when it is in view)."
)
EPILOG = (
    "examples:\n  nad vision show --floor floor.png --show red=red.png --show "
    "lightgreen=patch.mp4 --out my-camera.toml\n"
    "  nad vision show --live --colors red,green,blue,lightgreen --out my-camera.toml"
)


def register(sub: argparse._SubParsersAction) -> None:
    p = add_documented(sub, "show", summary(__doc__), DESCRIPTION, run=_show, epilog=EPILOG)
    p.add_argument("--floor", metavar="SOURCE", help="frames of plain floor (image, folder, video)")
    p.add_argument(
        "--show",
        action="append",
        default=[],
        metavar="COLOR[:KIND]=SOURCE",
        help="frames showing one colour; KIND (object | ground) only for a colour the "
        "base configuration lacks (repeat per colour)",
    )
    p.add_argument(
        "--live", action="store_true", help="take the frames from camera/image on the bus"
    )
    p.add_argument(
        "--colors",
        metavar="LIST",
        help="with --live: the colours to show, comma-separated (default: all of the "
        "base configuration)",
    )
    _add_outputs(p)
    from nad.services.runtime.config import add_bus_arguments

    add_bus_arguments(p)


def _add_outputs(p: argparse.ArgumentParser) -> None:
    """How many frames are used, and where the fit, its frames, marks and masks go."""
    p.add_argument(
        "--per-color",
        type=int,
        default=3,
        metavar="N",
        help="frames used per colour and for the floor (default 3)",
    )
    add_fit_files(
        p,
        "picture of the masks (default: beside --out, *.masks.png)",
        beside=(
            ("--frames", "DIR", "where the frames used go (default: beside --out, NAME-frames/)"),
            ("--marks", "TOML", "the marks found (default: beside --out, *.marks.toml)"),
        ),
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="with --live: wait at most S s for a frame (default 10)",
    )


def _fail(err: Exception | str, code: int = 2) -> int:
    print(f"nad vision show: {err}", file=sys.stderr)
    return code


def _spaced(frames: list[np.ndarray], n: int) -> list[np.ndarray]:
    """Up to ``n`` of ``frames``, evenly spaced (first and last included)."""
    if len(frames) <= n:
        return frames
    return (
        [frames[round(i * (len(frames) - 1) / (n - 1))] for i in range(n)] if n > 1 else frames[:1]
    )


def _parse_show(text: str, base: VisionConfig) -> tuple[str, Kind | None, str]:
    """``COLOR[:KIND]=SOURCE`` -> (colour, kind, source); MarksError naming what is wrong."""
    name, sep, source = text.partition("=")
    if not sep or not source or not name:
        raise MarksError(f"--show {text!r}: expected COLOR=SOURCE (or COLOR:KIND=SOURCE)")
    color, _, kind = name.partition(":")
    if kind and kind not in KINDS:
        raise MarksError(f"--show {text!r}: kind {kind!r}; allowed: {', '.join(KINDS)}")
    if color == FLOOR:
        raise MarksError(f"--show {text!r}: the floor goes in --floor")
    if not kind and base.color(color) is None:
        raise MarksError(
            f"--show {text!r}: colour {color!r} is not in the base configuration "
            f"({', '.join(c.name for c in base.colors)}): give its kind, "
            f"{color}:object=... or {color}:ground=..."
        )
    return color, (kind or None), source  # type: ignore[return-value]


def _from_files(
    args: argparse.Namespace, base: VisionConfig
) -> tuple[list[np.ndarray], list[tuple[str, np.ndarray]], dict[str, Kind]]:
    if not args.floor or not args.show:
        raise MarksError("give --floor SOURCE and one --show COLOR=SOURCE per colour (or --live)")
    floor = _spaced([im for _, im in read_sources([args.floor])], args.per_color)
    shown: list[tuple[str, np.ndarray]] = []
    kinds: dict[str, Kind] = {}
    for text in args.show:
        color, kind, source = _parse_show(text, base)
        if kind:
            kinds[color] = kind
        frames = _spaced([im for _, im in read_sources([source])], args.per_color)
        shown += [(color, im) for im in frames]
    return floor, shown, kinds


def _write_frames(
    folder: Path, floor: list[np.ndarray], shown: list[tuple[str, np.ndarray]]
) -> tuple[list[str], list[np.ndarray]]:
    """The frames as PNG files named so that a folder read gives them in this order."""
    folder.mkdir(parents=True, exist_ok=True)
    named = [(FLOOR, im) for im in floor] + shown
    paths: list[str] = []
    count: dict[str, int] = {}
    for i, (color, image) in enumerate(named):
        k = count[color] = count.get(color, -1) + 1
        path = folder / f"{i:02d}_{color}_{k}.png"
        if not cv2.imwrite(str(path), image):
            raise MarksError(f"{path}: cannot write")
        paths.append(str(path.resolve()))
    return paths, [im for _, im in named]


def _show(args: argparse.Namespace) -> int:
    if args.per_color < 1:
        return _fail("--per-color must be >= 1")
    try:
        base = load_vision_config(args.base)
        if args.live:
            got = _live(args, base)
            if got is None:
                return 3
            floor, shown, kinds = got
        else:
            floor, shown, kinds = _from_files(args, base)
    except (VisionConfigError, MarksError) as err:
        return _fail(err)
    out = Path(args.out)
    folder = Path(args.frames) if args.frames else out.with_name(out.stem + "-frames")
    try:
        paths, images = _write_frames(folder, floor, shown)
        found = marks_in_turn(
            list(zip(paths[: len(floor)], floor, strict=True)),
            [(c, (p, im)) for p, (c, im) in zip(paths[len(floor) :], shown, strict=True)],
            kinds,
        )
    except MarksError as err:
        return _fail(err)
    except ShowError as err:
        return _fail(f"refused: {err}")
    marks_path = Path(args.marks) if args.marks else out.with_suffix(".marks.toml")
    write_marks(marks_path, found.marks)
    for color, n in found.pixels.items():
        print(f"{color:12s} {n:7d} px found", file=sys.stderr)
    by_frame = found.by_frame(paths)
    try:
        result = fit(images, by_frame, base)
    except CalibrationError as err:
        return _fail(f"refused: {err} (the marks found are in {marks_path})")
    out.write_text(result.toml(result.kept), encoding="utf-8")
    from nad.services.vision.calibrate_cli import _write_masks

    masks = Path(args.masks) if args.masks else out.with_suffix(".masks.png")
    written = _write_masks(masks, result.config, list(zip(paths, images, strict=True)), by_frame)
    print("\n".join(result.lines()))
    print(
        f"wrote {out}, the frames to {folder}, the marks found to {marks_path} and the masks: "
        f"{', '.join(map(str, written))}"
    )
    print(f"refit or edit: nad vision calibrate {folder} --marks {marks_path} --out {out}")
    return 0


# ---- live: prompts on the camera stream ------------------------------------------------------
def _live(
    args: argparse.Namespace, base: VisionConfig
) -> tuple[list[np.ndarray], list[tuple[str, np.ndarray]], dict[str, Kind]] | None:
    names = [c.name for c in base.colors]
    colors = [c.strip() for c in args.colors.split(",") if c.strip()] if args.colors else names
    unknown = [c for c in colors if c not in names]
    if unknown:
        raise MarksError(
            f"--colors: {unknown[0]!r} is not in the base configuration ({', '.join(names)})"
        )
    from nad.bus_schemas import CameraImage
    from nad.services.vision.core import image_from_message
    from nad.tools.commands.cli_node import open_cli_node

    node = open_cli_node(args)
    if node is None:
        return None
    latest: dict[str, object] = {"n": 0, "image": None}

    def on_frame(msg: CameraImage | None, _key: str) -> None:
        if msg is None:
            return
        try:
            latest["image"] = image_from_message(msg)
        except ValueError as err:
            print(f"nad vision show: dropped a frame: {err}", file=sys.stderr)
            return
        latest["n"] = int(latest["n"]) + 1  # type: ignore[call-overload]

    def next_frames(count: int) -> list[np.ndarray]:
        """``count`` frames arriving after now (MarksError when the stream stays silent)."""
        out: list[np.ndarray] = []
        seen = int(latest["n"])  # type: ignore[call-overload]
        deadline = time.monotonic() + args.timeout
        while len(out) < count:
            if time.monotonic() > deadline:
                raise MarksError(
                    f"no camera frame within {args.timeout:g} s: is nad-camera running?"
                )
            node.poll(0.05)
            if int(latest["n"]) > seen:  # type: ignore[call-overload]
                seen = int(latest["n"])  # type: ignore[call-overload]
                out.append(latest["image"])  # type: ignore[arg-type]
        return out

    try:
        node.subscribe("camera/image", on_frame)
        return _prompts(colors, base, lambda: next_frames(args.per_color)) + ({},)
    finally:
        node.close()


def _prompts(
    colors: list[str], base: VisionConfig, take: Callable[[], list[np.ndarray]]
) -> tuple[list[np.ndarray], list[tuple[str, np.ndarray]]]:
    """Ask for the floor, then each colour, until each is found (or the user types quit)."""

    def ask(text: str) -> bool:
        try:
            return input(f"{text}; press Enter (or type quit) ").strip() != "quit"
        except EOFError:
            return False

    if not ask("show the plain floor, nothing else in view"):
        raise MarksError("stopped before the floor was shown")
    floor = take()
    model = floor_model(floor[0])
    shown: list[tuple[str, np.ndarray]] = []
    for color in colors:
        spec = base.color(color)
        how = HOW[spec.kind if spec else "object"].format(c=color)
        while True:
            if not ask(f"{color}: {how}"):
                raise MarksError(f"stopped before {color} was shown")
            frames = take()
            sizes = [int(shown_region(model, im).sum()) for im in frames]
            print(f"{color}: {min(sizes)}-{max(sizes)} px differ from the floor", file=sys.stderr)
            if min(sizes) >= MIN_SHARE * frames[0].shape[0] * frames[0].shape[1]:
                shown += [(color, im) for im in frames]
                break
            print(f"{color}: too little of it in view; show it again, closer", file=sys.stderr)
    return floor, shown
