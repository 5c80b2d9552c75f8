"""``nad vision calibrate | check | mark | grab``: fit the colours to a real camera and check them."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from nad.services.runtime.subcommands import add_command, add_documented, doc_parts
from nad.services.vision.calibrate import CalibrationError, check, fit, run_frames
from nad.services.vision.config import VisionConfigError, load_vision_config
from nad.services.vision.debug import grid, mask_picture
from nad.services.vision.marks import (
    FLOOR,
    Mark,
    MarksError,
    load_marks,
    marked_frames,
    read_sources,
    write_marks,
)

PAGE = 24  # frames per mask picture; more frames go to further pages (masks-2.png, ...)

MARKS_HELP = """marks file (TOML): one [[mark]] per rectangle,
  frame = "frames/0003.png" (relative to the file) or a frame number of the SOURCEs,
  color = "red" (a colour, or "floor" for plain floor), rect = [x, y, w, h] in pixels,
  kind = "object" | "ground" (only for a colour the default configuration lacks)"""


def register(sub: argparse._SubParsersAction) -> None:
    _add_calibrate(sub)
    _add_check(sub)
    _add_mark(sub)
    _add_grab(sub)
    from nad.services.vision import show_cli

    show_cli.register(sub)


def _add_sources(p: argparse.ArgumentParser, metavar: str, named_by: str | None = None) -> None:
    """The frames a command reads; with ``named_by``, optional: by default the images that file
    names."""
    what = "image files, folders of them, or a video"
    if named_by is None:
        p.add_argument("sources", nargs="+", metavar=metavar, help=what)
    else:
        help = f"{what} (default: the images the {named_by} name)"
        p.add_argument("sources", nargs="*", metavar=metavar, help=help)


def _add_calibrate(sub: argparse._SubParsersAction) -> None:
    help, description = doc_parts(_calibrate)
    p = add_documented(
        sub,
        "calibrate",
        help,
        f"{description}\n\n{MARKS_HELP}",
        run=_calibrate,
        epilog="example: nad vision calibrate frames/ --marks marks.toml --out my-camera.toml",
    )
    _add_sources(p, "SOURCE", named_by="marks")
    p.add_argument("--marks", required=True, metavar="TOML", help="the marks file")
    add_fit_files(p, "picture of the masks on every frame (default: beside --out, *.masks.png)")


def add_fit_files(
    p: argparse.ArgumentParser, masks_help: str, beside: tuple[tuple[str, str, str], ...] = ()
) -> None:
    """The files of a fit (``calibrate``, ``show``): --out, the ``beside`` files (flag, metavar,
    help) and --masks it writes, and the --base it starts from."""
    p.add_argument("--out", required=True, metavar="TOML", help="the vision configuration to write")
    for flag, metavar, help in (*beside, ("--masks", "PNG", masks_help)):
        p.add_argument(flag, metavar=metavar, help=help)
    p.add_argument(
        "--base", metavar="TOML", help="configuration the fit starts from (default: built in)"
    )


def _add_check(sub: argparse._SubParsersAction) -> None:
    help, description = doc_parts(_check)
    p = add_documented(sub, "check", help, f"{description}\n\n{MARKS_HELP}", run=_check)
    _add_sources(p, "FRAMES", named_by="labels")
    p.add_argument("--labels", required=True, metavar="TOML", help="the labels (marks) file")
    p.add_argument("--config", metavar="TOML", help="vision configuration (default: built in)")
    p.add_argument("--masks", metavar="PNG", help="also write the picture of the masks")


def _add_mark(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "mark", _mark)
    _add_sources(p, "SOURCE")
    p.add_argument(
        "--out", required=True, metavar="TOML", help="the marks file to write (appended to)"
    )
    p.add_argument(
        "--scale",
        type=int,
        default=1,
        choices=(1, 2, 4),
        help="show every Nth pixel (for frames wider than the terminal)",
    )


def _add_grab(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "grab", _grab)
    from nad.services.runtime.config import add_bus_arguments

    add_bus_arguments(p)
    p.add_argument("--out", required=True, metavar="DIR", help="folder for frame_0000.png, ...")
    p.add_argument("--count", type=int, default=20, help="frames to save (default 20)")
    p.add_argument("--every", type=int, default=10, help="save one frame in N (default 10)")
    p.add_argument("--timeout", type=float, default=60.0, metavar="S", help="give up after S s")


def _fail(err: Exception | str, code: int = 2) -> int:
    print(f"nad vision: {err}", file=sys.stderr)
    return code


def _config_and_marks(config_path: str | None, sources: list[str], marks_path: str) -> tuple:
    """The vision configuration (the built-in one if no path), the frames and their marks."""
    config = load_vision_config(config_path)
    frames, by_frame = marked_frames(marks_path, sources)
    return config, frames, by_frame


def _write_masks(path: Path, config, frames, by_frame: dict[int, list[Mark]]) -> list[Path]:
    """The mask pictures, PAGE frames a page; the paths written."""
    written = []
    pages = [range(i, min(i + PAGE, len(frames))) for i in range(0, len(frames), PAGE)]
    seen = run_frames(config, [f for _, f in frames])
    for n, page in enumerate(pages):
        tiles = []
        for i in page:
            name, image = frames[i]
            rects = [(m.color, m.rect) for m in by_frame.get(i, [])]
            title = f"{i}: {Path(name.split('#')[0]).name}" + (
                f" #{name.split('#')[1]}" if "#" in name else ""
            )
            tiles.append(mask_picture(seen[i][1], image, title, rects, config=config))
        out = path if n == 0 else path.with_name(f"{path.stem}-{n + 1}{path.suffix}")
        cv2.imwrite(str(out), grid(tiles, 3 if len(tiles) > 4 else len(tiles)))
        written.append(out)
    return written


def _calibrate(args: argparse.Namespace) -> int:
    """fit the colour thresholds to your camera from marked frames

    Fit a vision configuration from frames in which each colour (and some plain floor) is
    marked with a rectangle. Writes the TOML, a picture of the masks it gives on every frame,
    and a table of what it finds on the marked ones. Refuses (exit 2, naming them) two colours
    it cannot tell apart.

    Draw each rectangle inside the region (a few floor pixels at its edge do no harm); mark
    every colour in at least one frame, and plain floor in a few, under the light the robot will
    work in."""
    try:
        base, frames, by_frame = _config_and_marks(args.base, args.sources, args.marks)
    except (VisionConfigError, MarksError) as err:
        return _fail(err)
    print(
        f"calibrating from {sum(len(m) for m in by_frame.values())} marks on {len(by_frame)} "
        f"of {len(frames)} frames",
        file=sys.stderr,
    )
    try:
        result = fit([f for _, f in frames], by_frame, base)
    except CalibrationError as err:
        return _fail(f"refused: {err}")
    out = Path(args.out)
    out.write_text(result.toml(result.kept), encoding="utf-8")
    masks = Path(args.masks) if args.masks else out.with_suffix(".masks.png")
    written = _write_masks(masks, result.config, frames, by_frame)
    print("\n".join(result.lines()))
    print(f"wrote {out} and the masks on every frame: {', '.join(map(str, written))}")
    print(f"check it on other frames: nad vision check FRAMES --labels LABELS --config {out}")
    return 0


def _check(args: argparse.Namespace) -> int:
    """detection rates and false pixels of a configuration on labelled frames

    Run a vision configuration over the frames in order (as the service does) and report, per
    colour, in how many labelled frames it was found where it is marked, how often it was
    reported where it is not, and the share of floor-labelled pixels taken for a colour. Labels
    use the marks format."""
    try:
        config, frames, by_frame = _config_and_marks(args.config, args.sources, args.labels)
    except (VisionConfigError, MarksError) as err:
        return _fail(err)
    result = check(config, [f for _, f in frames], by_frame)
    print("\n".join(result.lines()))
    if args.masks:
        written = _write_masks(Path(args.masks), config, frames, by_frame)
        print(f"masks: {', '.join(map(str, written))}")
    return 0


# ---- marking in the terminal ------------------------------------------------------------------
def terminal_picture(image: np.ndarray, scale: int = 1) -> str:
    """The frame as 24-bit colour text: each character two pixel rows (upper half block), a
    column ruler on top and a row number every 10 px on the left."""
    img = image[::scale, ::scale]
    h, w = img.shape[:2]
    ruler = "".join(f"{x * scale:<10d}"[:10] for x in range(0, w, 10))
    lines = ["     " + ruler[:w]]
    for y in range(0, h - 1, 2):
        top, bottom = img[y], img[y + 1]
        row = "".join(
            f"\x1b[38;2;{t[2]};{t[1]};{t[0]}m\x1b[48;2;{b[2]};{b[1]};{b[0]}m\u2580"
            for t, b in zip(top, bottom, strict=True)
        )
        label = f"{y * scale:4d} " if y % 10 == 0 else "     "
        lines.append(label + row + "\x1b[0m")
    return "\n".join(lines)


def _mark(args: argparse.Namespace) -> int:
    """mark colours on frames in the terminal (writes a marks file)

    Shows each frame in the terminal (24-bit colour, two pixels a character, a ruler every 10
    px) and reads lines `COLOR X Y W H` (a rectangle), `undo`, `next` or `quit`; the marks go to
    --out as you enter them."""
    try:
        frames = read_sources(args.sources)
        marks = load_marks(args.out) if Path(args.out).exists() else []
    except MarksError as err:
        return _fail(err)
    for i, (name, image) in enumerate(frames):
        print(terminal_picture(image, args.scale))
        print(
            f"frame {i} ({name}), {image.shape[1]}x{image.shape[0]}: COLOR X Y W H | undo | next | quit"
        )
        while True:
            try:
                line = input("> ").strip()
            except EOFError:
                line = "quit"
            if line in ("next", ""):
                break
            if line == "quit":
                write_marks(args.out, marks)
                print(f"{len(marks)} marks in {args.out}")
                return 0
            if line == "undo":
                if marks:
                    print(f"removed {marks.pop()}")
                continue
            parts = line.split()
            try:
                color, (x, y, w, h) = parts[0], (int(v) for v in parts[1:5])
                if (
                    len(parts) != 5
                    or w < 1
                    or h < 1
                    or x + w > image.shape[1]
                    or y + h > image.shape[0]
                ):
                    raise ValueError
            except ValueError:
                print(
                    f"expected COLOR X Y W H inside the {image.shape[1]}x{image.shape[0]} frame "
                    f"(color a colour name or {FLOOR})"
                )
                continue
            frame: int | str = name if "#" not in name else i
            marks.append(Mark(frame, color, (x, y, w, h)))
            write_marks(args.out, marks)
    print(f"{len(marks)} marks in {args.out}")
    return 0


# ---- frames from the bus ---------------------------------------------------------------------
def _grab(args: argparse.Namespace) -> int:
    """save frames of the live camera stream (nad-camera) as image files

    Subscribe to camera/image on the bus and write every Nth frame as a PNG, to mark them for
    `nad vision calibrate`."""
    from nad.bus_schemas import CameraImage
    from nad.services.vision.core import image_from_message
    from nad.tools.commands.cli_node import open_cli_node

    if args.count < 1 or args.every < 1:
        return _fail(ValueError("--count and --every must be >= 1"))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    node = open_cli_node(args)
    if node is None:
        return 3
    seen = saved = 0

    def on_frame(msg: CameraImage | None, _key: str) -> None:
        nonlocal seen, saved
        if msg is None:
            return
        seen += 1
        if (seen - 1) % args.every:
            return
        try:
            image = image_from_message(msg)
        except ValueError as err:
            print(f"nad vision grab: dropped a frame: {err}", file=sys.stderr)
            return
        cv2.imwrite(str(out / f"frame_{saved:04d}.png"), image)
        saved += 1
        print(f"\rsaved {saved}/{args.count}", end="", file=sys.stderr, flush=True)
        if saved >= args.count:
            node.stop()

    start = time.monotonic()
    try:
        node.subscribe("camera/image", on_frame)
        node.run(duration_s=args.timeout)
    finally:
        node.close()
    print(file=sys.stderr)
    if saved < args.count:
        print(
            f"nad vision grab: {saved} of {args.count} frames within "
            f"{time.monotonic() - start:.0f} s (is nad-camera running?)",
            file=sys.stderr,
        )
        return 1
    print(f"wrote {saved} frames to {out}")
    return 0
