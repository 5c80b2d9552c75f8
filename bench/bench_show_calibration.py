"""Calibration by showing, and how it generalizes: fit from a showing on one arena, check elsewhere.

    python bench/bench_show_calibration.py --out runs/show-calibration
    python bench/bench_show_calibration.py --profiles harsh --fit-seed 3 --check-seeds 11,12,13

Per profile: the simulator's camera (under the arena's draw of the profile) films a user
showing plain floor, then each brick held in front of it, then the camera over each patch
(tools/evaluation/showing.py). Those frames go through ``nad vision show`` (frames, marks, the
fitted TOML). Then, for each arena of ``--check-seeds`` (other arenas, other draws of the
profile), ``--frames`` frames from drawn poses are written with their labels (a rectangle
inside every visible colour's true region and inside plain floor) and ``nad vision check``
runs the fitted configuration on them; the truth-based score (tools/evaluation/frames.py: found
when the reported centroid lies in the true region; false pixels on exact plain floor) is
printed beside it, and the built-in configuration's for comparison.
"""

from __future__ import annotations

import argparse
import random
import subprocess
import sys
from pathlib import Path

import cv2

from nad.services.vision.config import load_vision_config
from nad.services.vision.core import VisionCore
from nad.services.vision.marks import Mark, write_marks
from nad.tools.evaluation.frames import (
    Score,
    arena_world,
    realistic,
    scene_frames,
    score,
    user_marks,
)
from nad.tools.evaluation.showing import show_frames

REPO = Path(__file__).resolve().parents[1]


def _nad(*argv: str) -> str:
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from nad.tools.nad import main; sys.exit(main())",
            *argv,
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    if out.returncode:
        raise SystemExit(f"nad {' '.join(argv)}: exit {out.returncode}\n{out.stderr}")
    return out.stdout


def _showing(folder: Path, profile: str, seed: int, per_color: int) -> Path:
    """Write one showing's frames and fit from them with ``nad vision show``: the TOML."""
    world = arena_world(seed, 0, realism=profile)
    shown = show_frames(world, random.Random(seed), per_color)
    raw = folder / "shown"
    raw.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(raw / "floor.png"), shown.floor)
    args = ["vision", "show", "--floor", str(raw / "floor.png"), "--per-color", str(per_color)]
    for color in dict.fromkeys(c for c, _ in shown.shown):
        sub = raw / color
        sub.mkdir(exist_ok=True)
        for i, image in enumerate(im for c, im in shown.shown if c == color):
            cv2.imwrite(str(sub / f"{i}.png"), image)
        args += ["--show", f"{color}={sub}"]
    config = folder / "camera.toml"
    print(_nad(*args, "--out", str(config)), end="")
    return config


def _held_out(
    folder: Path, profile: str, seed: int, count: int, config: Path
) -> tuple[Score, Score]:
    """Frames of arena ``seed``: written with labels, checked with ``nad vision check``; the
    truth-based score of the fitted and the built-in configuration."""
    world = arena_world(seed, 0, realism=profile)
    frames = scene_frames(world, count, random.Random(seed))
    deliver = realistic(world)
    images = [deliver(f) for f in frames]
    out = folder / f"seed{seed}"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, image in enumerate(images):
        paths.append(out / f"frame_{i:04d}.png")
        cv2.imwrite(str(paths[-1]), image)
    labels = [
        Mark(str(paths[i]), m.color, m.rect)
        for i, ms in user_marks(frames, per_color=count, floor_frames=count).items()
        for m in ms
    ]
    write_marks(out / "labels.toml", labels)
    print(f"  nad vision check (arena {seed}, {count} frames):")
    print(
        "    "
        + _nad(
            "vision",
            "check",
            str(out),
            "--labels",
            str(out / "labels.toml"),
            "--config",
            str(config),
        )
        .rstrip()
        .replace("\n", "\n    ")
    )
    by_id = {id(f): im for f, im in zip(frames, images, strict=True)}
    fitted = score(VisionCore(load_vision_config(config)), frames, lambda f: by_id[id(f)])
    builtin = score(VisionCore(), frames, lambda f: by_id[id(f)])
    print(f"    truth, fitted:   {fitted.lines()[-1]}")
    print(f"    truth, built-in: {builtin.lines()[-1]}")
    return fitted, builtin


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/show-calibration", help="folder for frames and files")
    p.add_argument("--profiles", default="webcam,harsh", help="comma-separated realism profiles")
    p.add_argument("--fit-seed", type=int, default=3, help="arena seed of the showing")
    p.add_argument("--check-seeds", default="11,12,13", help="arena seeds checked on")
    p.add_argument("--frames", type=int, default=100, help="held-out frames per arena")
    p.add_argument("--per-color", type=int, default=1, help="frames shown per colour")
    args = p.parse_args()
    seeds = [int(s) for s in args.check_seeds.split(",")]
    for profile in args.profiles.split(","):
        folder = Path(args.out) / profile
        print(f"== {profile}: showing on arena {args.fit_seed}, {args.per_color} frame(s) a colour")
        config = _showing(folder, profile, args.fit_seed, args.per_color)
        total, builtin = Score(), Score()
        for seed in seeds:
            fitted, shipped = _held_out(folder, profile, seed, args.frames, config)
            total.add(fitted)
            builtin.add(shipped)
        print(f"  {profile}, all held-out arenas, fitted:   {total.lines()[-1]}")
        print(f"  {profile}, all held-out arenas, built-in: {builtin.lines()[-1]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
